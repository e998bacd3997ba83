//! The renderer: the scene's static meshes and the characters' skinned bodies, lit by one
//! directional light with a shadow map. It draws into any colour view, so the window and the
//! offscreen screenshots share every pixel of it.

mod mesh;
pub mod offscreen;
pub mod overlay;

pub use mesh::{CharacterMesh, SceneMesh, Vertex};
pub use overlay::Overlay;

use crate::camera::OrbitCamera;
use eframe::wgpu;
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt as _;

/// Colour format of every target the renderer draws into.
pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const SHADOW_SIZE: u32 = 2048;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FrameUniform {
    view_proj: [[f32; 4]; 4],
    light_view_proj: [[f32; 4]; 4],
    light_dir: [f32; 4],
    camera: [f32; 4],
}

/// What a frame shows besides the meshes.
#[derive(Debug, Clone, Copy)]
pub struct FrameSettings {
    pub background: [f64; 3],
    /// Grid line spacing on floors (0: none).
    pub grid_m: f32,
    /// Walls between the camera and the room are skipped, so the room stays visible.
    pub cut_walls: bool,
}

impl Default for FrameSettings {
    fn default() -> Self {
        FrameSettings {
            background: [0.93, 0.94, 0.95],
            grid_m: 0.5,
            cut_walls: true,
        }
    }
}

/// GPU state for one scene and its characters.
pub struct Renderer {
    main: wgpu::RenderPipeline,
    shadow: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    lines_on_top: wgpu::RenderPipeline,
    /// Overlay buffers (lines, on-top lines, triangles) and their vertex counts.
    overlay: [Option<(wgpu::Buffer, u32)>; 3],
    bind_group: wgpu::BindGroup,
    /// The shadow pass binds only the uniform (it writes the shadow map).
    shadow_bind_group: wgpu::BindGroup,
    uniform: wgpu::Buffer,
    shadow_view: wgpu::TextureView,
    scene_vb: wgpu::Buffer,
    scene: SceneMesh,
    char_vb: Option<wgpu::Buffer>,
    char_ib: Option<wgpu::Buffer>,
    char_count: u32,
    char_vertices: u32,
    char_indices: u32,
}

