"""PPO with an adversarial motion prior (AMP) on hsi's rapier environments.

    python -m python.train.interphys.train --task sit --out /tmp/interphys_sit --minutes 30

The reward is `w_G r_G + w_S r_S` (task reward from Rust, `crates/physics-policy/src/task.rs`;
style reward `r_S = -log(max(1 - sigmoid(D), 1e-4))`, IsaacGymEnvs' form). The discriminator
sees transitions of the 114-D character + object features; its real samples come from the
reference clips (`demo_transitions`), with a gradient penalty on them. Checkpoints hold the
networks, optimisers, normalisers and counters: `--resume` continues exactly, with the
learning rates as configured (not as saved). `log.csv` is the learning curve.

Tracking (`--w-track`, with `--interaction-start`): episodes that start on the object in a
frame of an interaction clip (e.g. part-way through sitting down) are also paid for following
the rest of that clip, DeepMimic-style; a bootstrap for the last metre of the task that RL does
not find from the task and style rewards alone. With `--track-gaits`, episodes that start in a
walk frame face the object and are paid for following the walk cycle until it gets there: a
gait to learn on the way. Other episodes are never paid for it.

Curriculum (`--widen-at`): training starts with objects `--distance` away and pushes the far end
out whenever enough recent episodes succeed; the range reached is saved in the checkpoint and a
resumed curriculum continues from it.
"""

import argparse
import csv
import json
import math
import os
import time

import numpy as np
import torch
import torch.nn.functional as F

import hsi_interphys

from .networks import Actor, Critic, Discriminator


