//! Rendering without a window: a headless adapter (lavapipe on CPU machines), a colour and
//! depth target, and a read-back to RGBA8.

use super::{COLOR_FORMAT, DEPTH_FORMAT};
use anyhow::{Context as _, Result, anyhow};
use eframe::wgpu;

/// A headless device and what it is.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter_name: String,
    pub backend: String,
}

impl Gpu {
    /// Any adapter, preferring a real GPU; a clear error when there is none.
    pub fn headless() -> Result<Gpu> {
        // Vulkan/Metal/DX12 first; GL only when none of them has an adapter (probing GL on
        // a headless Linux box prints EGL noise).
        let options = wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        };
        let mut last_error = None;
        let mut found = None;
        for backends in [wgpu::Backends::PRIMARY, wgpu::Backends::GL] {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
            desc.backends &= backends;
            let instance = wgpu::Instance::new(desc);
            match pollster::block_on(instance.request_adapter(&options)) {
                Ok(a) => {
                    found = Some(a);
                    break;
                }
                Err(e) => last_error = Some(e.to_string()),
            }
        }
        let adapter = found.ok_or_else(|| {
            anyhow!(
                "no GPU adapter found ({}). On a CPU-only Linux machine install Mesa's \
                 lavapipe: `sudo apt-get install -y mesa-vulkan-drivers libvulkan1` \
                 (scripts/setup-viewer.sh does it)",
                last_error.unwrap_or_default()
            )
        })?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("hsi headless"),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .context("the adapter refused a device")?;
        Ok(Gpu {
            device,
            queue,
            adapter_name: info.name,
            backend: format!("{:?}", info.backend),
        })
    }
}

/// A colour and depth target of one size.
pub struct Target {
    pub width: u32,
    pub height: u32,
    pub color: wgpu::Texture,
    pub color_view: wgpu::TextureView,
    /// The same pixels viewed as plain `Rgba8Unorm`: egui expects sRGB-encoded bytes.
    pub display_view: wgpu::TextureView,
    pub depth_view: wgpu::TextureView,
}

impl Target {
    pub fn new(device: &wgpu::Device, width: u32, height: u32) -> Target {
        let size = wgpu::Extent3d {
            width: width.max(1),
            height: height.max(1),
            depth_or_array_layers: 1,
        };
        let color = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("hsi colour target"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COLOR_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[wgpu::TextureFormat::Rgba8Unorm],
        });
        let depth = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("hsi depth target"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        Target {
            width: size.width,
            height: size.height,
            color_view: color.create_view(&wgpu::TextureViewDescriptor::default()),
            display_view: color.create_view(&wgpu::TextureViewDescriptor {
                format: Some(wgpu::TextureFormat::Rgba8Unorm),
                ..Default::default()
            }),
            depth_view: depth.create_view(&wgpu::TextureViewDescriptor::default()),
            color,
        }
    }

    /// Copies the colour target to RGBA8 rows (waits for the GPU).
    pub fn read_rgba(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Vec<u8>> {
        let row = self.width * 4;
        let padded =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("hsi read-back"),
            size: (padded * self.height) as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        encoder.copy_texture_to_buffer(
            self.color.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(self.height),
                },
            },
            wgpu::Extent3d {
                width: self.width,
                height: self.height,
                depth_or_array_layers: 1,
            },
        );
        queue.submit([encoder.finish()]);
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .context("waiting for the GPU")?;
        rx.recv()
            .context("the read-back was dropped")?
            .context("mapping the read-back")?;
        let data = slice
            .get_mapped_range()
            .map_err(|e| anyhow!("reading the mapped read-back: {e:?}"))?;
        let mut out = Vec::with_capacity((row * self.height) as usize);
        for y in 0..self.height {
            let s = (y * padded) as usize;
            out.extend_from_slice(&data[s..s + row as usize]);
        }
        Ok(out)
    }
}

/// What one offscreen frame looks at.
#[derive(Debug, Clone, Copy)]
pub struct View {
    pub camera: crate::camera::OrbitCamera,
    pub width: u32,
    pub height: u32,
    pub settings: super::FrameSettings,
    pub overlays: crate::world::Overlays,
}

/// Renders `world` as it stands (skinned now) into RGBA8 rows, returning the pixels and the
/// CPU time spent skinning and recording (seconds).
pub fn render_world(
    gpu: &Gpu,
    renderer: &mut super::Renderer,
    world: &mut crate::world::World,
    view: &View,
) -> Result<(Vec<u8>, f64)> {
    let (camera, width, height, settings, overlays) = (
        &view.camera,
        view.width,
        view.height,
        &view.settings,
        &view.overlays,
    );
    let t = std::time::Instant::now();
    let mut meshes = Vec::new();
    world.skin_colored(&mut meshes, overlays.bodies)?;
    renderer.set_characters(&gpu.device, &gpu.queue, &meshes);
    let mut overlay = super::Overlay::default();
    for note in world.overlay(overlays, &mut overlay) {
        eprintln!("overlay: {note}");
    }
    renderer.set_overlay(&gpu.device, &gpu.queue, &overlay);
    let target = Target::new(&gpu.device, width, height);
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    renderer.record(
        &gpu.queue,
        &mut encoder,
        &target.color_view,
        &target.depth_view,
        target.width,
        target.height,
        camera,
        settings,
    );
    let cpu_s = t.elapsed().as_secs_f64();
    gpu.queue.submit([encoder.finish()]);
    Ok((target.read_rgba(&gpu.device, &gpu.queue)?, cpu_s))
}
