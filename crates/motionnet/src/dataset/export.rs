//! Writes the dataset in SAMP's layout: MotionNet rows (X 647, Y 647, I 2048) in safetensors
//! shards per split, GoalNet samples (object cuboid 2048 -> pelvis target 6), normalisation
//! statistics of the training split (also as SAMP's raw `norm_data/*.bin`), and
//! `metadata.json` (layout, counts, objects, quality, timings), written last.

use super::generate::{DatasetConfig, RoomOutput, Split};
use super::safetensors::{Tensor, TensorData, to_bytes};
use crate::error::{MotionNetError, Result};
use crate::features::layout::*;
use crate::features::voxel::encode_no_target;
use crate::features::{encodable, encode_output, encode_state, roots_of};
use hsi_core::io::write_atomic;
use serde::Serialize;
use serde_json::json;
use std::path::{Path, PathBuf};

/// Running mean and standard deviation per dimension.
#[derive(Debug, Clone)]
struct Stats {
    n: u64,
    sum: Vec<f64>,
    sq: Vec<f64>,
}

impl Stats {
    fn new(dim: usize) -> Stats {
        Stats {
            n: 0,
            sum: vec![0.0; dim],
            sq: vec![0.0; dim],
        }
    }
    fn add(&mut self, x: &[f32]) {
        self.n += 1;
        for ((s, q), &v) in self.sum.iter_mut().zip(&mut self.sq).zip(x) {
            *s += v as f64;
            *q += (v as f64) * (v as f64);
        }
    }
    /// Mean and std; a std of (nearly) 0 becomes 1, as SAMP's `data_parser.py` does.
    fn mean_std(&self) -> (Vec<f32>, Vec<f32>) {
        let n = self.n.max(1) as f64;
        let mean: Vec<f64> = self.sum.iter().map(|s| s / n).collect();
        let std = self
            .sq
            .iter()
            .zip(&mean)
            .map(|(q, m)| {
                let s = (q / n - m * m).max(0.0).sqrt();
                if s < 1e-6 { 1.0 } else { s as f32 }
            })
            .collect();
        (mean.into_iter().map(|m| m as f32).collect(), std)
    }
}

/// Buffers rows of one split and writes them as shards.
struct ShardWriter {
    dir: PathBuf,
    prefix: &'static str,
    rows_per_shard: usize,
    x: Vec<f32>,
    y: Vec<f32>,
    i: Vec<f32>,
    sequence: Vec<u32>,
    frame: Vec<u32>,
    shards: Vec<ShardInfo>,
    rows: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct ShardInfo {
    pub file: String,
    pub rows: usize,
}

impl ShardWriter {
    fn new(dir: &Path, prefix: &'static str, rows_per_shard: usize) -> ShardWriter {
        ShardWriter {
            dir: dir.to_path_buf(),
            prefix,
            rows_per_shard,
            x: Vec::new(),
            y: Vec::new(),
            i: Vec::new(),
            sequence: Vec::new(),
            frame: Vec::new(),
            shards: Vec::new(),
            rows: 0,
        }
    }

