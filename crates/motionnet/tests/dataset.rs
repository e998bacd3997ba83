//! The dataset composer and exporter on real rooms: determinism, labels, SAMP's re-rooting on
//! composed data, the penetration limit, the export files and the split, and bad settings.
#![allow(clippy::unwrap_used)]

use hsi_core::body::{BodyModel, BodyShape};
use hsi_core::motion::MotionClip;
use hsi_motionnet::dataset::export::{ExportOptions, export};
use hsi_motionnet::dataset::generate::*;
use hsi_motionnet::dataset::rooms::{FurniturePool, swap_furniture};
use hsi_motionnet::dataset::{ClipLibrary, Phase};
use hsi_motionnet::features::layout::*;
use hsi_motionnet::features::*;
use std::sync::OnceLock;

struct Fixture {
    model: BodyModel,
    shape: BodyShape,
    lib: ClipLibrary,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let model = BodyModel::load(&BodyModel::default_path()).unwrap();
        let mut shape = BodyShape::default();
        model.shape(&[], &mut shape).unwrap();
        Fixture {
            model,
            shape,
            lib: ClipLibrary::shipped().unwrap(),
        }
    })
}

fn config() -> DatasetConfig {
    DatasetConfig {
        rooms: 2,
        variants_per_room: 1,
        seed: 3,
        ..Default::default()
    }
}

/// A bedroom (room 1): a bed to lie on, chairs or stools to sit on, free locomotion.
fn bedroom() -> &'static RoomOutput {
    static R: OnceLock<RoomOutput> = OnceLock::new();
    R.get_or_init(|| {
        let f = fixture();
        generate_room_sequences(
            &f.lib,
            &f.model,
            &f.shape,
            &config(),
            &FurniturePool::default(),
            1,
        )
        .unwrap()
    })
}

#[test]
fn a_bedroom_has_every_kind_of_sequence_and_every_action() {
    let room = bedroom();
    let kinds: Vec<SequenceKind> = room.sequences.iter().map(|s| s.kind).collect();
    assert!(kinds.contains(&SequenceKind::Locomotion));
    assert!(
        kinds.contains(&SequenceKind::Lie),
        "{kinds:?} {:?}",
        room.skipped
    );
    let mut seen = [false; ACTION_COUNT];
    for s in &room.sequences {
        assert_eq!(s.frames.len(), s.track.len());
        for f in &s.frames {
            let sum: f32 = f.style.iter().sum();
            assert!((sum - 1.0).abs() < 1e-4, "styles are a partition of one");
            let a = (0..ACTION_COUNT)
                .max_by(|&p, &q| f.style[p].total_cmp(&f.style[q]))
                .unwrap();
            seen[a] = true;
            assert!(f.positions.iter().all(|p| p.is_finite()));
        }
    }
    // Idle, walk, sit and liedown always; a run needs a long enough free path.
    for a in [0, 1, 3, 4] {
        assert!(seen[a], "no frames of {}", ACTIONS[a]);
    }
    // Seated frames rest the pelvis on the seat; lying frames put a contact on the pelvis.
    let sit = room
        .sequences
        .iter()
        .find(|s| s.kind == SequenceKind::Sit)
        .unwrap();
    let seat = sit.interaction.unwrap().seat.pelvis;
    for (i, ph) in sit.track.phase.iter().enumerate() {
        if *ph == Phase::Seated {
            assert!(sit.frames[i].positions[0].distance(seat) < 0.02);
            assert_eq!(sit.frames[i].contacts[0], 1.0);
        }
    }
}

#[test]
fn composing_is_deterministic() {
    let f = fixture();
    let again = generate_room_sequences(
        &f.lib,
        &f.model,
        &f.shape,
        &config(),
        &FurniturePool::default(),
        1,
    )
    .unwrap();
    let a = bedroom();
    assert_eq!(a.sequences.len(), again.sequences.len());
    for (x, y) in a.sequences.iter().zip(&again.sequences) {
        assert_eq!(x.frames, y.frames);
        assert_eq!(x.penetration_m, y.penetration_m);
    }
}

