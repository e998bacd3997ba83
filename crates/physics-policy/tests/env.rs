//! Environments: determinism, robustness under random actions, features that agree between the
//! simulated and the kinematic (reference) path, and clear errors.
#![allow(clippy::unwrap_used)]

use glam::Vec3;
use hsi_physics_policy::env::write_observation;
use hsi_physics_policy::humanoid::{DOF_COUNT, HumanoidSpec};
use hsi_physics_policy::reference::{ReferenceMotion, kinematic_states};
use hsi_physics_policy::sim::{BodyStates, HumanoidSim, SimConfig};
use hsi_physics_policy::state::{CHAR_OBS, OFFSET_OBJECT, character_features};
use hsi_physics_policy::task::Goal;
use hsi_physics_policy::{Env, EnvConfig, TaskKind, VecEnv};
use rand::{Rng, SeedableRng};
use std::sync::Arc;

fn shipped() -> Arc<ReferenceMotion> {
    Arc::new(ReferenceMotion::shipped().expect("the shipped clips load"))
}

fn random_actions(rng: &mut impl Rng, n: usize) -> Vec<f32> {
    (0..n * DOF_COUNT)
        .map(|_| rng.random_range(-1.0..1.0f32))
        .collect()
}

#[test]
fn same_seed_same_episode() {
    let r = shipped();
    for task in [TaskKind::Sit, TaskKind::Carry] {
        let mut c = EnvConfig::new(task, 7);
        c.perturb = true;
        let mut a = VecEnv::new(&c, 4, 2, r.clone()).unwrap();
        let mut b = VecEnv::new(&c, 4, 1, r.clone()).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for _ in 0..120 {
            let act = random_actions(&mut rng, 4);
            a.step(&act).unwrap();
            b.step(&act).unwrap();
            assert_eq!(a.obs, b.obs);
            assert_eq!(a.reward, b.reward);
        }
    }
}

#[test]
fn a_million_physics_steps_of_random_actions_stay_finite() {
    // 250,000 control steps x 4 substeps, all tasks, with perturbations.
    let r = shipped();
    let mut total = 0usize;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for (k, task) in TaskKind::ALL.into_iter().enumerate() {
        let mut c = EnvConfig::new(task, k as u64);
        c.perturb = true;
        let n = 16;
        let mut v = VecEnv::new(&c, n, 2, r.clone()).unwrap();
        for _ in 0..3907 {
            v.step(&random_actions(&mut rng, n)).unwrap();
            total += n * 4;
            assert!(
                v.obs.iter().all(|x| x.is_finite()),
                "{task:?}: non-finite observation"
            );
            for (i, info) in v.info.iter().enumerate() {
                assert!(!info.exploded, "{task:?}: env {i} exploded");
            }
            for e in v.envs() {
                let s = e.states();
                for b in 0..15 {
                    assert!(
                        s.linvel[b].length() < 100.0,
                        "{task:?}: body {b} at {} m/s",
                        s.linvel[b].length()
                    );
                    assert!(s.position[b].length() < 1000.0);
                }
            }
        }
    }
    assert!(total >= 1_000_000, "{total}");
}

#[test]
fn kinematic_and_simulated_features_agree() {
    // A reference frame put into the simulator and read back gives the features the
    // discriminator's demonstrations are computed with.
    let r = shipped();
    let spec = HumanoidSpec::amp();
    let clip = r
        .clips
        .iter()
        .find(|c| c.name == "walk")
        .expect("walk clip");
    let (pose, prev) = (clip.poses[10], clip.poses[9]);
    let mut sim = HumanoidSim::new(spec.clone(), SimConfig::default());
    sim.set_pose(&pose, Some((&prev, clip.fps)));
    let mut s = BodyStates::default();
    sim.read(&mut s);
    let k = kinematic_states(&spec, &pose, &prev, clip.fps);
    let (mut fa, mut fb) = ([0.0f32; CHAR_OBS], [0.0f32; CHAR_OBS]);
    character_features(&spec, &s, &mut fa);
    character_features(&spec, &k, &mut fb);
    for i in 0..CHAR_OBS {
        assert!(
            (fa[i] - fb[i]).abs() < 2e-3,
            "feature {i}: simulated {} kinematic {}",
            fa[i],
            fb[i]
        );
    }
}

