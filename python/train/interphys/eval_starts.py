"""`hsi eval interphys` split by how the trial starts. The evaluation starts half its trials in
the rest pose and half in a random frame of the task's reference clips (hybrid initialisation,
as IsaacGymEnvs and InterScene evaluate), each facing a random way with the object 1-10 m off in
any direction. Training with `--track-gaits` places the object ahead of a walk start instead, so
a walk start with the seat behind never trains. This script runs the same held-out episodes
per start kind, so the falls can be told apart:

    python -m python.train.interphys.eval_starts --policy runs/sit_arrival/checkpoint.pt --observe-within 1.5

Start kinds: `rest` (rest pose, any heading), `reference` (a reference frame, object in any
direction: the evaluation's other half) and `aimed` (a reference frame, a walk's object within
`GAIT_AIM_RAD` of its heading, as training places it). Each environment's first episode counts,
for up to `--seconds`. Reported per kind: `success_rate`, `fell`, `fell_3s` (fell within the
first 3 s) and `up_s` (mean time before a fall or the end).
"""

import argparse
import json
import math

import numpy as np
import torch

import hsi_interphys

from .eval_from_clip import controller

KINDS = {
    "rest": dict(rsi_probability=0.0, track_gait_starts=False),
    "reference": dict(rsi_probability=1.0, track_gait_starts=False),
    "aimed": dict(rsi_probability=1.0, track_gait_starts=True),
}


def parse():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", required=True, help="checkpoint.pt or `zero`")
    p.add_argument("--task", default="sit", choices=["sit", "lie"])
    p.add_argument("--envs", type=int, default=256, help="trials per start kind")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--distance", default="1,10", help="object distance range LO,HI in metres")
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--observe-within", type=float, default=None,
                   help="observe objects within this range (m), as the shipped card does")
    p.add_argument("--kinds", default="rest,reference,aimed")
    p.add_argument("--hidden", default="512,256")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--json", action="store_true")
    return p.parse_args()


def run_kind(a, kind):
    lo, hi = (float(x) for x in a.distance.split(","))
    env = hsi_interphys.VecEnv(a.task, a.envs, seed=a.seed, threads=a.threads, distance_m=(lo, hi),
                               held_out=True, episode_s=a.seconds,
                               observe_within_m=math.inf if a.observe_within is None else a.observe_within,
                               **KINDS[kind])
    act_fn, samples = controller(a.policy, env, a.hidden)
    obs = env.reset()
    n = a.envs
    alive = np.ones(n, bool)
    succ, fell = np.zeros(n, bool), np.zeros(n, bool)
    up = np.zeros(n)
    for t in range(int(round(a.seconds * 30))):
        obs, _, d, tr, _ = env.step(act_fn(obs).astype(np.float32))
        info = env.info()
        ok = ~np.isnan(info["first_success_s"])
        succ |= alive & ok
        up[alive] = (t + 1) / 30.0
        fell |= alive & d & ~tr
        alive &= ~d
        if not alive.any():
            break
    return {
        "kind": kind,
        "trials": n,
        "success_rate": round(float(succ.mean()), 4),
        "fell": round(float(fell.mean()), 4),
        "fell_3s": round(float((fell & (up <= 3.0)).mean()), 4),
        "up_s": round(float(up.mean()), 2),
        "samples": samples,
    }


def main():
    a = parse()
    torch.set_num_threads(a.threads)
    rows = [run_kind(a, k) for k in a.kinds.split(",")]
    if a.json:
        print(json.dumps({"policy": a.policy, "seed": a.seed, "distance": a.distance,
                          "observe_within_m": a.observe_within, "rows": rows}, indent=1))
    else:
        for r in rows:
            print(f"{r['kind']:>10}: success {100 * r['success_rate']:.1f} %, fell {100 * r['fell']:.1f} %"
                  f" ({100 * r['fell_3s']:.1f} % within 3 s), up {r['up_s']:.1f} s")


if __name__ == "__main__":
    main()
