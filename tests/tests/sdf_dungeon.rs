//! Exact SDF queries on Recast's `dungeon.obj` equal brute force over all triangles on 10,000
//! random points, and the baked grid matches exact queries in the narrow band. Skips with a
//! message when `../shared/data` is absent.
#![allow(clippy::unwrap_used)]

use hsi_core::glam::Vec3;
use hsi_core::io::{ImportOptions, load_scene};
use hsi_sdf::{BakeConfig, SceneBvh, SignMode, bake, signed_distance};

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn dungeon() -> Option<hsi_core::Scene> {
    let data = hsi_integration_tests::shared_data()?;
    let path = data.join("scenes/recast/dungeon.obj");
    Some(load_scene(&path, &ImportOptions::default()).unwrap())
}

#[test]
fn dungeon_exact_queries_equal_brute_force() {
    let Some(scene) = dungeon() else {
        return;
    };
    let bvh = SceneBvh::build(&scene).unwrap();
    let b = scene.world_aabb();
    let mut rng = Lcg(42);
    let mut worst = 0.0f32;
    for _ in 0..10_000 {
        let p = b.min + (b.max - b.min) * Vec3::new(rng.next(), rng.next(), rng.next());
        let fast = bvh.closest(p);
        let slow = bvh.closest_brute_force(p);
        worst = worst.max((fast.distance_m - slow.distance_m).abs());
    }
    eprintln!(
        "dungeon.obj ({} triangles): 10000 points, max |bvh - brute| = {worst:e} m",
        bvh.triangle_count()
    );
    assert!(worst <= 1e-5);
}

#[test]
fn dungeon_grid_equals_exact_in_the_band() {
    let Some(scene) = dungeon() else {
        return;
    };
    let config = BakeConfig {
        dims: [48; 3],
        ..Default::default()
    };
    let (grid, _) = bake(&scene, &config, &|_| {}).unwrap();
    let bvh = SceneBvh::build(&scene).unwrap();
    let band = config.band_voxels * grid.spacing().max_element();
    let [nx, ny, nz] = grid.dims();
    let (mut n, mut worst) = (0, 0.0f32);
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                let p = grid.node_position(i, j, k);
                let c = bvh.closest(p);
                if c.distance_m < band {
                    n += 1;
                    let (exact, _) = signed_distance(&bvh, p, SignMode::Winding);
                    worst = worst.max((grid.distances()[grid.index(i, j, k)] - exact).abs());
                }
            }
        }
    }
    eprintln!("dungeon 48^3: {n} band nodes, max |grid - exact| = {worst:e} m");
    assert!(n > 1000 && worst <= 1e-4);
}