#[test]
fn observations_have_the_task_layout() {
    let r = shipped();
    for task in TaskKind::ALL {
        let v = VecEnv::new(&EnvConfig::new(task, 0), 2, 1, r.clone()).unwrap();
        assert_eq!(v.obs_dim(), 114 + task.goal_dim());
        assert_eq!(v.obs.len(), 2 * v.obs_dim());
        // Pelvis height first: standing, about 0.85 m.
        assert!((v.obs[0] - 0.85).abs() < 0.1, "{task:?}: {}", v.obs[0]);
    }
}

#[test]
fn bad_configs_and_buffers_are_errors() {
    let r = shipped();
    let mut c = EnvConfig::new(TaskKind::Sit, 0);
    c.distance_m = (5.0, 1.0);
    assert!(
        Env::new(c, r.clone())
            .err()
            .unwrap()
            .to_string()
            .contains("distance_m")
    );
    let mut c = EnvConfig::new(TaskKind::Sit, 0);
    c.episode_s = f32::NAN;
    assert!(Env::new(c, r.clone()).is_err());
    let mut v = VecEnv::new(&EnvConfig::new(TaskKind::Lie, 0), 3, 1, r.clone()).unwrap();
    let e = v.step(&[0.0; 10]).unwrap_err().to_string();
    assert!(e.contains("actions") && e.contains("84"), "{e}");
    assert!(VecEnv::new(&EnvConfig::new(TaskKind::Lie, 0), 0, 1, r).is_err());
}

#[test]
fn nan_actions_do_not_poison_the_simulation() {
    let r = shipped();
    let mut v = VecEnv::new(&EnvConfig::new(TaskKind::Sit, 0), 2, 1, r).unwrap();
    for _ in 0..30 {
        v.step(&vec![f32::NAN; 2 * DOF_COUNT]).unwrap();
        assert!(v.obs.iter().all(|x| x.is_finite()));
    }
}

#[test]
fn far_objects_are_observed_at_the_range_in_their_direction() {
    let r = shipped();
    let within = 4.0;
    for task in [TaskKind::Sit, TaskKind::Lie, TaskKind::Carry] {
        for seed in 0..4 {
            let mut c = EnvConfig::new(task, seed);
            c.distance_m = (6.0, 10.0);
            c.observe_within_m = within;
            let e = Env::new(c, r.clone()).unwrap();
            let n = task.obs_dim();
            let (mut got, mut want) = (vec![0.0; n], vec![0.0; n]);
            e.observe(&mut got);
            // The same state with the object (and every goal point of furniture) moved to
            // `within` of the pelvis along the horizontal line to it, observed as it is.
            let pelvis = e.states().position[0];
            let (at, rot) = e.object();
            let to = Vec3::new(at.x - pelvis.x, 0.0, at.z - pelvis.z);
            assert!(to.length() > within + 1.0, "{task:?} {seed}: {to}");
            let by = to.normalize() * within - to;
            let goal = match *e.goal() {
                Goal::Carry { target } => {
                    let t = Vec3::new(target.x - pelvis.x, 0.0, target.z - pelvis.z);
                    let t_by = if t.length() > within {
                        t.normalize() * within - t
                    } else {
                        Vec3::ZERO
                    };
                    Goal::Carry {
                        target: target + t_by,
                    }
                }
                g => g.translated(by),
            };
            write_observation(
                task,
                e.sim(),
                e.states(),
                (at + by, rot),
                &goal,
                f32::INFINITY,
                &mut want,
            );
            for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!((g - w).abs() < 1e-4, "{task:?} {seed}: obs[{i}] {g} vs {w}");
            }
            let seen = Vec3::new(got[OFFSET_OBJECT], 0.0, got[OFFSET_OBJECT + 2]).length();
            assert!((seen - within).abs() < 1e-4, "{seen}");
            // Observed as it is: the object is where it stands.
            let mut raw = vec![0.0; n];
            write_observation(
                task,
                e.sim(),
                e.states(),
                (at, rot),
                e.goal(),
                f32::INFINITY,
                &mut raw,
            );
            let seen = Vec3::new(raw[OFFSET_OBJECT], 0.0, raw[OFFSET_OBJECT + 2]).length();
            assert!(seen > within + 1.0, "{seen}");
        }
    }
    // Nearer objects are observed unchanged, and the range must be positive.
    let mut c = EnvConfig::new(TaskKind::Sit, 0);
    c.distance_m = (1.0, 2.0);
    let plain = Env::new(c.clone(), r.clone()).unwrap();
    c.observe_within_m = within;
    let ranged = Env::new(c.clone(), r.clone()).unwrap();
    let n = TaskKind::Sit.obs_dim();
    let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
    plain.observe(&mut a);
    ranged.observe(&mut b);
    assert_eq!(a, b);
    for bad in [0.0, -1.0, f32::NAN] {
        c.observe_within_m = bad;
        assert!(Env::new(c.clone(), r.clone()).is_err(), "{bad}");
    }
}

