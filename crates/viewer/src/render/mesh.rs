//! CPU-side meshes the renderer uploads: the scene flattened to world-space triangles (one
//! draw range per object, so walls facing the camera can be skipped), and posed bodies.

use glam::Vec3;
use hsi_core::body::{BodyModel, BodyOutput};
use hsi_core::{Category, Scene};
use std::ops::Range;

#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub color: [f32; 3],
}

/// One object's part of [`SceneMesh::vertices`].
#[derive(Debug, Clone)]
pub struct ObjectRange {
    pub range: Range<u32>,
    /// For walls: the wall's centre (skipped when the camera is on its outer side).
    pub wall_centre: Option<Vec3>,
}

/// The scene's triangles in world space, flat shaded, coloured by category.
#[derive(Debug, Clone, Default)]
pub struct SceneMesh {
    pub vertices: Vec<Vertex>,
    pub objects: Vec<ObjectRange>,
    pub min: Vec3,
    pub max: Vec3,
}

impl SceneMesh {
    pub fn from_scene(scene: &Scene) -> SceneMesh {
        let mut vertices = Vec::new();
        let mut objects = Vec::new();
        let b = scene.world_aabb();
        for o in scene.objects() {
            let start = vertices.len() as u32;
            let color = o.category.colour();
            for t in o.world_triangles() {
                let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
                for p in t {
                    vertices.push(Vertex {
                        position: p.to_array(),
                        normal: n.to_array(),
                        color,
                    });
                }
            }
            let ob = o.world_aabb();
            objects.push(ObjectRange {
                range: start..vertices.len() as u32,
                wall_centre: (o.category == Category::Wall).then(|| (ob.min + ob.max) * 0.5),
            });
        }
        let (min, max) = if scene.objects().is_empty() {
            (Vec3::splat(-1.0), Vec3::splat(1.0))
        } else {
            (b.min, b.max)
        };
        SceneMesh {
            vertices,
            objects,
            min,
            max,
        }
    }

    /// Draw ranges for a camera at `eye`: everything, less the walls between the camera and
    /// the room's centre when `cut_walls`.
    pub fn visible_ranges(&self, eye: Vec3, cut_walls: bool) -> Vec<Range<u32>> {
        let centre = (self.min + self.max) * 0.5;
        self.objects
            .iter()
            .filter(|o| match (cut_walls, o.wall_centre) {
                (true, Some(w)) => {
                    let out = Vec3::new(w.x - centre.x, 0.0, w.z - centre.z);
                    (eye - w).dot(out) <= 0.0
                }
                _ => true,
            })
            .map(|o| o.range.clone())
            .collect()
    }
}

/// A posed body: smooth-shaded vertices and the model's triangles.
#[derive(Debug, Clone, Default)]
pub struct CharacterMesh {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
    /// Scratch for the per-frame normals (kept so skinning allocates nothing per frame).
    normals: Vec<Vec3>,
}

impl CharacterMesh {
    /// Fills `self` from a posed body (allocates only when the topology changes); `color`
    /// gives each vertex's colour from its index and position.
    pub fn update(
        &mut self,
        model: &BodyModel,
        body: &BodyOutput,
        color: &dyn Fn(usize, Vec3) -> [f32; 3],
    ) {
        if self.indices.len() != model.faces.len() * 3 {
            self.indices = model.faces.iter().flatten().copied().collect();
        }
        let nv = body.vertices.len();
        self.vertices.resize(nv, Vertex::default());
        let normals = &mut self.normals;
        normals.clear();
        normals.resize(nv, Vec3::ZERO);
        for f in &model.faces {
            let [a, b, c] = f.map(|i| i as usize);
            let (pa, pb, pc) = (body.vertices[a], body.vertices[b], body.vertices[c]);
            let n = (pb - pa).cross(pc - pa);
            normals[a] += n;
            normals[b] += n;
            normals[c] += n;
        }
        for (i, (v, (p, n))) in self
            .vertices
            .iter_mut()
            .zip(body.vertices.iter().zip(normals.iter()))
            .enumerate()
        {
            *v = Vertex {
                position: p.to_array(),
                normal: n.normalize_or_zero().to_array(),
                color: color(i, *p),
            };
        }
    }
}