impl Renderer {
    pub fn new(device: &wgpu::Device, scene: SceneMesh) -> Renderer {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("hsi scene shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("scene.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("hsi frame"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                    count: None,
                },
            ],
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("hsi frame uniform"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let shadow_tex = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("hsi shadow map"),
            size: wgpu::Extent3d {
                width: SHADOW_SIZE,
                height: SHADOW_SIZE,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let shadow_view = shadow_tex.create_view(&wgpu::TextureViewDescriptor::default());
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("hsi shadow sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("hsi frame"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&shadow_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&sampler),
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("hsi scene"),
            bind_group_layouts: &[Some(&layout)],
            ..Default::default()
        });
        let shadow_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("hsi shadow frame"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let shadow_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("hsi shadow frame"),
            layout: &shadow_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            }],
        });
        let shadow_pipeline_layout =
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("hsi shadow"),
                bind_group_layouts: &[Some(&shadow_layout)],
                ..Default::default()
            });
        // Every pipeline reads the same vertices from the same shader; they differ in
        // layout, entry points, topology and depth state.
        let pipeline = |label: &str,
                        layout: &wgpu::PipelineLayout,
                        vs: &str,
                        fs: Option<&str>,
                        topology: wgpu::PrimitiveTopology,
                        depth: wgpu::DepthStencilState| {
            let targets = [Some(wgpu::ColorTargetState::from(COLOR_FORMAT))];
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<Vertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3],
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    ..Default::default()
                },
                depth_stencil: Some(depth),
                multisample: wgpu::MultisampleState::default(),
                fragment: fs.map(|entry| wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    targets: &targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let depth = |write: bool, compare: wgpu::CompareFunction, bias: wgpu::DepthBiasState| {
            wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(write),
                depth_compare: Some(compare),
                stencil: wgpu::StencilState::default(),
                bias,
            }
        };
        use wgpu::{CompareFunction as Cmp, PrimitiveTopology as Topo};
        let main = pipeline(
            "hsi scene",
            &pipeline_layout,
            "vs_main",
            Some("fs_main"),
            Topo::TriangleList,
            depth(true, Cmp::Less, Default::default()),
        );
        let shadow_bias = wgpu::DepthBiasState {
            constant: 2,
            slope_scale: 2.0,
            clamp: 0.0,
        };
        let shadow = pipeline(
            "hsi shadow",
            &shadow_pipeline_layout,
            "vs_shadow",
            None,
            Topo::TriangleList,
            depth(true, Cmp::Less, shadow_bias),
        );
        let lines = pipeline(
            "hsi overlay lines",
            &pipeline_layout,
            "vs_main",
            Some("fs_main"),
            Topo::LineList,
            depth(false, Cmp::LessEqual, Default::default()),
        );
        let lines_on_top = pipeline(
            "hsi overlay lines on top",
            &pipeline_layout,
            "vs_main",
            Some("fs_main"),
            Topo::LineList,
            depth(false, Cmp::Always, Default::default()),
        );
        let scene_vb = Self::scene_buffer(device, &scene);
        Renderer {
            main,
            shadow,
            lines,
            lines_on_top,
            overlay: [None, None, None],
            bind_group,
            shadow_bind_group,
            uniform,
            shadow_view,
            scene_vb,
            scene,
            char_vb: None,
            char_ib: None,
            char_count: 0,
            char_vertices: 0,
            char_indices: 0,
        }
    }

    fn scene_buffer(device: &wgpu::Device, scene: &SceneMesh) -> wgpu::Buffer {
        // An empty scene still gets a (one-vertex) buffer, so binding never fails.
        let fallback = [Vertex::default()];
        let data: &[Vertex] = if scene.vertices.is_empty() {
            &fallback
        } else {
            &scene.vertices
        };
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("hsi scene vertices"),
            contents: bytemuck::cast_slice(data),
            usage: wgpu::BufferUsages::VERTEX,
        })
    }

    /// Replaces the scene.
    pub fn set_scene(&mut self, device: &wgpu::Device, scene: SceneMesh) {
        self.scene_vb = Self::scene_buffer(device, &scene);
        self.scene = scene;
    }

    pub fn scene(&self) -> &SceneMesh {
        &self.scene
    }

    /// Uploads the characters' posed bodies (all with the same topology).
    pub fn set_characters(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        characters: &[CharacterMesh],
    ) {
        let Some(first) = characters.first() else {
            self.char_count = 0;
            return;
        };
        let nv = first.vertices.len();
        let bytes = (nv * characters.len() * std::mem::size_of::<Vertex>()) as u64;
        let fits = self.char_vb.as_ref().is_some_and(|b| b.size() == bytes)
            && self.char_vertices as usize == nv;
        if !fits {
            self.char_vb = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("hsi character vertices"),
                size: bytes,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
            self.char_ib = Some(
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("hsi character indices"),
                    contents: bytemuck::cast_slice(&first.indices),
                    usage: wgpu::BufferUsages::INDEX,
                }),
            );
            self.char_vertices = nv as u32;
            self.char_indices = first.indices.len() as u32;
        }
        if let Some(vb) = &self.char_vb {
            for (k, c) in characters.iter().enumerate() {
                if c.vertices.len() == nv {
                    let offset = (k * nv * std::mem::size_of::<Vertex>()) as u64;
                    queue.write_buffer(vb, offset, bytemuck::cast_slice(&c.vertices));
                }
            }
        }
        self.char_count = characters.len() as u32;
    }

    /// Uploads this frame's overlay (empty parts draw nothing). Buffers are kept and grow
    /// only when an overlay outgrows them.
    pub fn set_overlay(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, overlay: &Overlay) {
        for (slot, data) in
            self.overlay
                .iter_mut()
                .zip([&overlay.lines, &overlay.on_top, &overlay.triangles])
        {
            let bytes: &[u8] = bytemuck::cast_slice(data);
            let fits = slot
                .as_ref()
                .is_some_and(|(b, _)| b.size() >= bytes.len() as u64);
            if !fits && !bytes.is_empty() {
                let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("hsi overlay"),
                    size: (bytes.len() as u64).next_power_of_two(),
                    usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                *slot = Some((buffer, 0));
            }
            if let Some((buffer, count)) = slot {
                if !bytes.is_empty() {
                    queue.write_buffer(buffer, 0, bytes);
                }
                *count = data.len() as u32;
            }
        }
    }

    /// The light's clip-from-world: orthographic over the scene's box.
    fn light_clip_from_world(&self) -> (Mat4, Vec3) {
        let dir = Vec3::new(0.45, 1.0, 0.3).normalize();
        let (lo, hi) = (self.scene.min, self.scene.max);
        let centre = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1.0) + 1.0;
        let view =
            glam::camera::rh::view::look_at_mat4(centre + dir * radius * 2.0, centre, Vec3::Y);
        let proj = glam::camera::rh::proj::directx::orthographic(
            -radius,
            radius,
            -radius,
            radius,
            0.1,
            radius * 4.0,
        );
        (proj * view, dir)
    }

    /// Records the shadow and main passes into `encoder`, drawing into `color` (of
    /// [`COLOR_FORMAT`], `width` x `height`) with `depth` (of [`DEPTH_FORMAT`]).
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        color: &wgpu::TextureView,
        depth: &wgpu::TextureView,
        width: u32,
        height: u32,
        camera: &OrbitCamera,
        settings: &FrameSettings,
    ) {
        let (light, dir) = self.light_clip_from_world();
        let eye = camera.eye();
        let u = FrameUniform {
            view_proj: camera
                .clip_from_world(width as f32 / height.max(1) as f32)
                .to_cols_array_2d(),
            light_view_proj: light.to_cols_array_2d(),
            light_dir: [dir.x, dir.y, dir.z, 0.35],
            camera: [eye.x, eye.y, eye.z, settings.grid_m],
        };
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&u));
        let ranges = self.scene.visible_ranges(eye, settings.cut_walls);
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("hsi shadow pass"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.shadow_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_pipeline(&self.shadow);
            pass.set_bind_group(0, &self.shadow_bind_group, &[]);
            self.draw_meshes(&mut pass, &ranges);
        }
        let [r, g, b] = settings.background;
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("hsi main pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: color,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_pipeline(&self.main);
        pass.set_bind_group(0, &self.bind_group, &[]);
        self.draw_meshes(&mut pass, &ranges);
        if let Some((vb, n)) = self.overlay[2].as_ref().filter(|(_, n)| *n > 0) {
            pass.set_vertex_buffer(0, vb.slice(..));
            pass.draw(0..*n, 0..1);
        }
        for (pipeline, slot) in [(&self.lines, 0), (&self.lines_on_top, 1)] {
            if let Some((vb, n)) = self.overlay[slot].as_ref().filter(|(_, n)| *n > 0) {
                pass.set_pipeline(pipeline);
                pass.set_vertex_buffer(0, vb.slice(..));
                pass.draw(0..*n, 0..1);
            }
        }
    }

    fn draw_meshes(&self, pass: &mut wgpu::RenderPass<'_>, ranges: &[std::ops::Range<u32>]) {
        if !self.scene.vertices.is_empty() {
            pass.set_vertex_buffer(0, self.scene_vb.slice(..));
            for r in ranges {
                pass.draw(r.clone(), 0..1);
            }
        }
        if let (Some(vb), Some(ib)) = (&self.char_vb, &self.char_ib) {
            pass.set_vertex_buffer(0, vb.slice(..));
            pass.set_index_buffer(ib.slice(..), wgpu::IndexFormat::Uint32);
            for k in 0..self.char_count {
                pass.draw_indexed(0..self.char_indices, (k * self.char_vertices) as i32, 0..1);
            }
        }
    }
}