#[test]
fn furniture_goals_sit_on_the_object() {
    let r = shipped();
    for task in [TaskKind::Sit, TaskKind::Lie] {
        for seed in 0..5 {
            let e = Env::new(EnvConfig::new(task, seed), r.clone()).unwrap();
            let (asset, placement) = e.furniture().expect("furniture placed");
            let hsi_physics_policy::task::Goal::Furniture { pelvis, head, .. } = *e.goal() else {
                panic!("furniture goal")
            };
            // The target pelvis is above the (placed) mesh's footprint and below its top.
            let (c, size) = asset.bounds();
            let local =
                placement.rotation.inverse() * (pelvis - placement.translation) / placement.scale;
            assert!(
                (local - c)
                    .abs()
                    .cmple(size * 0.5 + Vec3::splat(0.15))
                    .all(),
                "{task:?} {seed}: {local} vs {c} {size}"
            );
            assert_eq!(head.is_some(), task == TaskKind::Lie);
            // Between 1 and 10 m (plus the object's extent) from the start.
            let d = Vec3::new(placement.translation.x, 0.0, placement.translation.z).length();
            assert!(d > 0.9 && d < 13.0, "{d}");
        }
    }
}

#[test]
fn set_distance_moves_later_objects_into_the_new_range() {
    let r = shipped();
    let mut v = VecEnv::new(&EnvConfig::new(TaskKind::Sit, 3), 16, 1, r).unwrap();
    // Horizontal distances from the start to each placed mesh's origin, which may sit up to
    // the object's extent from the drawn spot.
    let range = |v: &VecEnv| {
        v.envs()
            .iter()
            .map(|e| {
                let root = e.states().position[0];
                let (_, p) = e.furniture().expect("furniture placed");
                Vec3::new(p.translation.x - root.x, 0.0, p.translation.z - root.z).length()
            })
            .fold((f32::INFINITY, 0.0f32), |(lo, hi), d| {
                (lo.min(d), hi.max(d))
            })
    };
    v.set_distance((6.0, 8.0)).unwrap();
    v.reset();
    let (lo, hi) = range(&v);
    assert!(lo > 4.5 && hi < 10.0, "{lo} {hi}");
    v.set_distance((1.0, 1.5)).unwrap();
    v.reset();
    let (lo, hi) = range(&v);
    assert!(lo > 0.5 && hi < 3.0, "{lo} {hi}");
    let e = v.set_distance((2.0, f32::NAN)).unwrap_err().to_string();
    assert!(e.contains("distance_m"), "{e}");
}