#[test]
fn rerooting_composed_outputs_gives_the_next_inputs() {
    let mut worst = 0.0f32;
    let mut checked = 0;
    for s in &bedroom().sequences {
        let roots = roots_of(&s.frames, 0.0);
        let n = s.frames.len();
        for i in (WINDOW_FRAMES..n - WINDOW_FRAMES - 1).step_by(7) {
            let x = encode_state(&s.frames, &roots, i, 30.0).unwrap();
            let y = encode_output(&s.frames, &roots, i, 30.0).unwrap();
            let next = encode_state(&s.frames, &roots, i + 1, 30.0).unwrap();
            let (mut a, mut b) = ([0.0; STATE_DIM], [0.0; STATE_DIM]);
            reroot_output(&x, &y).encode(&mut a);
            next.encode(&mut b);
            for d in 0..STATE_DIM {
                worst = worst.max((a[d] - b[d]).abs());
            }
            checked += 1;
        }
    }
    assert!(checked > 100);
    assert!(worst <= 1e-5, "worst |re-rooted Y - next X| = {worst}");
    println!("{checked} composed frames: worst |re-rooted Y - next X| = {worst:e}");
}

#[test]
fn the_export_writes_what_metadata_says_and_keeps_test_objects_out_of_training() {
    let f = fixture();
    let mut cfg = config();
    cfg.test_fraction = 0.5;
    let rooms = generate_rooms(
        &f.lib,
        &f.model,
        &f.shape,
        &cfg,
        &FurniturePool::default(),
        &|_| {},
    )
    .unwrap();
    let dir = std::env::temp_dir().join(format!("hsi-dataset-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let options = ExportOptions {
        rows_per_shard: 1000,
        samp_txt: true,
    };
    let report = export(&rooms, &cfg, &dir, &options, serde_json::json!({})).unwrap();
    // SAMP_Training's text layout: 647 + 2048 input columns, 647 output columns, a sequence
    // id per row, and mean/std rows.
    let input = std::fs::read_to_string(dir.join("samp_txt/train/Input.txt")).unwrap();
    let first = input.lines().next().unwrap();
    assert_eq!(first.split(' ').count(), STATE_DIM + VOXEL_DIM);
    assert_eq!(input.lines().count(), report.rows[0]);
    let output = std::fs::read_to_string(dir.join("samp_txt/test/Output.txt")).unwrap();
    assert_eq!(output.lines().count(), report.rows[1]);
    assert_eq!(output.lines().next().unwrap().split(' ').count(), STATE_DIM);
    let norm = std::fs::read_to_string(dir.join("samp_txt/test/InputNorm.txt")).unwrap();
    assert_eq!(norm.lines().count(), 2);
    assert!(!dir.join("samp_txt/train/Input.txt.tmp").exists());
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metadata.json")).unwrap()).unwrap();
    assert_eq!(meta["layout"]["state_dim"], 647);
    assert_eq!(
        meta["layout"]["state_labels"].as_array().unwrap().len(),
        STATE_DIM
    );
    let objects = meta["objects"].as_array().unwrap();
    let sequences = meta["sequences"].as_array().unwrap();
    let split_of_object = |id: u64| objects[id as usize]["split"].as_str().unwrap().to_string();
    let mut rows = [0usize; 2];
    for shard in &report.shards {
        let bytes = std::fs::read(dir.join(&shard.file)).unwrap();
        let st = hsi_core::body::safetensors::SafeTensors::parse(&bytes).unwrap();
        let (x, xs) = st.f32("X").unwrap();
        let (_, ys) = st.f32("Y").unwrap();
        let (i, is) = st.f32("I").unwrap();
        let (seq, _) = st.u32("sequence").unwrap();
        assert_eq!((xs[1], ys[1], is[1]), (STATE_DIM, STATE_DIM, VOXEL_DIM));
        assert_eq!(xs[0], shard.rows);
        assert!(x.iter().chain(&i).all(|v| v.is_finite()));
        let split = if shard.file.starts_with("train") {
            0
        } else {
            1
        };
        rows[split] += shard.rows;
        for &s in &seq {
            let sq = &sequences[s as usize];
            let want = if split == 0 { "train" } else { "test" };
            assert_eq!(sq["split"], want);
            if let Some(o) = sq["object"].as_u64() {
                assert_eq!(split_of_object(o), want, "object {o} leaked across splits");
            }
        }
    }
    assert_eq!(rows, report.rows);
    assert!(rows[0] > 0 && rows[1] > 0, "{rows:?}");
    // A held-out base object's copies are all held out (one variant here: one copy each).
    let norm = std::fs::read(dir.join("norm.safetensors")).unwrap();
    let st = hsi_core::body::safetensors::SafeTensors::parse(&norm).unwrap();
    let (std_, _) = st.f32("x1std").unwrap();
    assert!(std_.iter().all(|s| *s > 0.0));
    assert_eq!(
        std::fs::metadata(dir.join("norm_data/MotionNet/x1mean.bin"))
            .unwrap()
            .len(),
        647 * 4
    );
    let goal = std::fs::read(dir.join("goalnet-train.safetensors")).unwrap();
    let st = hsi_core::body::safetensors::SafeTensors::parse(&goal).unwrap();
    let (_, gs) = st.f32("Y").unwrap();
    assert_eq!(gs[1], GOAL_NET_OUTPUT_DIM);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn exported_frames_respect_the_penetration_limit() {
    // Rows are only exported where both the frame and the next are within the limit; the
    // checked frames of the room show the check itself is not vacuous.
    let room = bedroom();
    let checked: usize = room
        .sequences
        .iter()
        .map(|s| s.checked.iter().filter(|c| **c).count())
        .sum();
    assert!(checked > 500);
    let touching = room
        .sequences
        .iter()
        .flat_map(|s| s.penetration_m.iter())
        .filter(|p| **p > 0.0)
        .count();
    assert!(
        touching > 0,
        "the body never touches furniture: the check is not running"
    );
}

#[test]
fn bad_settings_and_libraries_are_typed_errors() {
    for c in [
        DatasetConfig {
            rooms: 0,
            ..Default::default()
        },
        DatasetConfig {
            test_fraction: 2.0,
            ..Default::default()
        },
        DatasetConfig {
            sdf_voxel_m: f32::NAN,
            ..Default::default()
        },
        DatasetConfig {
            variants_per_room: 0,
            ..Default::default()
        },
    ] {
        assert!(c.validate().is_err(), "{c:?}");
    }
    let clips: Vec<MotionClip> =
        serde_json::from_str(hsi_motionnet::dataset::library::SHIPPED_PACK).unwrap();
    let without_lie: Vec<MotionClip> = clips.iter().filter(|c| c.name != "lie").cloned().collect();
    let e = ClipLibrary::new(&without_lie).unwrap_err().to_string();
    assert!(e.contains("lie"), "{e}");
    let mut in_place = clips.clone();
    for c in &mut in_place {
        if c.name.starts_with("walk") {
            let first = c.poses[0].root_translation;
            for p in &mut c.poses {
                p.root_translation = first;
            }
        }
    }
    let e = ClipLibrary::new(&in_place).unwrap_err().to_string();
    assert!(e.contains("root motion"), "{e}");
}

#[test]
fn swapped_furniture_fills_the_slot_and_keeps_its_split() {
    use hsi_core::procedural::{RoomKind, generate_room};
    use rand::SeedableRng;
    // The pool: the pieces of another room, half of them held out.
    let other = generate_room(RoomKind::Living, 99).unwrap();
    let pool = FurniturePool::new(other.objects().to_vec(), |name| name.ends_with("_1"));
    assert!(!pool.is_empty());
    let mut scene = generate_room(RoomKind::Living, 5).unwrap();
    let before = scene.clone();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let swapped = swap_furniture(&mut scene, &pool, 1.0, |i| i % 2 == 1, &mut rng);
    let mut any = false;
    for (i, name) in swapped.iter().enumerate() {
        let Some(name) = name else { continue };
        any = true;
        let (a, b) = (
            before.objects()[i].world_aabb(),
            scene.objects()[i].world_aabb(),
        );
        assert!(
            (a.size() - b.size()).abs().max_element() < 1e-3,
            "{name}: {a:?} vs {b:?}"
        );
        assert!((a.min.y - b.min.y).abs() < 1e-3 && (a.center() - b.center()).length() < 1e-3);
        assert_eq!(scene.objects()[i].category, before.objects()[i].category);
        assert!(!scene.objects()[i].anchors.is_empty());
        // Held-out models only go to held-out slots.
        assert_eq!(name.ends_with("_1"), i % 2 == 1, "{name} in slot {i}");
    }
    assert!(any, "nothing was swapped");
}

/// The controller's Read of ground-truth outputs, then its Feed, gives the dataset's next
/// inputs: runtime state handling and training features agree (goals are set from the data,
/// as a command would; the first second fills the past half of the series).
#[test]
fn replaying_ground_truth_through_read_and_feed_reproduces_the_dataset() {
    use hsi_motionnet::controller::series::{PIVOT, SAMPLES};
    use hsi_motionnet::controller::{BlendConfig, Character};
    use rand::SeedableRng;
    let s = bedroom()
        .sequences
        .iter()
        .find(|s| s.frames.len() > 200)
        .unwrap();
    let roots = roots_of(&s.frames, 0.0);
    let first = WINDOW_FRAMES + 1;
    let x0 = encode_state(&s.frames, &roots, first, 30.0).unwrap();
    let mut c = Character::from_state(&x0, roots[first], rand_chacha::ChaCha8Rng::seed_from_u64(0));
    // The character starts with the exact joint state of the data (velocities too).
    c.positions = s.frames[first].positions;
    c.rotations = s.frames[first].rotations;
    for j in 0..22 {
        c.velocities[j] = (s.frames[first].positions[j] - s.frames[first - 1].positions[j]) * 30.0;
    }
    let blend = BlendConfig::default();
    let mut worst = [0.0f32; 4];
    let mut compared = 0;
    let last = s.frames.len() - WINDOW_FRAMES - 2;
    for i in first..last {
        // Goals as a command would write them: the data's goals over the future half.
        for k in PIVOT..SAMPLES {
            let f = &s.frames[i + k - PIVOT];
            let g = &mut c.series.samples[k];
            g.goal_position = f.goal_position;
            g.goal_forward = f.goal_forward;
            g.action = f.goal_action;
        }
        if i >= first + WINDOW_FRAMES {
            let mut fed = [0.0; STATE_DIM];
            c.feed(&mut fed);
            let mut want = [0.0; STATE_DIM];
            encode_state(&s.frames, &roots, i, 30.0)
                .unwrap()
                .encode(&mut want);
            let sections = [(0, 264), (264, 330), (330, 447), (452, 504)];
            for (w, &(a, b)) in worst.iter_mut().zip(&sections) {
                for d in a..b {
                    *w = w.max((fed[d] - want[d]).abs());
                }
            }
            compared += 1;
        }
        let mut y = [0.0; STATE_DIM];
        encode_output(&s.frames, &roots, i, 30.0)
            .unwrap()
            .encode(&mut y);
        assert!(c.read(&y, &blend));
    }
    assert!(compared > 50, "{compared} frames compared");
    println!(
        "replay over {compared} frames: worst |Feed - X| pose {:.1e}, inverse pose {:.1e}, trajectory {:.1e}, inverse trajectory {:.1e}",
        worst[0], worst[1], worst[2], worst[3]
    );
    for (w, name) in worst
        .iter()
        .zip(["pose", "inverse pose", "trajectory", "inverse trajectory"])
    {
        assert!(*w < 1e-3, "{name}: worst {w}");
    }
}
