"""Starts a task's training from another task's checkpoint (e.g. lie from sit), so the new task
begins with the walk it already has instead of learning to stand from nothing.

    python -m python.train.interphys.warmstart_task --run runs/sit_all --task lie --out /tmp/ip_lie

Sit and lie observe the same 114-D character + object state; their goals differ only in that lie
adds the head target after the pelvis target (Rust's `task::goal_features`: sit = pelvis, then the
8 box corners; lie = pelvis, head, then the corners). The first layers of the actor and the critic
gain zero-weight inputs for the head target, so the warm-started networks compute exactly what the
source ones do until training moves those weights (checked here on random observations); the
normaliser's statistics for the head start as the pelvis target's. The discriminator sees no goal
and is copied as it is. The optimisers start fresh (their moments belong to the old shapes); the
sample and time counters carry on, and the checkpoint records where the task changed
(`state["task_start"]`), so a model card can say how many samples were spent on each task.
`train.py --task lie --resume --out OUT` continues from the result.
"""

import argparse
import json
import os

import torch

import hsi_interphys

from .networks import Actor, Critic, Discriminator

CHARACTER_OBJECT_DIM = 114
# Where the head target sits in the lie goal (after the pelvis target), and its width.
HEAD_AT, HEAD_DIM = 3, 3


def parse():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run", required=True, help="source run folder (checkpoint.pt, config.json)")
    p.add_argument("--checkpoint", default="", help="a snapshot instead of the run's checkpoint.pt")
    p.add_argument("--task", default="lie", choices=["lie"], help="the task to start")
    p.add_argument("--out", required=True, help="new run folder (must not hold a checkpoint yet)")
    return p.parse_args()


def widen_columns(weight, at, count):
    """`weight` (out x in) with `count` zero columns inserted before input column `at`."""
    zeros = torch.zeros(weight.shape[0], count, dtype=weight.dtype)
    return torch.cat([weight[:, :at], zeros, weight[:, at:]], dim=1)


def widen_vector(v, at, copy_from):
    """`v` with the entries `copy_from` repeated before index `at` (normaliser statistics)."""
    return torch.cat([v[:at], v[copy_from], v[at:]])


def main():
    a = parse()
    src_ckpt = a.checkpoint or os.path.join(a.run, "checkpoint.pt")
    out_ckpt = os.path.join(a.out, "checkpoint.pt")
    if os.path.exists(out_ckpt):
        raise SystemExit(f"{out_ckpt} exists; warm starts write new runs only")
    with open(os.path.join(a.run, "config.json")) as f:
        src_cfg = json.load(f)
    if src_cfg["task"] != "sit":
        raise SystemExit(f"{a.run}: task {src_cfg['task']!r}; only sit checkpoints start lie")
    ck = torch.load(src_ckpt, weights_only=False)
    hidden = tuple(int(x) for x in src_cfg["hidden"].split(","))
    new_env = hsi_interphys.VecEnv(a.task, 1, seed=0, threads=1)
    old_dim = ck["actor"]["norm.mean"].shape[0]
    if new_env.obs_dim != old_dim + HEAD_DIM:
        raise SystemExit(f"{src_ckpt}: observation {old_dim}-D, {a.task} wants {new_env.obs_dim}-D;"
                         f" expected {new_env.obs_dim - HEAD_DIM}-D (sit)")
    at = CHARACTER_OBJECT_DIM + HEAD_AT
    pelvis = slice(CHARACTER_OBJECT_DIM, CHARACTER_OBJECT_DIM + HEAD_AT)

    src_actor = Actor(old_dim, new_env.action_dim, hidden)
    src_actor.load_state_dict(ck["actor"])
    src_critic = Critic(old_dim, hidden)
    src_critic.load_state_dict(ck["critic"])
    actor_sd, critic_sd = dict(ck["actor"]), dict(ck["critic"])
    actor_sd["mu.0.weight"] = widen_columns(actor_sd["mu.0.weight"], at, HEAD_DIM)
    critic_sd["v.0.weight"] = widen_columns(critic_sd["v.0.weight"], at, HEAD_DIM)
    for k in ("norm.mean", "norm.var"):
        actor_sd[k] = widen_vector(actor_sd[k], at, pelvis)
    actor = Actor(new_env.obs_dim, new_env.action_dim, hidden)
    actor.load_state_dict(actor_sd)
    critic = Critic(new_env.obs_dim, hidden)
    critic.load_state_dict(critic_sd)
    disc = Discriminator(new_env.amp_dim, tuple(int(x) for x in src_cfg["disc_hidden"].split(",")))
    disc.load_state_dict(ck["disc"])

    # The widened networks must ignore the head target and agree with the source elsewhere.
    with torch.no_grad():
        x_old = torch.randn(256, old_dim) * src_actor.norm.var.sqrt() + src_actor.norm.mean
        x_new = torch.cat([x_old[:, :at], torch.randn(256, HEAD_DIM), x_old[:, at:]], dim=1)
        da = (actor(x_new) - src_actor(x_old)).abs().max().item()
        dc = (critic(actor.norm(x_new)) - src_critic(src_actor.norm(x_old))).abs().max().item()
    if max(da, dc) > 1e-4:
        raise SystemExit(f"widened networks disagree with the source (actor {da:.2e}, critic {dc:.2e})")

    lr = src_cfg["lr"]
    opt = torch.optim.Adam(list(actor.parameters()) + list(critic.parameters()), lr=lr)
    dopt = torch.optim.Adam(disc.parameters(), lr=src_cfg["disc_lr"], weight_decay=1e-4)
    state = {k: v for k, v in ck["state"].items() if k != "bc_warmstart"}
    state["task_start"] = {"task": a.task, "from_run": a.run, "from_checkpoint": src_ckpt,
                           "from_task": src_cfg["task"], "samples": state["samples"],
                           "seconds": state["seconds"]}
    os.makedirs(a.out, exist_ok=True)
    torch.save({"actor": actor.state_dict(), "critic": critic.state_dict(), "disc": disc.state_dict(),
                "opt": opt.state_dict(), "dopt": dopt.state_dict(), "state": state}, out_ckpt)
    print(f"{a.task} warm start at {state['samples']:.0f} samples from {src_ckpt}: {out_ckpt}"
          f" (actor agrees to {da:.1e}, critic to {dc:.1e})")


if __name__ == "__main__":
    main()