#[test]
fn interaction_starts_put_the_character_on_the_goal() {
    let r = shipped();
    for task in [TaskKind::Sit, TaskKind::Lie] {
        let mut near = 0;
        for seed in 0..24 {
            let mut c = EnvConfig::new(task, seed);
            c.interaction_start_probability = 1.0;
            let mut e = Env::new(c, r.clone()).unwrap();
            assert!(e.started_on_object(), "{task:?} {seed}");
            assert_eq!(e.start_kind(), hsi_physics_policy::StartKind::OnObject);
            let hsi_physics_policy::task::Goal::Furniture { pelvis, head, .. } = *e.goal() else {
                panic!("furniture goal")
            };
            let root = e.states().position[0];
            let flat = Vec3::new(root.x - pelvis.x, 0.0, root.z - pelvis.z).length();
            // Frames of sitting down start within a step or two of the seat.
            assert!(flat < 0.9, "{task:?} {seed}: {flat}");
            if hsi_physics_policy::task::goal_distance(e.goal(), e.states(), None)
                < hsi_physics_policy::task::success_radius(task)
            {
                near += 1;
                // Seated or lying on the surface, never sunk into it.
                assert!(
                    root.y > pelvis.y - 0.12,
                    "{task:?} {seed}: {root} vs {pelvis}"
                );
            }
            if let Some(h) = head {
                // Lying along the bed: the head is at the head end.
                let hd = hsi_physics_policy::state::head_center(e.states());
                let to_head = Vec3::new(h.x - pelvis.x, 0.0, h.z - pelvis.z);
                let body = Vec3::new(hd.x - root.x, 0.0, hd.z - root.z);
                assert!(to_head.dot(body) > 0.0, "{task:?} {seed}");
            }
            let mut obs = vec![0.0; e.obs_dim()];
            let mut amp = vec![0.0; 114];
            for _ in 0..30 {
                let i = e.step(&[0.0; DOF_COUNT], &mut obs, &mut amp).unwrap();
                assert!(!i.exploded, "{task:?} {seed}");
                if i.done {
                    break;
                }
                assert!(i.interaction_start);
            }
        }
        assert!(near >= 6, "{task:?}: only {near} of 24 starts at the goal");
    }
    // Off by default: evaluation never starts on the object.
    let e = Env::new(EnvConfig::new(TaskKind::Sit, 0), r.clone()).unwrap();
    assert!(!e.started_on_object());
    let mut c = EnvConfig::new(TaskKind::Sit, 0);
    c.interaction_start_probability = 1.5;
    assert!(Env::new(c, r).is_err());
}

#[test]
fn seated_starts_clear_the_seat_and_playback_keeps_them_seated() {
    // A start sunk into the seat (the clips' legs are not the capsules, nor every seat as
    // shallow as the clip's) is thrown off it by the solver; playing the seated clip back
    // through the PD controllers must keep the body where the clip is.
    let r = shipped();
    let (mut clear, mut followed) = (0, 0);
    let n = 16;
    for seed in 0..n {
        let mut c = EnvConfig::new(TaskKind::Sit, seed);
        c.interaction_start_probability = 1.0;
        c.interaction_clips = vec!["sit_idle".into()];
        c.tracking = true;
        let mut e = Env::new(c, r.clone()).unwrap();
        assert!(e.started_on_object());
        if e.sim().furniture_penetration_m() <= 0.01 {
            clear += 1;
        }
        let mut obs = vec![0.0; e.obs_dim()];
        let mut amp = vec![0.0; 114];
        let mut track = Vec::new();
        for _ in 0..30 {
            let mut a = [0.0; DOF_COUNT];
            assert!(e.reference_action(&mut a));
            let i = e.step(&a, &mut obs, &mut amp).unwrap();
            assert!(
                i.tracking > 0.0 && i.tracking <= 1.0,
                "{seed}: {}",
                i.tracking
            );
            track.push(i.tracking);
            if i.done {
                break;
            }
        }
        let last = *track.last().unwrap();
        if track.len() == 30 && last > 0.6 {
            followed += 1;
        }
    }
    assert!(
        clear >= n - 1,
        "only {clear} of {n} seated starts clear the furniture"
    );
    assert!(
        followed >= n - 2,
        "playback stayed on the clip in only {followed} of {n}"
    );
    // Ordinary episodes and configurations without tracking pay none.
    let mut c = EnvConfig::new(TaskKind::Sit, 0);
    c.tracking = true;
    let mut e = Env::new(c, r.clone()).unwrap();
    let mut a = [0.0; DOF_COUNT];
    assert!(!e.reference_action(&mut a));
    let mut obs = vec![0.0; e.obs_dim()];
    let mut amp = vec![0.0; 114];
    assert_eq!(e.step(&a, &mut obs, &mut amp).unwrap().tracking, 0.0);
    let mut c = EnvConfig::new(TaskKind::Sit, 0);
    c.interaction_start_probability = 1.0;
    let mut e = Env::new(c, r.clone()).unwrap();
    assert_eq!(e.step(&a, &mut obs, &mut amp).unwrap().tracking, 0.0);
    // Clip prefixes that name nothing are a configuration error.
    let mut c = EnvConfig::new(TaskKind::Sit, 0);
    c.interaction_start_probability = 0.5;
    c.interaction_clips = vec!["no_such_clip".into()];
    let e = Env::new(c, r).err().unwrap().to_string();
    assert!(e.contains("no_such_clip"), "{e}");
}

