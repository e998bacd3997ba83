"""Exports a trained InterPhys policy to ONNX for the Rust runtime (`OnnxPolicy`).

    python -m python.train.interphys.export_onnx --run /tmp/interphys_sit --out assets/models/interphys/sit

Writes `policy.onnx` (`obs [n, obs_dim] -> action [n, 28]`: the action mean, the observation
normaliser inside the graph), `model_card.json` (task, sizes, training samples and time, the
learning curve's last rows) and copies `log.csv` as `training_log.csv`. The export is checked
against PyTorch with onnxruntime.
"""

import argparse
import csv
import datetime
import json
import os
import shutil

import numpy as np
import torch

from .networks import Actor

OBS_DIM = {"sit": 141, "lie": 144, "carry": 120, "carry-weights": 121}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run", required=True, help="training folder (checkpoint.pt, config.json, log.csv)")
    p.add_argument("--out", required=True)
    p.add_argument("--observe-within", type=float, default=None,
                   help="observe objects within this range (m) at inference although training did"
                        " not (default: the run's --observe-within, if any); recorded in the card")
    a = p.parse_args()
    cfg = json.load(open(os.path.join(a.run, "config.json")))
    ck = torch.load(os.path.join(a.run, "checkpoint.pt"), weights_only=False)
    task = cfg["task"]
    hidden = tuple(int(x) for x in cfg["hidden"].split(","))
    actor = Actor(OBS_DIM[task], 28, hidden, cfg["log_std"])
    actor.load_state_dict(ck["actor"])
    actor.eval()
    os.makedirs(a.out, exist_ok=True)
    path = os.path.join(a.out, "policy.onnx")
    x = torch.randn(4, OBS_DIM[task])
    torch.onnx.export(actor, (x,), path, input_names=["obs"], output_names=["action"],
                      dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}}, opset_version=17,
                      dynamo=False)
    import onnxruntime as ort

    s = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
    xs = np.random.default_rng(0).normal(size=(64, OBS_DIM[task])).astype(np.float32) * 2
    got = s.run(None, {"obs": xs})[0]
    want = actor(torch.from_numpy(xs)).detach().numpy()
    err = float(np.abs(got - want).max())
    assert err < 1e-4, err
    rows = list(csv.DictReader(open(os.path.join(a.run, "log.csv"))))
    shutil.copy(os.path.join(a.run, "log.csv"), os.path.join(a.out, "training_log.csv"))
    st = ck["state"]
    card = {
        "task": task,
        "obs_dim": OBS_DIM[task],
        "action_dim": 28,
        "architecture": {"actor_hidden": list(hidden), "activation": "relu", "log_std": cfg["log_std"],
                         "discriminator_hidden": [int(v) for v in cfg["disc_hidden"].split(",")]},
        "training": {
            "algorithm": "PPO + AMP (discriminator on 2 x 114-D character+object features, gradient penalty)",
            "samples": st["samples"], "iterations": st["iteration"], "seconds": round(st["seconds"]),
            "envs": cfg["envs"], "horizon": cfg["horizon"], "w_task": cfg["w_task"], "w_style": cfg["w_style"],
            "assist": cfg.get("assist"), "assist_fade": cfg.get("assist_fade"),
            "machine": "2 vCPU, no GPU",
            "command": "python -m python.train.interphys.train " + " ".join(
                f"--{k.replace('_', '-')} {v}" for k, v in cfg.items() if k not in ("resume",) and v is not None),
            "last_log_rows": rows[-3:],
        },
        "onnx_check_max_abs_diff": err,
        "date": datetime.date.today().isoformat(),
        "evaluation": {},
    }
    trained = cfg.get("observe_within")
    within = trained if a.observe_within is None else a.observe_within
    if within is not None:
        card["observe_within_m"] = within
    if a.observe_within is not None:
        seen = f"within {trained} m" if trained else "as they were"
        card["observe_within_source"] = (
            "training --observe-within" if trained == within
            else f"export_onnx --observe-within: applied at inference only, training observed objects {seen}")
    json.dump(card, open(os.path.join(a.out, "model_card.json"), "w"), indent=1)
    print(f"wrote {path} (max |onnx - torch| = {err:.2e})")


if __name__ == "__main__":
    main()
