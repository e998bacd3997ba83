"""Held-out learning curve: exports saved checkpoints and evaluates each with `hsi eval interphys`.

    python -m python.train.interphys.eval_curve --run /tmp/ip_sit --checkpoints /tmp/snaps/*.pt \
        --hsi target/release/hsi --trials 512 --seed 1 --out docs/bench/interphys_sit_curve.csv

Each checkpoint (a copy of the run's `checkpoint.pt` taken during training) is exported with the
run's `config.json` to a temporary policy folder and evaluated on held-out objects (the same
trials for every checkpoint). The CSV has one row per checkpoint: samples, success_rate,
mean_episode_s, fall_rate, final_distance_cm and success per object (`success_chair`, ...).
"""

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile

import torch


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run", required=True, help="training folder (its config.json is used)")
    p.add_argument("--checkpoints", nargs="+", required=True)
    p.add_argument("--hsi", default="target/release/hsi")
    p.add_argument("--trials", type=int, default=512)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--distance", default="1,10")
    p.add_argument("--sit-depth-max", type=float, default=None,
                   help="passed to hsi eval interphys (sit targets capped at this depth; default: off)")
    p.add_argument("--out", required=True)
    a = p.parse_args()
    rows = []
    for ck_path in a.checkpoints:
        samples = torch.load(ck_path, weights_only=False, map_location="cpu")["state"]["samples"]
        with tempfile.TemporaryDirectory() as tmp:
            run = os.path.join(tmp, "run")
            os.makedirs(run)
            shutil.copy(os.path.join(a.run, "config.json"), run)
            shutil.copy(os.path.join(a.run, "log.csv"), run)
            shutil.copy(ck_path, os.path.join(run, "checkpoint.pt"))
            pol = os.path.join(tmp, "policy")
            subprocess.run([sys.executable, "-m", "python.train.interphys.export_onnx", "--run", run, "--out", pol],
                           check=True, stdout=subprocess.DEVNULL)
            task = json.load(open(os.path.join(run, "config.json")))["task"]
            out = subprocess.run([a.hsi, "eval", "interphys", "--task", task, "--policy", pol, "--trials",
                                  str(a.trials), "--seed", str(a.seed), "--distance", a.distance, "--json"]
                                 + ([] if a.sit_depth_max is None else ["--sit-depth-max", str(a.sit_depth_max)]),
                                 check=True, capture_output=True, text=True).stdout
            r = json.loads(out)
        row = {"samples": samples, "success_rate": r["success_rate"], "mean_episode_s": round(r["mean_episode_s"], 3),
               "fall_rate": r["fall_rate"], "final_distance_cm": round(r["final_distance_cm"], 1)}
        for b in r.get("by_object", []):
            row[f"success_{b['object']}"] = round(b["success_rate"], 4)
        print(row, flush=True)
        rows.append(row)
    rows.sort(key=lambda r: r["samples"])
    with open(a.out, "w", newline="") as f:
        keys = list(dict.fromkeys(k for r in rows for k in r))
        w = csv.DictWriter(f, fieldnames=keys, restval="")
        w.writeheader()
        w.writerows(rows)
    print("wrote", a.out)


if __name__ == "__main__":
    main()