    fn push(&mut self, x: &[f32], y: &[f32], i: &[f32], sequence: u32, frame: u32) -> Result<()> {
        self.x.extend_from_slice(x);
        self.y.extend_from_slice(y);
        self.i.extend_from_slice(i);
        self.sequence.push(sequence);
        self.frame.push(frame);
        self.rows += 1;
        if self.sequence.len() >= self.rows_per_shard {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<()> {
        let n = self.sequence.len();
        if n == 0 {
            return Ok(());
        }
        let file = format!("{}-{:05}.safetensors", self.prefix, self.shards.len());
        let bytes = to_bytes(
            &[
                Tensor {
                    name: "X",
                    shape: vec![n, STATE_DIM],
                    data: TensorData::F32(&self.x),
                },
                Tensor {
                    name: "Y",
                    shape: vec![n, STATE_DIM],
                    data: TensorData::F32(&self.y),
                },
                Tensor {
                    name: "I",
                    shape: vec![n, VOXEL_DIM],
                    data: TensorData::F32(&self.i),
                },
                Tensor {
                    name: "sequence",
                    shape: vec![n],
                    data: TensorData::U32(&self.sequence),
                },
                Tensor {
                    name: "frame",
                    shape: vec![n],
                    data: TensorData::U32(&self.frame),
                },
            ],
            &[("format", "hsi-samp-motionnet".into())],
        );
        write_atomic(&self.dir.join(&file), &bytes)?;
        self.shards.push(ShardInfo { file, rows: n });
        self.x.clear();
        self.y.clear();
        self.i.clear();
        self.sequence.clear();
        self.frame.clear();
        Ok(())
    }
}

/// What to write besides the safetensors shards.
#[derive(Debug, Clone, Copy)]
pub struct ExportOptions {
    pub rows_per_shard: usize,
    /// Also write SAMP_Training's text layout (`samp_txt/{train,test}/Input.txt`, `Output.txt`,
    /// `Sequences.txt`, `InputNorm.txt`, `OutputNorm.txt`; space-separated, 5 decimals), so the
    /// original training code reads this data unchanged. About 8 bytes per value.
    pub samp_txt: bool,
}

impl Default for ExportOptions {
    fn default() -> Self {
        ExportOptions {
            rows_per_shard: 4096,
            samp_txt: false,
        }
    }
}

/// SAMP_Training's text files of one split, written to temporary names and renamed at the end.
struct TxtWriter {
    dir: PathBuf,
    input: std::io::BufWriter<std::fs::File>,
    output: std::io::BufWriter<std::fs::File>,
    sequences: std::io::BufWriter<std::fs::File>,
}

fn create(path: &Path) -> Result<std::io::BufWriter<std::fs::File>> {
    let f = std::fs::File::create(path).map_err(|e| io_err(path, e))?;
    Ok(std::io::BufWriter::with_capacity(1 << 20, f))
}

fn write_row(w: &mut impl std::io::Write, parts: &[&[f32]], path: &Path) -> Result<()> {
    let mut first = true;
    for part in parts {
        for v in *part {
            let sep = if first { "" } else { " " };
            first = false;
            write!(w, "{sep}{v:.5}").map_err(|e| io_err(path, e))?;
        }
    }
    writeln!(w).map_err(|e| io_err(path, e))
}

impl TxtWriter {
    fn new(dir: &Path) -> Result<TxtWriter> {
        std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        Ok(TxtWriter {
            dir: dir.to_path_buf(),
            input: create(&dir.join("Input.txt.tmp"))?,
            output: create(&dir.join("Output.txt.tmp"))?,
            sequences: create(&dir.join("Sequences.txt.tmp"))?,
        })
    }

    fn push(&mut self, x: &[f32], y: &[f32], i: &[f32], sequence: u32) -> Result<()> {
        use std::io::Write as _;
        write_row(&mut self.input, &[x, i], &self.dir.join("Input.txt"))?;
        write_row(&mut self.output, &[y], &self.dir.join("Output.txt"))?;
        writeln!(self.sequences, "{sequence}")
            .map_err(|e| io_err(&self.dir.join("Sequences.txt"), e))
    }

    fn finish(self, input_norm: &[&[f32]; 2], output_norm: &[&[f32]; 2]) -> Result<()> {
        use std::io::Write as _;
        for (mut w, name) in [
            (self.input, "Input.txt"),
            (self.output, "Output.txt"),
            (self.sequences, "Sequences.txt"),
        ] {
            let path = self.dir.join(name);
            w.flush().map_err(|e| io_err(&path, e))?;
            drop(w);
            std::fs::rename(self.dir.join(format!("{name}.tmp")), &path)
                .map_err(|e| io_err(&path, e))?;
        }
        for (rows, name) in [
            (input_norm, "InputNorm.txt"),
            (output_norm, "OutputNorm.txt"),
        ] {
            let path = self.dir.join(name);
            let mut text = Vec::new();
            for r in rows.iter() {
                write_row(&mut text, &[r], &path)?;
            }
            write_atomic(&path, &text)?;
        }
        Ok(())
    }
}

/// Distribution summary of a metric.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Summary {
    pub count: usize,
    pub mean: f32,
    pub p95: f32,
    pub max: f32,
}

impl Summary {
    pub fn of(mut v: Vec<f32>) -> Summary {
        if v.is_empty() {
            return Summary::default();
        }
        v.sort_by(f32::total_cmp);
        let n = v.len();
        Summary {
            count: n,
            mean: v.iter().sum::<f32>() / n as f32,
            p95: v[((n as f32 * 0.95) as usize).min(n - 1)],
            max: v[n - 1],
        }
    }
}

/// The quality figures of the composed data (before rejection) and of what was exported.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Quality {
    /// Deepest body vertex inside the target object, metres, over frames near it.
    pub penetration_m: Summary,
    pub penetration_over_limit_fraction: f32,
    /// Horizontal ankle motion while in contact, centimetres per frame.
    pub foot_skating_cm_per_frame: Summary,
    /// Seated frames: pelvis distance to the seat target, metres.
    pub sit_anchor_error_m: Summary,
    /// Lying frames: horizontal pelvis distance to the lying anchor, metres.
    pub lie_anchor_error_m: Summary,
    /// Frames not exported because they (or the next frame) went deeper than the limit.
    pub rejected_frames: usize,
    /// Per phase (walk, turn, sit_enter, seated, ...): checked frames, share over the limit,
    /// mean depth.
    pub penetration_by_phase: std::collections::BTreeMap<&'static str, PhaseQuality>,
}

#[derive(Debug, Clone, Default, Serialize)]
pub struct PhaseQuality {
    pub frames: usize,
    pub over_limit_fraction: f32,
    pub mean_m: f32,
}

/// What the export wrote, also the body of `metadata.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ExportReport {
    pub rows: [usize; 2],
    pub minutes_per_action: [[f32; ACTION_COUNT]; 2],
    pub frames_composed: usize,
    pub minutes_composed: f32,
    pub object_instances: [usize; 2],
    pub goal_net_samples: [usize; 2],
    pub sequences: usize,
    pub quality: Quality,
    pub shards: Vec<ShardInfo>,
}