def parse():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="sit", choices=["sit", "lie", "carry", "carry-weights"])
    p.add_argument("--out", required=True)
    p.add_argument("--envs", type=int, default=128)
    p.add_argument("--horizon", type=int, default=32)
    p.add_argument("--epochs", type=int, default=4)
    p.add_argument("--minibatch", type=int, default=512)
    p.add_argument("--lr", type=float, default=1e-4)
    p.add_argument("--disc-lr", type=float, default=1e-4)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--lam", type=float, default=0.95)
    p.add_argument("--clip", type=float, default=0.2)
    p.add_argument("--w-task", type=float, default=0.5)
    p.add_argument("--w-style", type=float, default=0.5)
    p.add_argument("--grad-penalty", type=float, default=5.0)
    p.add_argument("--bounds-loss", type=float, default=10.0)
    p.add_argument("--log-std", type=float, default=-1.6,
                   help="fixed log standard deviation of the policy (AMP's: -2.9; the shipped sit"
                        " policy trained with -1.6, whose noise makes sitting down fail)")
    p.add_argument("--hidden", default="512,256")
    p.add_argument("--disc-hidden", default="256,256")
    p.add_argument("--threads", type=int, default=2, help="Rust stepping threads")
    p.add_argument("--torch-threads", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--minutes", type=float, default=30.0, help="wall-clock budget of this sitting")
    p.add_argument("--max-samples", type=float, default=1e12)
    p.add_argument("--assist", type=float, default=0.0,
                   help="initial helper strength (0: none; the shipped sit policy used none: a"
                        " policy trained with the helper fell once it faded, see crates/physics-policy)")
    p.add_argument("--assist-fade", default="2e6,1e7",
                   help="samples where the helper starts fading and where it reaches zero")
    p.add_argument("--alive-bonus", type=float, default=0.0,
                   help="reward per control step that does not end in a fall (a shaping term)")
    p.add_argument("--distance", default="1,10", help="object distance range LO,HI in metres")
    p.add_argument("--widen-at", type=float, default=0.0,
                   help="curriculum: once this share of the last --widen-window training episodes"
                        " succeed, HI grows by --widen-by up to --distance-max (0: fixed range)")
    p.add_argument("--widen-window", type=int, default=300)
    p.add_argument("--widen-by", type=float, default=1.0)
    p.add_argument("--distance-max", type=float, default=10.0)
    p.add_argument("--interaction-start", type=float, default=0.0,
                   help="share of episodes that start on the object, in a frame of the task's"
                        " interaction clips (sitting down, seated, lying); their successes are"
                        " left out of success_rate and the curriculum")
    p.add_argument("--interaction-clips", default="",
                   help="comma-separated name prefixes of the clips those starts draw from"
                        " (empty: the task's; e.g. sit_enter for starts that still have to sit down)")
    p.add_argument("--w-track", type=float, default=0.0,
                   help="weight of the tracking reward (a training aid; Rust's task::tracking_reward)"
                        " paid in episodes that start on the object, for following the rest of the"
                        " start's clip; the policy never sees the clip (0: off)")
    p.add_argument("--track-gaits", action="store_true",
                   help="with --w-track: episodes that start in a walk frame face the object and are"
                        " paid for following the walk cycle until it reaches the object (Rust's"
                        " EnvConfig::track_gait_starts)")
    p.add_argument("--gait-aim", type=float, default=1.0,
                   help="with --track-gaits: share of the walk starts that face the object and are"
                        " tracked; the others place it in any direction, untracked, as the"
                        " evaluation's reference starts do (Rust's EnvConfig::gait_aim_probability)")
    p.add_argument("--arrival", type=float, default=0.0,
                   help="share of the --interaction-start episodes that are arrivals instead: standing"
                        " in sit_enter's first frame turned away by up to --arrival-turn, the tracking"
                        " reference holding that frame while the character turns into it (Rust's"
                        " EnvConfig::arrival_probability)")
    p.add_argument("--arrival-turn", type=float, default=3.14159,
                   help="largest turn of an arrival start, radians (0 to pi)")
    p.add_argument("--observe-within", type=float, default=None,
                   help="objects and targets farther than this from the pelvis (m) are observed at"
                        " this distance in their direction (Rust's EnvConfig::observe_within_m;"
                        " default: as they are); the exporter writes it into the model card")
    p.add_argument("--object-kinds", default="",
                   help="comma-separated procedural kinds to train on (chair, armchair, sofa, l_sofa,"
                        " low_stool; default: all of the task's). Evaluations keep them all (Rust's"
                        " EnvConfig::object_kinds)")
    p.add_argument("--sit-depth-max", type=float, default=None,
                   help="sit targets deeper than this behind the seat's front edge (m) are moved"
                        " forward to it (Rust's EnvConfig::sit_depth_max_m; default: as anchored,"
                        " the benchmark; 0.35 is where the seated clip's legs fit)")
    p.add_argument("--front-approach", type=float, default=0.0,
                   help="sit shaping: while the pelvis is not in front of the seat, the far term walks"
                        " to a point this far (m) in front of the target instead of the object's centre"
                        " (Rust's EnvConfig::front_approach_m; 0: off, the specified reward)")
    p.add_argument("--rsi", type=float, default=0.5,
                   help="share of ordinary episodes that start in a frame of the idle and walk clips"
                        " (else standing in the rest pose)")
    p.add_argument("--keep-every", type=int, default=0,
                   help="also keep a copy of every Nth iteration's checkpoint as snap_<samples>.pt"
                        " (for eval_curve.py; 0: none)")
    p.add_argument("--resume", action="store_true")
    p.add_argument("--checkpoint-every", type=int, default=20)
    return p.parse_args()


def gae(rew, val, next_val, done, trunc, gamma, lam):
    """Advantages over a [T, N] rollout. A time-out bootstraps from the value of the state it
    ended in (approximated by the last observed state's value), a fall does not."""
    T = rew.shape[0]
    adv = torch.zeros_like(rew)
    last = torch.zeros_like(rew[0])
    for t in reversed(range(T)):
        nv = next_val if t == T - 1 else val[t + 1]
        nv = torch.where(trunc[t], val[t], nv)
        nonterminal = 1.0 - done[t].float()
        nonterminal = torch.where(trunc[t], torch.ones_like(nonterminal), nonterminal)
        delta = rew[t] + gamma * nv * nonterminal - val[t]
        # A reset cuts the trace either way.
        last = delta + gamma * lam * (1.0 - done[t].float()) * last
        adv[t] = last
    return adv


def main():
    a = parse()
    torch.set_num_threads(a.torch_threads)
    torch.manual_seed(a.seed)
    os.makedirs(a.out, exist_ok=True)
    dist = tuple(float(x) for x in a.distance.split(","))
    env = hsi_interphys.VecEnv(a.task, a.envs, seed=a.seed, threads=a.threads, distance_m=dist,
                               interaction_start=a.interaction_start,
                               interaction_clips=[c for c in a.interaction_clips.split(",") if c] or None,
                               tracking=a.w_track > 0, track_gait_starts=a.track_gaits,
                               gait_aim=a.gait_aim, rsi_probability=a.rsi, arrival=a.arrival,
                               arrival_turn_rad=min(a.arrival_turn, math.pi),
                               observe_within_m=math.inf if a.observe_within is None else a.observe_within,
                               object_kinds=[k for k in a.object_kinds.split(",") if k] or None,
                               sit_depth_max_m=math.inf if a.sit_depth_max is None else a.sit_depth_max,
                               front_approach_m=a.front_approach)
    hidden = tuple(int(x) for x in a.hidden.split(","))
    actor = Actor(env.obs_dim, env.action_dim, hidden, a.log_std)
    critic = Critic(env.obs_dim, hidden)
    disc = Discriminator(env.amp_dim, tuple(int(x) for x in a.disc_hidden.split(",")))
    opt = torch.optim.Adam(list(actor.parameters()) + list(critic.parameters()), lr=a.lr)
    dopt = torch.optim.Adam(disc.parameters(), lr=a.disc_lr, weight_decay=1e-4)
    ckpt_path = os.path.join(a.out, "checkpoint.pt")
    state = {"iteration": 0, "samples": 0, "seconds": 0.0}
    if a.resume and os.path.exists(ckpt_path):
        ck = torch.load(ckpt_path, weights_only=False)
        actor.load_state_dict(ck["actor"])
        critic.load_state_dict(ck["critic"])
        disc.load_state_dict(ck["disc"])
        opt.load_state_dict(ck["opt"])
        dopt.load_state_dict(ck["dopt"])
        state = ck["state"]
        # The configured learning rates and exploration noise win over the saved ones.
        actor.log_std.fill_(a.log_std)
        for g in opt.param_groups:
            g["lr"] = a.lr
        for g in dopt.param_groups:
            g["lr"] = a.disc_lr
        print(f"resumed at iteration {state['iteration']}, {state['samples']:.0f} samples")
        if a.widen_at > 0 and "distance" in state:
            dist = tuple(state["distance"])
    state["distance"] = list(dist)
    env.set_distance(dist)
    with open(os.path.join(a.out, "config.json"), "w") as f:
        json.dump(vars(a), f, indent=1)
    log = open_log(os.path.join(a.out, "log.csv"), a.resume)
    w = csv.writer(log)
    recent = []  # 1/0 per finished training episode, for the curriculum
    std = torch.exp(actor.log_std)
    obs = torch.from_numpy(env.reset())
    ep_len = np.zeros(a.envs)
    start = time.time()
    T, N = a.horizon, a.envs
    fade0, fade1 = (float(x) for x in a.assist_fade.split(","))
    while time.time() - start < a.minutes * 60 and state["samples"] < a.max_samples:
        t0 = time.time()
        s = state["samples"]
        assist = a.assist * min(1.0, max(0.0, (fade1 - s) / max(fade1 - fade0, 1.0)))
        env.set_assist(float(assist))
        b_obs = torch.zeros(T, N, env.obs_dim)
        b_act = torch.zeros(T, N, env.action_dim)
        b_logp = torch.zeros(T, N)
        b_rew = torch.zeros(T, N)
        b_done = torch.zeros(T, N, dtype=torch.bool)
        b_trunc = torch.zeros(T, N, dtype=torch.bool)
        b_amp = torch.zeros(T, N, 2 * env.amp_dim)
        b_track = torch.zeros(T, N)
        episodes, successes, ep_seconds = 0, 0, []
        on_object, on_object_ok = 0, 0
        env_time = 0.0
        with torch.no_grad():
            for t in range(T):
                mu = actor(obs)
                act = mu + std * torch.randn_like(mu)
                logp = (-((act - mu) ** 2) / (2 * std**2)).sum(-1)
                te = time.time()
                o2, r, d, tr, amp = env.step(act.numpy().astype(np.float32))
                info = env.info() if (d.any() or a.w_track > 0) else None
                env_time += time.time() - te
                b_obs[t], b_act[t], b_logp[t] = obs, act, logp
                b_rew[t] = torch.from_numpy(r)
                b_done[t] = torch.from_numpy(d)
                b_trunc[t] = torch.from_numpy(tr)
                if a.w_track > 0:
                    b_track[t] = torch.from_numpy(info["tracking"])
                b_amp[t] = torch.cat([obs[:, : env.amp_dim], torch.from_numpy(amp)], -1)
                ep_len += 1
                for i in np.nonzero(d)[0]:
                    ep_seconds.append(ep_len[i] / 30.0)
                    ep_len[i] = 0
                    if info["interaction_start"][i]:
                        on_object += 1
                        on_object_ok += int(not np.isnan(info["first_success_s"][i]))
                        continue
                    episodes += 1
                    ok = not np.isnan(info["first_success_s"][i])
                    successes += int(ok)
                    recent.append(int(ok))
                obs = torch.from_numpy(o2)
            actor.norm.update(b_obs.reshape(-1, env.obs_dim))
            flat_amp = b_amp.reshape(-1, 2 * env.amp_dim)
            demo = torch.from_numpy(env.demo_transitions(T * N))
            disc.norm.update(torch.cat([flat_amp, demo]))
            logits = disc(flat_amp)
            style = -torch.log(torch.clamp(1 - torch.sigmoid(logits), min=1e-4)).reshape(T, N)
            fell = (b_done & ~b_trunc).float()
            reward = (a.w_task * b_rew + a.w_style * style + a.alive_bonus * (1.0 - fell)
                      + a.w_track * b_track)
            normed = actor.norm(b_obs.reshape(-1, env.obs_dim))
            val = critic(normed).reshape(T, N)
            next_val = critic(actor.norm(obs))
            adv = gae(reward, val, next_val, b_done, b_trunc, a.gamma, a.lam)
            ret = (adv + val).reshape(-1)
        # Learner.
        tl = time.time()
        flat_obs = b_obs.reshape(-1, env.obs_dim)
        flat_act = b_act.reshape(-1, env.action_dim)
        flat_logp = b_logp.reshape(-1)
        flat_adv = adv.reshape(-1)
        flat_adv = (flat_adv - flat_adv.mean()) / (flat_adv.std() + 1e-8)
        n = flat_obs.shape[0]
        d_real_acc, d_fake_acc = [], []
        for _ in range(a.epochs):
            perm = torch.randperm(n)
            for k in range(0, n, a.minibatch):
                idx = perm[k : k + a.minibatch]
                mu = actor(flat_obs[idx])
                logp = (-((flat_act[idx] - mu) ** 2) / (2 * std**2)).sum(-1)
                ratio = torch.exp(logp - flat_logp[idx])
                s1 = ratio * flat_adv[idx]
                s2 = torch.clamp(ratio, 1 - a.clip, 1 + a.clip) * flat_adv[idx]
                pol_loss = -torch.min(s1, s2).mean()
                v = critic(actor.norm(flat_obs[idx]))
                v_loss = F.mse_loss(v, ret[idx])
                bounds = (F.relu(mu - 1.0) ** 2 + F.relu(-1.0 - mu) ** 2).sum(-1).mean()
                loss = pol_loss + 0.5 * v_loss + a.bounds_loss * bounds
                opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(list(actor.parameters()) + list(critic.parameters()), 1.0)
                opt.step()
                # Discriminator: demos real, policy fake; gradient penalty on demos.
                real = demo[idx].clone().requires_grad_(True)
                fake = flat_amp[idx]
                lr_ = disc(real)
                lf_ = disc(fake)
                d_loss = 0.5 * (F.binary_cross_entropy_with_logits(lr_, torch.ones_like(lr_))
                                + F.binary_cross_entropy_with_logits(lf_, torch.zeros_like(lf_)))
                g = torch.autograd.grad(lr_.sum(), real, create_graph=True)[0]
                d_loss = d_loss + a.grad_penalty * (g**2).sum(-1).mean() + 0.05 * (disc.d[-1].weight ** 2).sum()
                dopt.zero_grad()
                d_loss.backward()
                dopt.step()
                d_real_acc.append(torch.sigmoid(lr_).mean().item())
                d_fake_acc.append(torch.sigmoid(lf_).mean().item())
        learn_time = time.time() - tl
        it_time = time.time() - t0
        state["iteration"] += 1
        state["samples"] += T * N
        state["seconds"] += it_time
        row = [state["iteration"], state["samples"], round(state["seconds"], 1),
               round(T * N / max(env_time, 1e-9), 1), round(T * N * a.epochs / max(learn_time, 1e-9), 1),
               round(b_rew.mean().item(), 4), round(style.mean().item(), 4), episodes,
               round(successes / episodes, 4) if episodes else "", round(float(np.mean(ep_seconds)), 2) if ep_seconds else "",
               round(float(np.mean(d_real_acc)), 3), round(float(np.mean(d_fake_acc)), 3), round(assist, 3),
               state["distance"][1], round(b_track.mean().item(), 4),
               round(on_object_ok / on_object, 4) if on_object else ""]
        w.writerow(row)
        log.flush()
        recent = recent[-a.widen_window:]
        if (a.widen_at > 0 and len(recent) >= a.widen_window and np.mean(recent) >= a.widen_at
                and state["distance"][1] < a.distance_max):
            state["distance"][1] = min(a.distance_max, state["distance"][1] + a.widen_by)
            env.set_distance(tuple(state["distance"]))
            print(f"curriculum: {np.mean(recent):.0%} of the last {len(recent)} episodes succeeded;"
                  f" objects now {state['distance'][0]}-{state['distance'][1]} m away", flush=True)
            recent = []
        if state["iteration"] % 5 == 0:
            print(" ".join(str(x) for x in row), flush=True)
        if state["iteration"] % a.checkpoint_every == 0:
            save(ckpt_path, actor, critic, disc, opt, dopt, state)
        if a.keep_every and state["iteration"] % a.keep_every == 0:
            save(os.path.join(a.out, f"snap_{state['samples']}.pt"), actor, critic, disc, opt, dopt, state)
    save(ckpt_path, actor, critic, disc, opt, dopt, state)
    print(f"stopped at iteration {state['iteration']}, {state['samples']} samples, {state['seconds']:.0f} s")


LOG_HEADER = ["iteration", "samples", "seconds", "env_steps_per_s", "learner_samples_per_s",
              "task_reward", "style_reward", "episodes", "success_rate", "mean_episode_s",
              "disc_real", "disc_fake", "assist", "distance_hi",
              "tracking_reward", "object_start_success"]


def open_log(path, resume):
    """The learning curve, appended to on resume. A log written before a column was added gets
    the new header (the old rows leave it empty), rewritten through a temporary file."""
    if resume and os.path.exists(path):
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        if rows and rows[0] != LOG_HEADER:
            old = rows[0]
            if old != LOG_HEADER[: len(old)]:
                raise SystemExit(f"{path}: unexpected header {old}; expected a prefix of {LOG_HEADER}")
            tmp = path + ".tmp"
            with open(tmp, "w", newline="") as f:
                cw = csv.writer(f)
                cw.writerow(LOG_HEADER)
                for r in rows[1:]:
                    cw.writerow(r + [""] * (len(LOG_HEADER) - len(r)))
            os.replace(tmp, path)
        return open(path, "a", newline="")
    log = open(path, "w", newline="")
    csv.writer(log).writerow(LOG_HEADER)
    return log


def save(path, actor, critic, disc, opt, dopt, state):
    tmp = path + ".tmp"
    torch.save({"actor": actor.state_dict(), "critic": critic.state_dict(), "disc": disc.state_dict(),
                "opt": opt.state_dict(), "dopt": dopt.state_dict(), "state": state}, tmp)
    os.replace(tmp, path)


if __name__ == "__main__":
    main()
