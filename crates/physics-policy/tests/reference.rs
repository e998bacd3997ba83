//! Reference clips on the humanoid: which clips are cycles, and a cycle continued past its end
//! for tracking (no jump at the wrap, the gait travels on at the clip's speed).
#![allow(clippy::unwrap_used)]

use glam::Vec3;
use hsi_physics_policy::reference::{ReferenceMotion, START_CLIPS};
use hsi_physics_policy::state::heading;
use rand::SeedableRng;

#[test]
fn walks_are_cycles_and_sitting_down_is_not() {
    let r = ReferenceMotion::shipped().unwrap();
    for c in &r.clips {
        if c.name.starts_with("walk") {
            assert!(c.is_cycle(), "{}", c.name);
        }
        if c.name == "sit_enter" || c.name == "sit_exit" {
            assert!(!c.is_cycle(), "{}", c.name);
        }
    }
}

#[test]
fn a_cycle_continues_past_its_end_without_a_jump() {
    let r = ReferenceMotion::shipped().unwrap().only(&START_CLIPS);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut cycles = 0;
    for k in 0..40 {
        let yaw = 0.3 * k as f32 - 2.0;
        let origin = Vec3::new(1.0, 0.0, -2.0);
        let start = r.sample(&mut rng, origin, yaw).unwrap();
        let s0 = start.state(&r, 0).unwrap();
        let root = s0.pose.root_translation;
        assert!(Vec3::new(root.x - 1.0, 0.0, root.z + 2.0).length() < 1e-4);
        let dy = heading(s0.pose.rotations[0]) - yaw;
        assert!(
            dy.sin().abs() < 1e-3 && dy.cos() > 0.0,
            "heading off by {dy}"
        );
        if !r.clips[start.clip].name.starts_with("walk") {
            continue;
        }
        assert!(start.cycle);
        assert!(
            (0.8..1.5).contains(&start.travel_m_s),
            "{}",
            start.travel_m_s
        );
        cycles += 1;
        // Four seconds: three wraps of a 41-frame cycle.
        let mut last = root;
        for t in 1..=120 {
            let s = start.state(&r, t).unwrap();
            let p = s.pose.root_translation;
            let step = p.distance(last);
            assert!(step < 0.08, "frame {t}: the pelvis jumps {step} m");
            let v = (p - s.prev.root_translation) * s.fps;
            assert!(v.length() < 3.0, "frame {t}: velocity {v}");
            last = p;
        }
        let travel = last - root;
        let forward = Vec3::new(yaw.sin(), 0.0, yaw.cos());
        let speed = travel.dot(forward) / 4.0;
        assert!((0.8..1.5).contains(&speed), "walks on at {speed} m/s");
        assert!(Vec3::new(travel.x, 0.0, travel.z).length() < 1.2 * speed * 4.0);
    }
    assert!(cycles >= 5, "only {cycles} of 40 starts in a walk");
}

#[test]
fn a_held_first_frame_stays_at_rest_then_the_clip_plays_on() {
    let r = ReferenceMotion::shipped()
        .unwrap()
        .only(&["sit_enter", "sit_idle"]);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let (pelvis, facing) = (Vec3::new(2.0, 0.5, 1.0), Vec3::new(0.0, 0.0, -1.0));
    for _ in 0..8 {
        let mut placed = r.first_on_object(&mut rng, pelvis, facing).unwrap();
        // Only clips that start standing: sit_idle starts seated.
        assert_eq!(r.clips[placed.clip].name, "sit_enter");
        assert_eq!(placed.start_frame, 0);
        let unheld = placed.state(&r, 1).unwrap();
        placed.hold(12);
        let s0 = placed.state(&r, 0).unwrap();
        assert!(s0.pose.root_translation.y > 0.75, "not standing");
        for t in 0..=12 {
            let s = placed.state(&r, t).unwrap();
            assert_eq!(s.pose, s0.pose, "step {t} moved while held");
            assert_eq!(s.prev, s.pose, "step {t} is not at rest");
        }
        // Then frame 1 after frame 0, as without the hold one step after the start.
        assert_eq!(placed.state(&r, 13).unwrap(), unheld);
    }
    let seated = ReferenceMotion::shipped().unwrap().only(&["sit_idle"]);
    assert!(seated.first_on_object(&mut rng, pelvis, facing).is_none());
}

#[test]
fn demo_objects_are_observed_within_the_policys_range() {
    use hsi_physics_policy::TaskKind;
    use hsi_physics_policy::reference::demo_transitions;
    use hsi_physics_policy::state::{CHAR_OBJ_OBS, OFFSET_OBJECT};
    let r = ReferenceMotion::shipped().unwrap();
    let n = 256;
    let raw = demo_transitions(&r, TaskKind::Sit, n, 7, f32::INFINITY);
    let near = demo_transitions(&r, TaskKind::Sit, n, 7, 1.5);
    let dist = |v: &[f32], row: usize| {
        let o = &v[row * CHAR_OBJ_OBS + OFFSET_OBJECT..];
        (o[0] * o[0] + o[2] * o[2]).sqrt()
    };
    let far = (0..2 * n).filter(|&i| dist(&raw, i) > 1.6).count();
    assert!(far > n / 4, "walk clips place objects 1-10 m away ({far})");
    for i in 0..2 * n {
        assert!(dist(&near, i) <= 1.5 + 1e-4, "{i}: {}", dist(&near, i));
        let row = &near[i * CHAR_OBJ_OBS..(i + 1) * CHAR_OBJ_OBS];
        let same = &raw[i * CHAR_OBJ_OBS..(i + 1) * CHAR_OBJ_OBS];
        // The same draws: the character and the object's rotation are untouched.
        assert_eq!(row[..OFFSET_OBJECT], same[..OFFSET_OBJECT]);
        assert_eq!(row[OFFSET_OBJECT + 3..], same[OFFSET_OBJECT + 3..]);
        if dist(&raw, i) <= 1.5 {
            assert_eq!(row, same);
        }
    }
}
