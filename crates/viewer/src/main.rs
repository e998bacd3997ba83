//! Placeholder for the interactive viewer (filled by the viewer issue). It loads the embedded
//! default scene so the asset path is exercised, says plainly that no window exists yet, and
//! exits non-zero.

fn main() -> std::process::ExitCode {
    let text = include_str!("../../../assets/scenes/default_living.json");
    match hsi_core::io::scene_from_json(
        text,
        std::path::Path::new("assets/scenes/default_living.json"),
    ) {
        Ok(scene) => {
            eprintln!(
                "hsi-viewer: the interactive viewer is not built yet. The default scene `{}` loads \
                 ({} objects, {} triangles); inspect it with `cargo run --release -p hsi-cli -- scene info`.",
                scene.name,
                scene.objects().len(),
                scene.triangle_count()
            );
        }
        Err(e) => eprintln!("hsi-viewer: error: {e}"),
    }
    std::process::ExitCode::from(2)
}