#[test]
fn gait_starts_face_the_object_and_track_the_walk_until_near_it() {
    let r = shipped();
    let mut gaits = 0;
    for seed in 0..24 {
        let mut c = EnvConfig::new(TaskKind::Sit, seed);
        c.rsi_probability = 1.0;
        c.distance_m = (3.0, 3.0);
        c.tracking = true;
        c.track_gait_starts = true;
        c.early_termination = false;
        let mut e = Env::new(c, r.clone()).unwrap();
        let mut a = [0.0; DOF_COUNT];
        if !e.reference_action(&mut a) {
            continue;
        }
        gaits += 1;
        let root = e.states().position[0];
        let hsi_physics_policy::task::Goal::Furniture { center, .. } = *e.goal() else {
            panic!("a sit goal");
        };
        let to = center - root;
        let off = hsi_physics_policy::state::yaw_of(to)
            - hsi_physics_policy::state::heading(e.states().rotation[0]);
        assert!(
            off.cos() > (hsi_physics_policy::env::GAIT_AIM_RAD + 0.05).cos(),
            "{seed}: the object is {off} rad off the heading"
        );
        let mut obs = vec![0.0; e.obs_dim()];
        let mut amp = vec![0.0; 114];
        let mut paid = Vec::new();
        for _ in 0..150 {
            if !e.reference_action(&mut a) {
                a = [0.0; DOF_COUNT];
            }
            paid.push(e.step(&a, &mut obs, &mut amp).unwrap().tracking);
        }
        // Paid on the way; stopped (for good) once the walk would reach the object.
        assert!(
            paid[..10].iter().all(|&t| t > 0.3),
            "{seed}: {:?}",
            &paid[..10]
        );
        let stop = paid.iter().position(|&t| t == 0.0).unwrap();
        assert!(stop < 90, "{seed}: still tracking after {stop} steps");
        assert!(paid[stop..].iter().all(|&t| t == 0.0), "{seed}");
    }
    assert!(gaits >= 4, "only {gaits} of 24 episodes start in a walk");
    // Off by default: an RSI start in a walk is not tracked.
    let mut c = EnvConfig::new(TaskKind::Sit, 0);
    c.rsi_probability = 1.0;
    c.tracking = true;
    let e = Env::new(c, r).unwrap();
    assert!(!e.reference_action(&mut [0.0; DOF_COUNT]));
}

