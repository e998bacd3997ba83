"""Exports trained MotionNet and GoalNet decoders to ONNX with SAMP's interface, copies the
normalisation files (raw float32, SAMP's names) and writes a model card, checking each model
against onnxruntime (rtol 1e-3, as SAMP's Torch2ONNX). The batch axis is dynamic, so many
characters step in one call; batch 1 is SAMP's shape.

    MotionNet: z [n,64], x1 [n,647], x2 [n,2048] -> Y_hat [n,647]
    GoalNet:   Z [n,3],  Cond [n,2048]           -> Y_hat [n,6]

    python -m samp.export_onnx --data /tmp/samp --motionnet runs/motionnet --goalnet runs/goalnet \
        --out ../../assets/models/samp
"""

import argparse
import datetime
import json
import os
import shutil

import numpy as np
import torch

from .models import GoalNet, GoalNetDecoder, MotionNet, STATE_DIM, VOXEL_DIM


def export(module, inputs, names, path, opset):
    module.eval()
    torch.onnx.export(module, inputs, path, input_names=names, output_names=["Y_hat"],
                      dynamic_axes={n: {0: "batch"} for n in names + ["Y_hat"]},
                      opset_version=opset, dynamo=False)
    import onnxruntime as ort

    sess = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
    got = sess.run(None, {n: t.numpy() for n, t in zip(names, inputs)})[0]
    with torch.no_grad():
        want = module(*inputs).numpy()
    err = float(np.abs(got - want).max())
    np.testing.assert_allclose(got, want, rtol=1e-3, atol=1e-4)
    return err


