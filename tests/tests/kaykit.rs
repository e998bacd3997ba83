//! All KayKit furniture in the shared data loads, with categories mapped and seat/bed
//! anchors on the right surfaces. Skips with a message when `../shared/data` is absent.
#![allow(clippy::unwrap_used)]

use hsi_core::glam::Vec3;
use hsi_core::io::{ImportOptions, load_scene};
use hsi_core::{Anchor, Category};

/// The category each KayKit file must get from the keyword table.
fn expected_category(stem: &str) -> Category {
    let prefix = |p: &str| stem.starts_with(p);
    if prefix("armchair") || prefix("chair_A") || prefix("chair_B") || prefix("chair_C") {
        Category::Chair
    } else if prefix("chair_stool") {
        Category::Stool
    } else if prefix("bed_") {
        Category::Bed
    } else if prefix("couch") {
        Category::Sofa
    } else if prefix("table_") {
        Category::Table
    } else if prefix("lamp_") {
        Category::Lighting
    } else if prefix("cabinet") {
        Category::Cabinet
    } else if prefix("shelf") {
        Category::Shelving
    } else if prefix("cactus") {
        Category::Plant
    } else if prefix("pictureframe") {
        Category::Picture
    } else if prefix("pillow") {
        Category::Cushion
    } else if prefix("rug") {
        Category::Floor
    } else if prefix("book") {
        Category::Objects
    } else {
        Category::Unlabeled
    }
}

#[test]
fn all_kaykit_furniture_loads_with_categories_and_anchors() {
    let Some(data) = hsi_integration_tests::shared_data() else {
        return;
    };
    let dir = data.join("furniture/kaykit");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "gltf"))
        .collect();
    files.sort();
    assert!(
        files.len() >= 50,
        "expected the 53 KayKit models in {}",
        dir.display()
    );
    let (mut seats, mut beds) = (0, 0);
    for path in &files {
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        let scene =
            load_scene(path, &ImportOptions::default()).unwrap_or_else(|e| panic!("{stem}: {e}"));
        assert_eq!(scene.objects().len(), 1, "{stem}");
        let o = &scene.objects()[0];
        assert_eq!(o.category, expected_category(&stem), "{stem}");
        let anchors = o.world_anchors();
        let base = o.world_aabb().min.y;
        let height = o.world_aabb().size().y;
        match o.category {
            Category::Chair | Category::Stool | Category::Sofa => {
                let sits: Vec<_> = anchors
                    .iter()
                    .filter_map(|a| match a {
                        Anchor::Sit { pelvis, facing } => Some((*pelvis, *facing)),
                        _ => None,
                    })
                    .collect();
                let want = if o.category == Category::Sofa { 3 } else { 1 };
                assert_eq!(sits.len(), want, "{stem}: {anchors:?}");
                for (pelvis, facing) in sits {
                    seats += 1;
                    let h = pelvis.y - base;
                    assert!((0.3..=0.7).contains(&h), "{stem}: seat at {h} m");
                    // On the seat, not the top of a backrest or an arm.
                    if o.category != Category::Stool {
                        assert!(h < 0.6 * height, "{stem}: seat at {h} of {height} m");
                    }
                    // KayKit seats face +Z (their backrests are at -Z).
                    assert!(facing.dot(Vec3::Z) > 0.99, "{stem}: facing {facing}");
                    assert_supported(&scene, pelvis, &stem);
                }
            }
            Category::Bed => {
                let Some(Anchor::Lie { pelvis, head }) = anchors
                    .iter()
                    .find(|a| matches!(a, Anchor::Lie { .. }))
                    .copied()
                else {
                    panic!("{stem}: no lie anchor in {anchors:?}")
                };
                beds += 1;
                // Head towards the headboard at -Z, body along the bed.
                assert!(head.z < pelvis.z, "{stem}: head {head} pelvis {pelvis}");
                assert!((head.x - pelvis.x).abs() < 1e-3, "{stem}");
                assert!((0.3..=0.8).contains(&(pelvis.y - base)), "{stem}");
                assert_supported(&scene, pelvis, &stem);
                assert_supported(&scene, head, &stem);
            }
            _ => assert!(
                anchors.is_empty(),
                "{stem}: a {} got anchors {anchors:?}",
                o.category
            ),
        }
    }
    eprintln!("{} KayKit files: {seats} seats, {beds} beds", files.len());
    // 2 armchairs, 5 chairs, 2 stools, 2 couches of 3 seats.
    assert!(seats == 15 && beds == 4, "seats {seats}, beds {beds}");
}

/// The point lies on an upward-facing surface of the scene (within 2 cm above it).
fn assert_supported(scene: &hsi_core::Scene, p: Vec3, what: &str) {
    let hit = scene
        .raycast(p + Vec3::Y * 0.005, Vec3::NEG_Y, 1.0)
        .unwrap_or_else(|| panic!("{what}: nothing under {p}"));
    let gap = hit.t - 0.005;
    assert!(
        (-1e-4..=0.02).contains(&gap),
        "{what}: {gap} m above support"
    );
    assert!(
        hit.normal.y.abs() > 0.7,
        "{what}: support normal {}",
        hit.normal
    );
}
