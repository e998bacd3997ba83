"""Walking to the object from a walk: episodes that start in a frame of the walk cycles, facing
a held-out object (within Rust's `GAIT_AIM_RAD`) `--distance` away. It isolates the approach,
which `hsi eval interphys` (rest-pose or reference starts, any heading, 1-10 m) mixes with turning
and sitting.

    python -m python.train.interphys.eval_from_gait --policy runs/sit_track/checkpoint.pt
    python -m python.train.interphys.eval_from_gait --policy playback   # the walk through PD alone
    python -m python.train.interphys.eval_from_gait --policy zero
    python -m python.train.interphys.eval_from_gait --policy zero playback runs/*/snap_*.pt --out curve.csv

Each environment's first episode counts, for up to `--seconds`; environments whose start is not
a walk frame (idles) are left out, so about 40 % of `--envs` are trials. Reported: `success_rate`
(the task's success test), `reached_1m` (the pelvis came within 1 m of the target at some time),
`fell`, `up_s` (mean time before a fall or the end), `closed_m` (mean of the start distance less
the closest approach) and the mean tracking reward while the walk was still tracked.
"""

import argparse
import csv
import json
import math

import numpy as np
import torch

import hsi_interphys

from .eval_from_clip import controller


def parse():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", required=True, nargs="+",
                   help="checkpoint.pt, `playback` or `zero`; several make a curve (see --out)")
    p.add_argument("--task", default="sit", choices=["sit", "lie"])
    p.add_argument("--envs", type=int, default=640)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--distance", default="2,4", help="object distance range LO,HI in metres")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--observe-within", type=float, default=None,
                   help="observe objects within this range, metres (train.py --observe-within; default:"
                        " as they are)")
    p.add_argument("--hidden", default="512,256")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--json", action="store_true")
    p.add_argument("--out", help="also write one CSV row per policy here (with its checkpoint's samples)")
    return p.parse_args()


def evaluate(a, policy):
    n = a.envs
    dist = tuple(float(x) for x in a.distance.split(","))
    env = hsi_interphys.VecEnv(a.task, n, seed=a.seed, threads=a.threads, rsi_probability=1.0,
                               distance_m=dist, tracking=True, track_gait_starts=True,
                               held_out=True, episode_s=a.seconds,
                               observe_within_m=math.inf if a.observe_within is None else a.observe_within)
    act_fn, samples = controller(policy, env, a.hidden)
    obs = env.reset()
    gait = np.abs(env.reference_actions()).sum(1) > 0
    alive = np.ones(n, bool)
    succ, fell = np.zeros(n, bool), np.zeros(n, bool)
    up, track, tracked = np.zeros(n), np.zeros(n), np.zeros(n)
    start_d, closest = None, None
    for t in range(int(round(a.seconds * 30))):
        act = act_fn(obs)
        obs, _, done, trunc, _ = env.step(act.astype(np.float32))
        info = env.info()
        d = info["goal_distance_m"]
        if start_d is None:
            start_d, closest = d.copy(), d.copy()
        closest = np.where(alive, np.minimum(closest, d), closest)
        succ |= alive & ~np.isnan(info["first_success_s"])
        fell |= alive & done & ~trunc
        up[alive] += 1.0 / 30.0
        on = alive & (info["tracking"] > 0)
        track[on] += info["tracking"][on]
        tracked[on] += 1
        alive &= ~done
    g = gait
    return {"policy": policy, "samples": samples, "task": a.task, "trials": int(g.sum()), "seed": a.seed,
           "distance_m": list(dist), "seconds": a.seconds, "held_out": True,
           "success_rate": float(succ[g].mean()), "reached_1m": float((closest[g] < 1.0).mean()),
           "fell": float(fell[g].mean()), "up_s": float(up[g].mean()),
           "closed_m": float((start_d[g] - closest[g]).mean()),
           "start_distance_m": float(start_d[g].mean()),
           "tracking_reward": float((track[g] / np.maximum(tracked[g], 1)).mean()),
           "tracked_s": float(tracked[g].mean() / 30.0), "observe_within_m": a.observe_within}


def main():
    a = parse()
    torch.set_num_threads(a.threads)
    rows = []
    for policy in a.policy:
        out = evaluate(a, policy)
        rows.append(out)
        if a.json:
            print(json.dumps(out, indent=1))
            continue
        d = out["distance_m"]
        print(f"{policy}: {out['trials']} walk starts, {d[0]}-{d[1]} m from held-out objects, seed {a.seed}")
        for k in ("success_rate", "reached_1m", "fell"):
            print(f"  {k:<16} {out[k]:.1%}")
        for k in ("up_s", "closed_m", "start_distance_m", "tracking_reward", "tracked_s"):
            print(f"  {k:<16} {out[k]:.2f}")
    if a.out:
        keys = [k for k in rows[0] if k not in ("task", "held_out", "distance_m")]
        with open(a.out, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(keys)
            for r in rows:
                w.writerow([r[k] for k in keys])


if __name__ == "__main__":
    main()