def write_golden(folder, motion_decoder, goal, path):
    """Raw inputs and torch's raw outputs for two held-out rows (and two GoalNet samples), so
    the Rust runtime's normalisation + ONNX Runtime path is checked against the trainer."""
    from .loader import SampExport

    data = SampExport(folder)
    norms = {k: torch.from_numpy(np.array(v, dtype=np.float32)) for k, v in data.norms().items()}
    x, _, v = data.motionnet("test", shard=0)
    rows = [0, len(x) // 2]
    x1 = torch.from_numpy(np.array(x[rows]))
    x2 = torch.from_numpy(np.array(v[rows]))
    g = torch.Generator().manual_seed(1)
    z = torch.randn(len(rows), motion_decoder.latent, generator=g) * 0.1
    with torch.no_grad():
        y = motion_decoder(z, (x1 - norms["x1mean"]) / norms["x1std"], (x2 - norms["x2mean"]) / norms["x2std"])
        y = y * norms["Ystd"] + norms["Ymean"]
        gx, _ = data.goalnet("test")
        cond = torch.from_numpy(np.array(gx[:2]))
        gz = torch.randn(2, goal.latent, generator=g)
        gy = goal.decode(gz, (cond - norms["goalnet_Xmean"]) / norms["goalnet_Xstd"])
        gy = gy * norms["goalnet_Ystd"] + norms["goalnet_Ymean"]
    out = {"about": "written by python/train/samp/export_onnx.py: raw inputs and torch's raw outputs",
           "motionnet": {"z": z.tolist(), "x1": x1.tolist(), "x2": x2.tolist(), "y": y.tolist()},
           "goalnet": {"z": gz.tolist(), "cond": cond.tolist(), "y": gy.tolist()}}
    with open(path, "w") as f:
        json.dump(out, f)


def start_state(folder):
    """The stillest fully-idle training row (pivot style idle = 1, smallest joint speeds)."""
    from .loader import SampExport

    data = SampExport(folder)
    x, _, _ = data.motionnet("train", shard=0)
    idle = x[:, 330 + 6 * 9 + 4]
    speed = np.abs(x[:, 0:264].reshape(-1, 22, 4, 3)[:, :, 3]).sum(axis=(1, 2))
    candidates = np.where(idle > 0.999)[0]
    if len(candidates) == 0:
        raise SystemExit(f"{folder}: no idle row in the first training shard")
    row = candidates[np.argmin(speed[candidates])]
    return [float(v) for v in x[row]]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="the export the models were trained on (norm data)")
    ap.add_argument("--motionnet", required=True, help="run folder of train_motionnet")
    ap.add_argument("--goalnet", required=True, help="run folder of train_goalnet")
    ap.add_argument("--out", required=True)
    ap.add_argument("--opset", type=int, default=17)
    ap.add_argument("--command", default="", help="the command lines that produced the runs, for the card")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)

    mstate = torch.load(os.path.join(args.motionnet, "checkpoint.pt"), weights_only=False)
    motion = MotionNet(**mstate["config"])
    motion.load_state_dict(mstate["model"])
    latent = mstate["config"]["latent"]
    g = torch.Generator().manual_seed(0)
    mi = (torch.randn(3, latent, generator=g) * 0.1, torch.randn(3, STATE_DIM, generator=g),
          torch.randn(3, VOXEL_DIM, generator=g))
    m_err = export(motion.decoder, mi, ["z", "x1", "x2"], os.path.join(args.out, "motionnet.onnx"), args.opset)

    gstate = torch.load(os.path.join(args.goalnet, "checkpoint.pt"), weights_only=False)
    goal = GoalNet()
    goal.load_state_dict(gstate["model"])
    gi = (torch.randn(3, goal.latent, generator=g), torch.randn(3, VOXEL_DIM, generator=g))
    g_err = export(GoalNetDecoder(goal), gi, ["Z", "Cond"], os.path.join(args.out, "goalnet.onnx"), args.opset)

    start = start_state(args.data)
    with open(os.path.join(args.out, "start_state.json"), "w") as f:
        json.dump({"about": "a standing idle frame of the training split: the X characters spawn with",
                   "x1": start}, f)

    write_golden(args.data, motion.decoder, goal, os.path.join(args.out, "golden.json"))

    src = os.path.join(args.data, "norm_data")
    dst = os.path.join(args.out, "norm_data")
    if os.path.exists(dst):
        shutil.rmtree(dst)
    shutil.copytree(src, dst)
    with open(os.path.join(args.data, "metadata.json")) as f:
        meta = json.load(f)
    mlog = mstate["log"]
    with open(os.path.join(args.goalnet, "log.json")) as f:
        glog = json.load(f)
    card = {
        "name": "hsi SAMP MotionNet + GoalNet",
        "date": datetime.date.today().isoformat(),
        "interface": {
            "motionnet": {"inputs": {"z": [None, latent], "x1": [None, STATE_DIM], "x2": [None, VOXEL_DIM]},
                          "output": {"Y_hat": [None, STATE_DIM]}, "latent_std_at_runtime": 0.1},
            "goalnet": {"inputs": {"Z": [None, goal.latent], "Cond": [None, VOXEL_DIM]}, "output": {"Y_hat": [None, 6]}},
            "normalisation": "norm_data/{MotionNet,GoalNet}/*.bin, raw little-endian float32 (SAMP's names)",
        },
        "architecture": {"motionnet": mstate["config"], "goalnet": {"latent": goal.latent, "cond": 64}},
        "training": {
            "data": {"format": meta["format"], "command": meta["run"]["command"],
                     "rows": meta["report"]["rows"], "minutes_per_action": meta["report"]["minutes_per_action"],
                     "split": meta["splits"]["by"]},
            "motionnet_args": mstate["args"], "goalnet_args": glog["args"],
            "motionnet_seconds": sum(e["train_s"] for e in mlog), "goalnet_seconds": glog["train_s"],
            "motionnet_epochs": len(mlog), "command": args.command,
            "machine": "2 vCPU VM, no GPU",
        },
        "metrics": {
            "motionnet_log": mlog,
            "motionnet_held_out_one_step_sum_mse": mlog[-1]["test_one_step"],
            "motionnet_held_out_rollout_sum_mse": mlog[-1]["test_rollout"],
            "goalnet_final": glog["log"][-1],
            "onnx_max_abs_diff_vs_torch": {"motionnet": m_err, "goalnet": g_err},
        },
        "files_bytes": {f: os.path.getsize(os.path.join(args.out, f)) for f in ("motionnet.onnx", "goalnet.onnx")},
    }
    with open(os.path.join(args.out, "model_card.json"), "w") as f:
        json.dump(card, f, indent=1)
    print(json.dumps({k: card[k] for k in ("files_bytes",)}), m_err, g_err)


if __name__ == "__main__":
    main()