#[test]
fn gait_aim_probability_leaves_some_walk_starts_turned_away_and_untracked() {
    use hsi_physics_policy::state::{heading, yaw_of};
    let r = shipped();
    let start = |seed, p: f32| {
        let mut c = EnvConfig::new(TaskKind::Sit, seed);
        c.rsi_probability = 1.0;
        c.distance_m = (3.0, 3.0);
        c.tracking = true;
        c.track_gait_starts = true;
        c.gait_aim_probability = p;
        let e = Env::new(c, r.clone()).unwrap();
        let tracked = e.reference_action(&mut [0.0; DOF_COUNT]);
        if tracked {
            assert_eq!(
                e.start_kind(),
                hsi_physics_policy::StartKind::Walk,
                "{seed}"
            );
        }
        let v = e.states().linvel[0];
        let walking = Vec3::new(v.x, 0.0, v.z).length() > 0.5;
        let hsi_physics_policy::task::Goal::Furniture { center, .. } = *e.goal() else {
            panic!("a sit goal");
        };
        let off = yaw_of(center - e.states().position[0]) - heading(e.states().rotation[0]);
        (
            tracked,
            walking,
            off.cos() < (hsi_physics_policy::env::GAIT_AIM_RAD + 0.05).cos(),
        )
    };
    let seeds = 0..48;
    let count = |p: f32| seeds.clone().filter(|&s| start(s, p).0).count();
    let (all, half) = (count(1.0), count(0.5));
    assert!(all >= 8, "only {all} of 48 starts are tracked walks");
    assert!(
        half > 0 && half < all,
        "{half} of {all} walk starts tracked at 0.5"
    );
    assert_eq!(count(0.0), 0, "a walk start was tracked at 0");
    // At 0 the walks keep their object anywhere: some walk away from it.
    let turned = seeds
        .clone()
        .map(|s| start(s, 0.0))
        .filter(|&(_, walking, off)| walking && off)
        .count();
    assert!(
        turned >= 3,
        "only {turned} walk starts face away from the object"
    );
    for bad in [-0.1, 1.5, f32::NAN] {
        let mut c = EnvConfig::new(TaskKind::Sit, 0);
        c.gait_aim_probability = bad;
        let e = Env::new(c, r.clone()).err().unwrap().to_string();
        assert!(e.contains("gait_aim_probability"), "{bad}: {e}");
    }
}

#[test]
fn arrival_starts_stand_turned_away_and_hold_the_reference_while_turning() {
    use hsi_physics_policy::env::ARRIVAL_S_PER_RAD;
    use hsi_physics_policy::state::heading;
    let r = shipped();
    let config = |seed, turn| {
        let mut c = EnvConfig::new(TaskKind::Sit, seed);
        c.interaction_start_probability = 1.0;
        c.interaction_clips = vec!["sit_enter".into()];
        c.arrival_probability = 1.0;
        c.arrival_turn_rad = turn;
        c.tracking = true;
        c.early_termination = false;
        c
    };
    let mut turned = 0;
    for seed in 0..12 {
        let straight = Env::new(config(seed, 0.0), r.clone()).unwrap();
        let mut e = Env::new(config(seed, std::f32::consts::PI), r.clone()).unwrap();
        assert!(e.started_on_object());
        assert!(e.states().position[0].y > 0.75, "{seed}: not standing");
        // The same draw, turned: the heading differs (and the start may have moved forward
        // to clear the seat, by up to 8 steps of 4 cm).
        let d = straight.states().position[0] - e.states().position[0];
        assert!(
            Vec3::new(d.x, 0.0, d.z).length() < 0.33,
            "{seed}: moved by {d}"
        );
        let off = heading(e.states().rotation[0]) - heading(straight.states().rotation[0]);
        let off = off.sin().atan2(off.cos()).abs();
        turned += usize::from(off > 1.0);
        // The reference holds the first frame for the turn, then sits down.
        let mut obs = vec![0.0; e.obs_dim()];
        let mut amp = vec![0.0; 114];
        let (mut first, mut a) = ([0.0; DOF_COUNT], [0.0; DOF_COUNT]);
        assert!(e.reference_action(&mut first));
        let mut held = 0;
        for _ in 0..90 {
            e.step(&[0.0; DOF_COUNT], &mut obs, &mut amp).unwrap();
            assert!(e.reference_action(&mut a));
            if a != first {
                break;
            }
            held += 1;
        }
        let want = 1.0 + (off * ARRIVAL_S_PER_RAD * hsi_physics_policy::CONTROL_HZ as f32).round();
        assert!(
            (held as f32 - want).abs() <= 1.5,
            "{seed}: held {held} steps for a turn of {off} rad (want {want})"
        );
    }
    assert!(
        turned >= 4,
        "only {turned} of 12 arrivals turned by over 1 rad"
    );
    // Off by default: starts on the object come from the clip as before.
    assert_eq!(EnvConfig::new(TaskKind::Sit, 0).arrival_probability, 0.0);
    let mut c = config(0, 1.0);
    c.arrival_turn_rad = 4.0;
    assert!(Env::new(c, r).is_err());
}

