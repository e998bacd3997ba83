"""Success when an episode starts part-way through an interaction clip on the object (e.g.
standing in front of the seat at the start of `sit_enter`): the last metre of the task, which
`hsi eval interphys` (starts 1-10 m away) cannot isolate.

    python -m python.train.interphys.eval_from_clip --policy runs/sit_near/checkpoint.pt
    python -m python.train.interphys.eval_from_clip --policy playback   # the clip through PD alone
    python -m python.train.interphys.eval_from_clip --policy zero       # PD targets at the offsets

Trials run on the held-out procedural objects by default, with the policy's mean action (plus
`--noise`, to see what training rollouts meet). Each environment's first episode counts, for up
to `--seconds`. Results are split by the pelvis height at the start (standing, part-way down,
seated): `success` (pelvis ever within the success radius), `seated_at_end` (within it when the
time is up), `fell` and the mean tracking reward. `--json` prints them as JSON.
"""

import argparse
import json
import math

import numpy as np
import torch

import hsi_interphys

from .networks import Actor

BINS = [("seated", 0.0, 0.6), ("part-way", 0.6, 0.75), ("standing", 0.75, 9.0)]


def parse():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", required=True, help="checkpoint.pt, `playback` or `zero`")
    p.add_argument("--task", default="sit", choices=["sit", "lie"])
    p.add_argument("--clips", default="sit_enter")
    p.add_argument("--trials", type=int, default=512)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--noise", type=float, default=0.0)
    p.add_argument("--arrival", type=float, default=0.0,
                   help="share of arrival starts (sit_enter's first frame turned away by up to"
                        " --arrival-turn; see train.py --arrival)")
    p.add_argument("--arrival-turn", type=float, default=3.14159)
    p.add_argument("--object-kinds", default="",
                   help="comma-separated procedural kinds to draw (default: all of the task's)")
    p.add_argument("--training-objects", action="store_true", help="use the training objects, not the held-out ones")
    p.add_argument("--observe-within", type=float, default=None,
                   help="observe objects within this range, metres (train.py --observe-within; default:"
                        " as they are)")
    p.add_argument("--hidden", default="512,256")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--json", action="store_true")
    return p.parse_args()


def controller(policy, env, hidden):
    """`(act, samples)`: `act(obs) -> actions` for a checkpoint (its mean action), `playback`
    (the tracked clip through PD alone) or `zero`; `samples` is the checkpoint's training count
    (None for the baselines)."""
    n = env.num_envs
    if policy == "playback":
        return (lambda obs: np.nan_to_num(env.reference_actions())), None
    if policy == "zero":
        return (lambda obs: np.zeros((n, env.action_dim), np.float32)), None
    actor = Actor(env.obs_dim, env.action_dim, tuple(int(x) for x in hidden.split(",")))
    ck = torch.load(policy, weights_only=False)
    actor.load_state_dict(ck["actor"])

    def act(obs):
        with torch.no_grad():
            return actor(torch.from_numpy(obs)).numpy()

    return act, ck.get("state", {}).get("samples")


def main():
    a = parse()
    torch.set_num_threads(a.threads)
    n = a.trials
    env = hsi_interphys.VecEnv(a.task, n, seed=a.seed, threads=a.threads, interaction_start=1.0,
                               interaction_clips=a.clips.split(","), tracking=True,
                               held_out=not a.training_objects, episode_s=a.seconds,
                               arrival=a.arrival, arrival_turn_rad=min(a.arrival_turn, math.pi),
                               observe_within_m=math.inf if a.observe_within is None else a.observe_within,
                               object_kinds=[k for k in a.object_kinds.split(",") if k] or None)
    act_fn, _ = controller(a.policy, env, a.hidden)
    rng = np.random.default_rng(a.seed)
    obs = env.reset()
    h0 = obs[:, 0].copy()
    alive = np.ones(n, bool)
    succ, fell, seated = (np.zeros(n, bool) for _ in range(3))
    track, steps = np.zeros(n), np.zeros(n)
    for t in range(int(round(a.seconds * 30))):
        act = act_fn(obs)
        act = act + a.noise * rng.standard_normal(act.shape)
        obs, _, done, trunc, _ = env.step(act.astype(np.float32))
        info = env.info()
        succ |= alive & ~np.isnan(info["first_success_s"])
        fell |= alive & done & ~trunc
        seated |= alive & trunc & info["success"]
        track[alive] += info["tracking"][alive]
        steps[alive] += 1
        alive &= ~done
    seated |= alive & info["success"]
    out = {"policy": a.policy, "clips": a.clips, "trials": n, "seed": a.seed, "noise": a.noise,
           "arrival": a.arrival, "arrival_turn_rad": a.arrival_turn,
           "observe_within_m": a.observe_within,
           "held_out": not a.training_objects, "seconds": a.seconds, "starts": {}}
    for name, lo, hi in BINS:
        m = (h0 >= lo) & (h0 < hi)
        if m.any():
            out["starts"][name] = {"trials": int(m.sum()), "success_rate": float(succ[m].mean()),
                                   "seated_at_end": float(seated[m].mean()), "fell": float(fell[m].mean()),
                                   "tracking_reward": float(np.mean(track[m] / np.maximum(steps[m], 1)))}
    if a.json:
        print(json.dumps(out, indent=1))
        return
    print(f"{a.policy}: {n} starts in {a.clips}, seed {a.seed}, noise {a.noise},"
          f" arrivals {a.arrival:.0%} (turn up to {a.arrival_turn:.2f} rad)")
    print(f"{'start':<10} {'trials':>6} {'success':>8} {'seated at end':>14} {'fell':>6} {'tracking':>9}")
    for name, r in out["starts"].items():
        print(f"{name:<10} {r['trials']:>6} {r['success_rate']:>8.1%} {r['seated_at_end']:>14.1%} {r['fell']:>6.1%}"
              f" {r['tracking_reward']:>9.3f}")


if __name__ == "__main__":
    main()