fn split_index(s: Split) -> usize {
    match s {
        Split::Train => 0,
        Split::Test => 1,
    }
}

fn write_bin(path: &Path, v: &[f32]) -> Result<()> {
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    write_atomic(path, &bytes)?;
    Ok(())
}

fn io_err(path: &Path, e: std::io::Error) -> MotionNetError {
    MotionNetError::File {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// Writes `rooms` to `dir` (created if missing). `extra` is merged into `metadata.json`
/// (timings, the command line).
pub fn export(
    rooms: &[RoomOutput],
    config: &DatasetConfig,
    dir: &Path,
    options: &ExportOptions,
    extra: serde_json::Value,
) -> Result<ExportReport> {
    let rows_per_shard = options.rows_per_shard;
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let mut txt = if options.samp_txt {
        Some([
            TxtWriter::new(&dir.join("samp_txt/train"))?,
            TxtWriter::new(&dir.join("samp_txt/test"))?,
        ])
    } else {
        None
    };
    let norm_dir = dir.join("norm_data");
    for sub in ["MotionNet", "GoalNet"] {
        let d = norm_dir.join(sub);
        std::fs::create_dir_all(&d).map_err(|e| io_err(&d, e))?;
    }
    let mut writers = [
        ShardWriter::new(dir, "train", rows_per_shard.max(1)),
        ShardWriter::new(dir, "test", rows_per_shard.max(1)),
    ];
    let (mut sx, mut sy, mut si) = (
        Stats::new(STATE_DIM),
        Stats::new(STATE_DIM),
        Stats::new(VOXEL_DIM),
    );
    let (mut gx, mut gy) = (Stats::new(VOXEL_DIM), Stats::new(GOAL_NET_OUTPUT_DIM));
    let mut goal_net: [(Vec<f32>, Vec<f32>); 2] = Default::default();
    let mut minutes = [[0.0f32; ACTION_COUNT]; 2];
    let mut objects = Vec::new();
    let mut object_ids = Vec::new();
    let mut sequences = Vec::new();
    let (mut pen, mut skate, mut sit_err, mut lie_err) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut rejected = 0usize;
    let mut by_phase: std::collections::BTreeMap<&'static str, PhaseQuality> = Default::default();
    let mut frames_composed = 0usize;
    let mut x = [0.0f32; STATE_DIM];
    let mut y = [0.0f32; STATE_DIM];
    let mut cells = [0.0f32; VOXEL_DIM];
    for room in rooms {
        let base = objects.len() as u32;
        for (k, o) in room.objects.iter().enumerate() {
            let mut o = o.clone();
            o.id = base + k as u32;
            objects.push(o);
        }
        object_ids.push(base);
        for s in &room.sequences {
            let seq_id = sequences.len() as u32;
            let n = s.frames.len();
            frames_composed += n;
            let split = split_index(s.split);
            let roots = roots_of(&s.frames, 0.0);
            // Quality over every composed frame.
            for i in 0..n {
                if s.checked[i] {
                    pen.push(s.penetration_m[i]);
                    let e = by_phase.entry(s.track.phase[i].name()).or_default();
                    e.frames += 1;
                    e.mean_m += s.penetration_m[i];
                    if s.penetration_m[i] > config.max_penetration_m {
                        e.over_limit_fraction += 1.0;
                    }
                }
                if i > 0 {
                    for (c, j) in [(3usize, 7usize), (4, 3)] {
                        if s.frames[i].contacts[c] > 0.5 && s.frames[i - 1].contacts[c] > 0.5 {
                            let d = s.frames[i].positions[j] - s.frames[i - 1].positions[j];
                            skate.push(100.0 * (d.x * d.x + d.z * d.z).sqrt());
                        }
                    }
                }
                if let Some(it) = &s.interaction {
                    let p = s.frames[i].positions[0];
                    match s.track.phase[i] {
                        super::Phase::Seated if it.lie.is_none() => {
                            sit_err.push(p.distance(it.seat.pelvis))
                        }
                        super::Phase::Lying => {
                            if let Some(b) = it.lie {
                                // Against the anchor itself, so a slide off a headboard counts.
                                let d = p - b.pelvis;
                                lie_err.push((d.x * d.x + d.z * d.z).sqrt());
                            }
                        }
                        _ => {}
                    }
                }
            }
            let mut rows = 0usize;
            for i in 0..n.saturating_sub(1) {
                if !encodable(n, i) || !encodable(n, i + 1) {
                    continue;
                }
                if s.penetration_m[i] > config.max_penetration_m
                    || s.penetration_m[i + 1] > config.max_penetration_m
                {
                    rejected += 1;
                    continue;
                }
                encode_state(&s.frames, &roots, i, super::compose::FPS)?.encode(&mut x);
                encode_output(&s.frames, &roots, i, super::compose::FPS)?.encode(&mut y);
                match (&s.cuboid, s.track.target_active[i]) {
                    (Some(c), true) => c.encode_in_root(&roots[i], &mut cells),
                    _ => encode_no_target(&mut cells),
                }
                if split == 0 {
                    sx.add(&x);
                    sy.add(&y);
                    si.add(&cells);
                }
                let style = s.frames[i].style;
                let a = (0..ACTION_COUNT)
                    .max_by(|&p, &q| style[p].total_cmp(&style[q]))
                    .unwrap_or(0);
                minutes[split][a] += 1.0 / (super::compose::FPS * 60.0);
                writers[split].push(&x, &y, &cells, seq_id, i as u32)?;
                if let Some(t) = &mut txt {
                    t[split].push(&x, &y, &cells, seq_id)?;
                }
                rows += 1;
            }
            if let (Some(c), Some(label)) = (&s.cuboid, s.goal_net) {
                c.encode_in_object(&mut cells);
                if split == 0 {
                    gx.add(&cells);
                    gy.add(&label);
                }
                goal_net[split].0.extend_from_slice(&cells);
                goal_net[split].1.extend_from_slice(&label);
            }
            sequences.push(json!({
                "id": seq_id,
                "room": s.room,
                "variant": s.variant,
                "kind": s.kind,
                "split": s.split,
                "object": s.object.map(|o| object_ids[object_ids.len() - 1] + o as u32),
                "frames": n,
                "rows": rows,
                "pelvis_correction_m": s.interaction.map(|i| i.pelvis_correction.to_array()),
                "max_penetration_m": s.penetration_m.iter().copied().fold(0.0f32, f32::max),
                "frames_over_limit": s.penetration_m.iter().filter(|&&p| p > config.max_penetration_m).count(),
            }));
        }
    }
    for w in &mut writers {
        w.flush()?;
    }
    for (split, name) in [
        (0usize, "goalnet-train.safetensors"),
        (1, "goalnet-test.safetensors"),
    ] {
        let (gxs, gys) = &goal_net[split];
        let m = gys.len() / GOAL_NET_OUTPUT_DIM;
        let bytes = to_bytes(
            &[
                Tensor {
                    name: "X",
                    shape: vec![m, VOXEL_DIM],
                    data: TensorData::F32(gxs),
                },
                Tensor {
                    name: "Y",
                    shape: vec![m, GOAL_NET_OUTPUT_DIM],
                    data: TensorData::F32(gys),
                },
            ],
            &[("format", "hsi-samp-goalnet".into())],
        );
        write_atomic(&dir.join(name), &bytes)?;
    }
    let (x1m, x1s) = sx.mean_std();
    let (x2m, x2s) = si.mean_std();
    let (ym, ys) = sy.mean_std();
    if let Some(t) = txt {
        // SAMP_Training reads the training split's statistics in both folders.
        let input_mean: Vec<f32> = x1m.iter().chain(&x2m).copied().collect();
        let input_std: Vec<f32> = x1s.iter().chain(&x2s).copied().collect();
        for w in t {
            w.finish(&[&input_mean, &input_std], &[&ym, &ys])?;
        }
    }
    let (gxm, gxs) = gx.mean_std();
    let (gym, gys) = gy.mean_std();
    let norm = to_bytes(
        &[
            Tensor {
                name: "x1mean",
                shape: vec![STATE_DIM],
                data: TensorData::F32(&x1m),
            },
            Tensor {
                name: "x1std",
                shape: vec![STATE_DIM],
                data: TensorData::F32(&x1s),
            },
            Tensor {
                name: "x2mean",
                shape: vec![VOXEL_DIM],
                data: TensorData::F32(&x2m),
            },
            Tensor {
                name: "x2std",
                shape: vec![VOXEL_DIM],
                data: TensorData::F32(&x2s),
            },
            Tensor {
                name: "Ymean",
                shape: vec![STATE_DIM],
                data: TensorData::F32(&ym),
            },
            Tensor {
                name: "Ystd",
                shape: vec![STATE_DIM],
                data: TensorData::F32(&ys),
            },
            Tensor {
                name: "goalnet_Xmean",
                shape: vec![VOXEL_DIM],
                data: TensorData::F32(&gxm),
            },
            Tensor {
                name: "goalnet_Xstd",
                shape: vec![VOXEL_DIM],
                data: TensorData::F32(&gxs),
            },
            Tensor {
                name: "goalnet_Ymean",
                shape: vec![GOAL_NET_OUTPUT_DIM],
                data: TensorData::F32(&gym),
            },
            Tensor {
                name: "goalnet_Ystd",
                shape: vec![GOAL_NET_OUTPUT_DIM],
                data: TensorData::F32(&gys),
            },
        ],
        &[("split", "train".into())],
    );
    write_atomic(&dir.join("norm.safetensors"), &norm)?;
    let mn = norm_dir.join("MotionNet");
    for (name, v) in [
        ("x1mean", &x1m),
        ("x1std", &x1s),
        ("x2mean", &x2m),
        ("x2std", &x2s),
        ("Ymean", &ym),
        ("Ystd", &ys),
    ] {
        write_bin(&mn.join(format!("{name}.bin")), v)?;
    }
    let gn = norm_dir.join("GoalNet");
    for (name, v) in [
        ("Xmean", &gxm),
        ("Xstd", &gxs),
        ("Ymean", &gym),
        ("Ystd", &gys),
    ] {
        write_bin(&gn.join(format!("{name}.bin")), v)?;
    }
    let over = pen
        .iter()
        .filter(|&&p| p > config.max_penetration_m)
        .count();
    for e in by_phase.values_mut() {
        let n = e.frames.max(1) as f32;
        e.mean_m /= n;
        e.over_limit_fraction /= n;
    }
    let quality = Quality {
        penetration_over_limit_fraction: over as f32 / pen.len().max(1) as f32,
        penetration_m: Summary::of(pen),
        foot_skating_cm_per_frame: Summary::of(skate),
        sit_anchor_error_m: Summary::of(sit_err),
        lie_anchor_error_m: Summary::of(lie_err),
        rejected_frames: rejected,
        penetration_by_phase: by_phase,
    };
    let count = |s: Split| objects.iter().filter(|o| o.split == s).count();
    let mut shards = writers[0].shards.clone();
    shards.extend(writers[1].shards.iter().cloned());
    let report = ExportReport {
        rows: [writers[0].rows, writers[1].rows],
        minutes_per_action: minutes,
        frames_composed,
        minutes_composed: frames_composed as f32 / (super::compose::FPS * 60.0),
        object_instances: [count(Split::Train), count(Split::Test)],
        goal_net_samples: [goal_net[0].1.len() / 6, goal_net[1].1.len() / 6],
        sequences: sequences.len(),
        quality,
        shards,
    };
    let sections: Vec<_> = SECTIONS.iter().collect();
    let meta = json!({
        "format": "hsi-samp",
        "version": 1,
        "fps": super::compose::FPS,
        "config": config,
        "layout": {
            "state_dim": STATE_DIM,
            "voxel_dim": VOXEL_DIM,
            "goal_net_output_dim": GOAL_NET_OUTPUT_DIM,
            "keys": KEYS,
            "pivot_key": PIVOT_KEY,
            "key_step_frames": KEY_STEP_FRAMES,
            "actions": ACTIONS,
            "contacts": CONTACTS,
            "joints": hsi_core::skeleton::JOINT_NAMES,
            "state_sections": sections,
            "voxel": "8x8x8 cells, index y*64 + x*8 + z, each [centre xyz relative to the root (MotionNet) or the object centre (GoalNet), occupancy]",
            "goal_net_output": "pelvis target position xyz and forward xyz in the object-centre frame",
            "y": "frame i+1 in frame i's root, trajectory-end and pivot-goal frames",
            "state_labels": state_labels(),
        },
        "tensors": {
            "motionnet_shards": "X [n,647], Y [n,647], I [n,2048] float32; sequence [n], frame [n] uint32",
            "goalnet": "X [m,2048], Y [m,6] float32",
            "norm": "norm.safetensors (train split; std 0 -> 1) and norm_data/{MotionNet,GoalNet}/*.bin (raw float32, SAMP's layout)",
        },
        "splits": {"by": "base object: a held-out object's rescaled copies are all in test; free-locomotion sequences split by room variant"},
        "report": &report,
        "objects": objects,
        "sequences": sequences,
        "run": extra,
    });
    let text = serde_json::to_string_pretty(&meta).map_err(|e| MotionNetError::File {
        path: dir.join("metadata.json"),
        reason: e.to_string(),
    })?;
    write_atomic(&dir.join("metadata.json"), text.as_bytes())?;
    Ok(report)
}