#[test]
fn object_kinds_limit_the_procedural_furniture() {
    use hsi_core::procedural::furniture::FurnitureKind;
    let r = shipped();
    let names = |kinds: Vec<FurnitureKind>| {
        let mut c = EnvConfig::new(TaskKind::Sit, 5);
        c.object_kinds = kinds;
        let v = VecEnv::new(&c, 24, 1, r.clone()).unwrap();
        let mut n: Vec<String> = v
            .envs()
            .iter()
            .map(|e| e.furniture().unwrap().0.name.clone())
            .collect();
        n.sort();
        n.dedup();
        n
    };
    assert_eq!(
        names(vec![FurnitureKind::Chair, FurnitureKind::LowStool]),
        ["chair", "low_stool"]
    );
    assert!(names(Vec::new()).len() >= 4, "{:?}", names(Vec::new()));
    let mut c = EnvConfig::new(TaskKind::Sit, 0);
    c.object_kinds = vec![FurnitureKind::BedSingle];
    let e = Env::new(c, r.clone()).err().unwrap().to_string();
    assert!(e.contains("bed_single") && e.contains("sit"), "{e}");
}

#[test]
fn seat_offsets_tell_seated_from_standing_in_front() {
    // The offset is the pelvis-to-target vector in the seat's frame: its length is the goal
    // distance; a seated start sits on the target or, on a seat deeper than the clip's legs
    // allow, in front of it at SEATED_CLIP_DEPTH_M; one standing in front of the seat is forward
    // and up. Capping the targets at that depth puts the seated starts on them.
    use hsi_physics_policy::env::SEATED_CLIP_DEPTH_M;
    let r = shipped();
    let mut obs = Vec::new();
    let mut amp = vec![0.0; 114];
    let mut moved = 0;
    for seed in 0..8 {
        for (clip, arrival, cap) in [
            ("sit_idle", 0.0, f32::INFINITY),
            ("sit_idle", 0.0, SEATED_CLIP_DEPTH_M),
            ("sit_enter", 1.0, f32::INFINITY),
        ] {
            let mut c = EnvConfig::new(TaskKind::Sit, seed);
            c.interaction_start_probability = 1.0;
            c.interaction_clips = vec![clip.into()];
            c.arrival_probability = arrival;
            c.arrival_turn_rad = 0.0;
            c.sit_depth_max_m = cap;
            let mut e = Env::new(c, r.clone()).unwrap();
            obs.resize(e.obs_dim(), 0.0);
            let o = e.seat_offset_m().unwrap();
            let depth = e.seat_depth_m().unwrap();
            assert!(depth <= cap, "{seed}: {depth} deeper than {cap}");
            let mut a = [0.0; DOF_COUNT];
            e.reference_action(&mut a);
            let info = e.step(&a, &mut obs, &mut amp).unwrap();
            let after = info.seat_offset_m.unwrap();
            assert!(
                (after.length() - info.goal_distance_m).abs() < 1e-4,
                "{seed} {clip}: {after} against {}",
                info.goal_distance_m
            );
            assert!(o.x.abs() < 0.05, "{seed} {clip}: off to the side {o}");
            if clip == "sit_idle" {
                assert!(o.y.abs() < 0.1, "{seed}: seated start {o}");
                if o.z > 0.01 {
                    moved += 1;
                    assert!(cap.is_infinite(), "{seed}: capped start moved {o}");
                    let at = depth - o.z;
                    assert!((0.3..0.4).contains(&at), "{seed}: seated {at} m deep");
                } else {
                    assert!(depth < SEATED_CLIP_DEPTH_M + 0.05, "{seed}: {depth}");
                }
            } else {
                assert!(o.z > 0.1 && o.y > 0.2, "{seed}: standing start {o}");
            }
        }
    }
    assert!(
        moved >= 3,
        "only {moved} of 8 seats were deeper than the clip"
    );
    let mut c = EnvConfig::new(TaskKind::Lie, 0);
    c.interaction_start_probability = 1.0;
    let e = Env::new(c, r.clone()).unwrap();
    assert_eq!(e.seat_offset_m(), None);
    let e = Env::new(EnvConfig::new(TaskKind::Carry, 0), r.clone()).unwrap();
    assert_eq!(e.seat_offset_m(), None);
    for bad in [0.0, -1.0, f32::NAN] {
        let mut c = EnvConfig::new(TaskKind::Sit, 0);
        c.sit_depth_max_m = bad;
        let err = Env::new(c, r.clone()).err().unwrap().to_string();
        assert!(err.contains("sit_depth_max_m"), "{err}");
    }
}

