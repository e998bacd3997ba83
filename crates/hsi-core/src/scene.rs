//! The scene model: a set of objects, each a mesh with a category, a placement and anchors.
//! Objects are addressed by [`ObjectId`] (the instance id, starting at 1; 0 means "no object"
//! in label grids).

use crate::anchor::Anchor;
use crate::category::Category;
use crate::geometry::{Aabb, OrientedBox, RayHit, Transform, ray_triangle};
use crate::mesh::TriMesh;
use crate::procedural::FurnitureSpec;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Instance id of an object in its scene (1-based, stable while the scene is not edited).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ObjectId(pub u32);

/// Where an object's mesh comes from, so a scene file can rebuild it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectSource {
    /// Built by [`FurnitureSpec::build`].
    Procedural(FurnitureSpec),
    /// A node (or, with `node: None`, all geometry) of an OBJ or glTF file. `path` is relative
    /// to the scene file's folder when it is not absolute.
    MeshFile {
        path: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        node: Option<String>,
        #[serde(default = "unit")]
        unit_scale: f32,
        #[serde(default)]
        z_up: bool,
    },
}

fn unit() -> f32 {
    1.0
}

/// One object of a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneObject {
    pub id: ObjectId,
    pub name: String,
    pub category: Category,
    pub world_from_object: Transform,
    /// Geometry in the object frame; shared, so copies of a scene are cheap.
    pub mesh: Arc<TriMesh>,
    /// Anchors in the object frame.
    pub anchors: Vec<Anchor>,
    pub source: ObjectSource,
}

/// A triangle in world space with the object it belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldTriangle {
    pub positions: [Vec3; 3],
    pub object: ObjectId,
    pub category: Category,
}

/// A ray hit on a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneHit {
    pub t: f32,
    pub normal: Vec3,
    pub object: ObjectId,
    pub category: Category,
}

impl SceneObject {
    /// Box of the mesh in the object frame.
    pub fn local_aabb(&self) -> Aabb {
        self.mesh.aabb()
    }

    pub fn world_aabb(&self) -> Aabb {
        let m = self.world_from_object.to_mat4();
        Aabb::from_points(self.mesh.positions.iter().map(|&p| m.transform_point3(p)))
    }

    pub fn oriented_box(&self) -> OrientedBox {
        OrientedBox::from_local_aabb(&self.local_aabb(), &self.world_from_object)
    }

    /// Anchors carried into the world frame.
    pub fn world_anchors(&self) -> Vec<Anchor> {
        let m = self.world_from_object.to_mat4();
        self.anchors.iter().map(|a| a.transformed(&m)).collect()
    }

    /// The mesh's triangles in world space.
    pub fn world_triangles(&self) -> impl Iterator<Item = [Vec3; 3]> + '_ {
        let m = self.world_from_object.to_mat4();
        self.mesh
            .triangles()
            .map(move |t| t.map(|p| m.transform_point3(p)))
    }
}

/// A furnished scene.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scene {
    pub name: String,
    objects: Vec<SceneObject>,
}

impl Scene {
    pub fn new(name: impl Into<String>) -> Scene {
        Scene {
            name: name.into(),
            objects: Vec::new(),
        }
    }

    /// Adds an object and gives it the next instance id.
    pub fn add(
        &mut self,
        name: impl Into<String>,
        category: Category,
        world_from_object: Transform,
        mesh: Arc<TriMesh>,
        anchors: Vec<Anchor>,
        source: ObjectSource,
    ) -> ObjectId {
        let id = ObjectId(self.objects.len() as u32 + 1);
        self.objects.push(SceneObject {
            id,
            name: name.into(),
            category,
            world_from_object,
            mesh,
            anchors,
            source,
        });
        id
    }

    /// Adds a copy of another scene's object (mesh shared, anchors dropped), e.g. to draw or
    /// bake a subset of a room.
    pub fn add_copy(&mut self, o: &SceneObject) -> ObjectId {
        self.add(
            o.name.clone(),
            o.category,
            o.world_from_object,
            o.mesh.clone(),
            Vec::new(),
            o.source.clone(),
        )
    }

    /// Adds a procedural piece, building its mesh and anchors from the spec.
    pub fn add_procedural(
        &mut self,
        name: impl Into<String>,
        spec: FurnitureSpec,
        world_from_object: Transform,
    ) -> crate::Result<ObjectId> {
        let built = spec.build()?;
        Ok(self.add(
            name,
            built.category,
            world_from_object,
            Arc::new(built.mesh),
            built.anchors,
            ObjectSource::Procedural(spec),
        ))
    }

    pub fn objects(&self) -> &[SceneObject] {
        &self.objects
    }

    pub fn objects_mut(&mut self) -> &mut [SceneObject] {
        &mut self.objects
    }

    pub fn object(&self, id: ObjectId) -> Option<&SceneObject> {
        id.0.checked_sub(1)
            .and_then(|i| self.objects.get(i as usize))
    }

    pub fn is_empty(&self) -> bool {
        self.objects.is_empty()
    }

    pub fn triangle_count(&self) -> usize {
        self.objects.iter().map(|o| o.mesh.triangle_count()).sum()
    }

    /// Box around all objects (empty for an empty scene).
    pub fn world_aabb(&self) -> Aabb {
        self.objects
            .iter()
            .fold(Aabb::EMPTY, |b, o| b.union(&o.world_aabb()))
    }

    /// Every triangle in world space with its object id and category.
    pub fn world_triangles(&self) -> impl Iterator<Item = WorldTriangle> + '_ {
        self.objects.iter().flat_map(|o| {
            o.world_triangles().map(move |positions| WorldTriangle {
                positions,
                object: o.id,
                category: o.category,
            })
        })
    }

    /// Nearest hit of a ray within `max_t` (brute force over all triangles; the `sdf` crate
    /// has the accelerated version).
    pub fn raycast(&self, origin: Vec3, dir: Vec3, max_t: f32) -> Option<SceneHit> {
        let mut best: Option<SceneHit> = None;
        for tri in self.world_triangles() {
            if let Some(RayHit { t, normal }) = ray_triangle(origin, dir, tri.positions)
                && t <= max_t
                && best.is_none_or(|b| t < b.t)
            {
                best = Some(SceneHit {
                    t,
                    normal,
                    object: tri.object,
                    category: tri.category,
                });
            }
        }
        best
    }
}
