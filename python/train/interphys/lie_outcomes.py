"""Where lie trials end: the first episode of each environment on a held-out bed, run to the
time limit with a checkpoint's mean action, sorted by how it ended.

    python -m python.train.interphys.lie_outcomes --policy runs/lie/checkpoint.pt --trials 512

`hsi eval interphys --task lie` says how often the character lies down; this says what it does
instead. Each trial falls in one class (first match wins):
- `success`: pelvis and head within the success radius of their targets at some point;
- `fell`: the episode ended by a fall;
- `near_target`: the pelvis ended within 0.5 m of its target, but pelvis and head not both
  within the radius (sitting on the bed, or lying off the mark);
- `beside`: the pelvis ended within 1.2 m of the target, horizontally (standing at the bed);
- `away`: farther (it never got there).
The pelvis's final height and distance to its target are given per class (not the distance for
`away`: targets beyond `--observe-within` are observed at that range). The pelvis target is read
from the observation (its first three goal features, in the character's heading frame) on the
last step before the end, as the environments reset on their own.
"""

import argparse
import json
import math

import numpy as np
import torch

import hsi_interphys

from .eval_from_clip import controller

GOAL_AT = 114  # the goal features follow the 114-D character + object state
LIE_SUCCESS_M = 0.3  # crates/physics-policy/src/task.rs
CLASSES = ["success", "fell", "near_target", "beside", "away"]


def parse():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", required=True, help="a lie checkpoint.pt, or `zero`")
    p.add_argument("--trials", type=int, default=512)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--distance", default="1,10", help="bed distance range LO,HI, metres")
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--observe-within", type=float, default=1.5)
    p.add_argument("--hidden", default="512,256")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--json", action="store_true")
    return p.parse_args()


def main():
    a = parse()
    torch.set_num_threads(a.threads)
    n = a.trials
    lo, hi = (float(x) for x in a.distance.split(","))
    env = hsi_interphys.VecEnv("lie", n, seed=a.seed, threads=a.threads, distance_m=(lo, hi),
                               held_out=True, episode_s=a.seconds,
                               observe_within_m=math.inf if a.observe_within is None else a.observe_within)
    act, _ = controller(a.policy, env, a.hidden)
    obs = env.reset()
    alive = np.ones(n, bool)
    succ, fell = np.zeros(n, bool), np.zeros(n, bool)
    last_obs = obs.copy()
    last_goal = np.full(n, np.inf)
    for _ in range(int(round(a.seconds * 30))):
        o2, _, done, trunc, _ = env.step(act(obs).astype(np.float32))
        info = env.info()
        succ |= alive & ~np.isnan(info["first_success_s"])
        fell |= alive & done & ~trunc
        # Before an episode ends, its observation is the one of the step it ends on.
        keep = alive & ~done
        last_obs[keep] = o2[keep]
        last_goal[alive] = info["goal_distance_m"][alive]
        alive &= ~done
        obs = o2
        if not alive.any():
            break
    pelvis_to_target = last_obs[:, GOAL_AT:GOAL_AT + 3]
    dist = np.linalg.norm(pelvis_to_target, axis=1)
    horiz = np.linalg.norm(pelvis_to_target[:, [0, 2]], axis=1)
    height = last_obs[:, 0]
    cls = np.where(succ, 0, np.where(fell, 1, np.where((dist < 0.5) & (last_goal >= LIE_SUCCESS_M), 2,
                                                       np.where(horiz < 1.2, 3, 4))))
    out = {"policy": a.policy, "trials": n, "seed": a.seed, "distance_m": [lo, hi], "seconds": a.seconds,
           "observe_within_m": a.observe_within, "classes": {}}
    for k, name in enumerate(CLASSES):
        m = cls == k
        out["classes"][name] = {"trials": int(m.sum()), "share": float(m.mean()),
                                "pelvis_height_m": float(height[m].mean()) if m.any() else None,
                                "pelvis_to_target_m": float(dist[m].mean()) if m.any() and name != "away" else None}
    if a.json:
        print(json.dumps(out, indent=1))
        return
    print(f"{a.policy}: {n} held-out lie trials, {lo:g}-{hi:g} m, {a.seconds:g} s, seed {a.seed}")
    print(f"{'ended':<20} {'trials':>6} {'share':>7} {'pelvis height':>14} {'pelvis to target':>17}")
    for name, r in out["classes"].items():
        h = "" if r["pelvis_height_m"] is None else f"{r['pelvis_height_m']:.2f} m"
        d = "" if r["pelvis_to_target_m"] is None else f"{r['pelvis_to_target_m']:.2f} m"
        print(f"{name:<20} {r['trials']:>6} {r['share']:>7.1%} {h:>14} {d:>17}")


if __name__ == "__main__":
    main()
