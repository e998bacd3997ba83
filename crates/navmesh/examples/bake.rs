//! Bakes a scene file and prints the stage report: `cargo run --release -p hsi-navmesh
//! --example bake -- scene.obj [cell_m]`.

use hsi_core::io::{ImportOptions, load_scene};
use hsi_navmesh::{NavConfig, build_navmesh, scene_triangles};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).ok_or("usage: bake <scene> [cell_m]")?;
    let cell: f32 = args.get(2).map_or(Ok(0.05), |s| s.parse())?;
    let scene = load_scene(std::path::Path::new(path), &ImportOptions::default())?;
    let tris = scene_triangles(&scene);
    let cfg = NavConfig {
        cell_size_m: cell,
        cell_height_m: cell,
        ..NavConfig::default()
    };
    let (mesh, report) = build_navmesh(&tris, &cfg)?;
    println!("{}", serde_json::to_string_pretty(&report)?);
    println!(
        "islands {} area {:.1} m2",
        mesh.island_count(),
        mesh.area_m2()
    );
    Ok(())
}
