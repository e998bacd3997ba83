"""Behaviour-cloning warm start for the tracking bootstrap: teaches a policy checkpoint to do
what the PD playback of the interaction clips does, without forgetting what it does elsewhere.

    python -m python.train.interphys.bc_warmstart --run runs/sit_near --out /tmp/sit_bc

Two datasets, both on the current observation normaliser:
- *playback*: episodes that start on the object in a frame of `--clips` (e.g. part-way through
  sitting down), driven by the action that sets the PD targets to the clip's next frame
  (`VecEnv.reference_actions`, Rust's `Env::reference_action`) plus Gaussian noise
  (`--noise`, so the data covers the states a slightly wrong policy reaches, as in DART);
  labels are the noise-free actions;
- *self*: ordinary episodes (objects `--distance` away) driven by the checkpoint's own policy
  plus its exploration noise; labels are the checkpoint's own mean actions, so the clone keeps
  walking and standing as before.

The actor's mean is fit to both (MSE, `--self-weight` on the second); the critic, the
discriminator, the normaliser and the counters are copied unchanged, so `train.py --resume`
continues from the result. The policy never sees the clip: playback only labels states.
"""

import argparse
import copy
import json
import os
import time

import numpy as np
import torch

import hsi_interphys

from .networks import Actor


def parse():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run", required=True, help="folder with the checkpoint.pt to start from")
    p.add_argument("--out", required=True, help="folder for the warm-started checkpoint.pt")
    p.add_argument("--task", default="sit", choices=["sit", "lie"])
    p.add_argument("--clips", default="sit_enter", help="comma-separated clip name prefixes to play back")
    p.add_argument("--distance", default="0,1.5", help="object distance range of the self dataset")
    p.add_argument("--envs", type=int, default=128)
    p.add_argument("--steps", type=int, default=600, help="control steps per dataset (x envs samples)")
    p.add_argument("--noise", type=float, default=0.1, help="std of the noise added to playback actions")
    p.add_argument("--self-weight", type=float, default=1.0)
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--minibatch", type=int, default=1024)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--hidden", default="512,256")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2)
    return p.parse_args()


def playback_data(a):
    env = hsi_interphys.VecEnv(a.task, a.envs, seed=a.seed + 101, threads=a.threads,
                               interaction_start=1.0, interaction_clips=a.clips.split(","),
                               distance_m=tuple(float(x) for x in a.distance.split(",")))
    obs = env.reset()
    rng = np.random.default_rng(a.seed)
    xs, ys = [], []
    for _ in range(a.steps):
        ref = env.reference_actions()
        ok = ~np.isnan(ref).any(1)
        xs.append(obs[ok].copy())
        ys.append(ref[ok].copy())
        act = np.nan_to_num(ref) + a.noise * rng.standard_normal(ref.shape).astype(np.float32)
        obs, *_ = env.step(np.clip(act, -1.5, 1.5).astype(np.float32))
    return np.concatenate(xs), np.concatenate(ys)


@torch.no_grad()
def self_data(a, actor):
    env = hsi_interphys.VecEnv(a.task, a.envs, seed=a.seed + 202, threads=a.threads,
                               distance_m=tuple(float(x) for x in a.distance.split(",")))
    obs = torch.from_numpy(env.reset())
    std = torch.exp(actor.log_std)
    xs, ys = [], []
    for _ in range(a.steps):
        mu = actor(obs)
        xs.append(obs.numpy().copy())
        ys.append(mu.numpy().copy())
        o2, *_ = env.step((mu + std * torch.randn_like(mu)).numpy().astype(np.float32))
        obs = torch.from_numpy(o2)
    return np.concatenate(xs), np.concatenate(ys)


def main():
    a = parse()
    torch.manual_seed(a.seed)
    torch.set_num_threads(a.threads)
    ck = torch.load(os.path.join(a.run, "checkpoint.pt"), weights_only=False)
    probe = hsi_interphys.VecEnv(a.task, 1)
    actor = Actor(probe.obs_dim, probe.action_dim, tuple(int(x) for x in a.hidden.split(",")))
    actor.load_state_dict(ck["actor"])
    t0 = time.time()
    px, py = playback_data(a)
    sx, sy = self_data(a, actor)
    print(f"data: {len(px)} playback and {len(sx)} self samples in {time.time() - t0:.0f} s", flush=True)
    px, py, sx, sy = (torch.from_numpy(v) for v in (px, py, sx, sy))
    before = {"playback_mse": mse(actor, px, py), "self_mse": mse(actor, sx, sy)}
    opt = torch.optim.Adam(actor.mu.parameters(), lr=a.lr)
    n = min(len(px), len(sx))
    for epoch in range(a.epochs):
        pp, sp = torch.randperm(len(px))[:n], torch.randperm(len(sx))[:n]
        for k in range(0, n, a.minibatch):
            i, j = pp[k : k + a.minibatch], sp[k : k + a.minibatch]
            loss = ((actor(px[i]) - py[i]) ** 2).mean() + a.self_weight * ((actor(sx[j]) - sy[j]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        if epoch % 5 == 4 or epoch == a.epochs - 1:
            print(f"epoch {epoch + 1}: playback mse {mse(actor, px, py):.4f}, self mse {mse(actor, sx, sy):.4f}", flush=True)
    after = {"playback_mse": mse(actor, px, py), "self_mse": mse(actor, sx, sy)}
    os.makedirs(a.out, exist_ok=True)
    out = copy.copy(ck)
    out["actor"] = actor.state_dict()
    out["state"] = dict(ck["state"], bc_warmstart={"args": vars(a), "before": before, "after": after,
                                                   "samples": [len(px), len(sx)]})
    tmp = os.path.join(a.out, "checkpoint.pt.tmp")
    torch.save(out, tmp)
    os.replace(tmp, os.path.join(a.out, "checkpoint.pt"))
    with open(os.path.join(a.out, "bc_warmstart.json"), "w") as f:
        json.dump(out["state"]["bc_warmstart"], f, indent=1)
    print(f"before {before}, after {after}; wrote {a.out}/checkpoint.pt")


@torch.no_grad()
def mse(actor, x, y):
    return float(((actor(x) - y) ** 2).mean())


if __name__ == "__main__":
    main()