#[test]
fn front_approach_walks_characters_behind_the_seat_round_to_its_front() {
    // The shaping only changes where the far term walks to, and only for a pelvis not yet in
    // front of the seat: there the reward is the sit reward towards the approach point; in
    // front it is the specified one. Same seed, same episode otherwise.
    use hsi_physics_policy::env::FRONT_ZONE_M;
    use hsi_physics_policy::task::sit_reward;
    let r = shipped();
    let (mut behind, mut ahead) = (0, 0);
    let mut obs = Vec::new();
    let mut amp = vec![0.0; 114];
    for seed in 0..24 {
        let mut c = EnvConfig::new(TaskKind::Sit, seed);
        c.distance_m = (1.0, 2.5);
        let mut plain = Env::new(c.clone(), r.clone()).unwrap();
        c.front_approach_m = 0.6;
        let mut shaped = Env::new(c, r.clone()).unwrap();
        obs.resize(plain.obs_dim(), 0.0);
        let a = [0.0; DOF_COUNT];
        let p = plain.step(&a, &mut obs, &mut amp).unwrap();
        let s = shaped.step(&a, &mut obs, &mut amp).unwrap();
        assert_eq!(plain.states().position, shaped.states().position, "{seed}");
        let o = shaped.seat_offset_m().unwrap();
        let Goal::Furniture { pelvis, center, .. } = *shaped.goal() else {
            panic!("{seed}: not a furniture goal");
        };
        if o.z >= FRONT_ZONE_M {
            ahead += 1;
            assert_eq!(p.reward, s.reward, "{seed}: in front, {o}");
            assert_eq!(shaped.front_approach_point(), None, "{seed}");
        } else {
            behind += 1;
            // 0.6 m in front of the target: where the pelvis's offset from the target, less
            // 0.6 m forward, puts it.
            let point = shaped.front_approach_point().unwrap();
            let pos = shaped.states().position[0];
            let want = Vec3::new(o.x, o.y, o.z - 0.6).length();
            assert!((pos.distance(point) - want).abs() < 1e-4, "{seed}");
            assert!((point.y - pelvis.y).abs() < 1e-6, "{seed}");
            assert_eq!(
                s.reward,
                sit_reward(shaped.states(), point, pelvis),
                "{seed}"
            );
            assert_eq!(
                p.reward,
                sit_reward(plain.states(), center, pelvis),
                "{seed}"
            );
            assert_ne!(p.reward, s.reward, "{seed}");
        }
    }
    assert!(
        behind >= 3 && ahead >= 3,
        "{behind} behind, {ahead} in front"
    );
    let mut c = EnvConfig::new(TaskKind::Sit, 0);
    c.front_approach_m = -0.1;
    let err = Env::new(c, r).err().unwrap().to_string();
    assert!(err.contains("front_approach_m"), "{err}");
}
