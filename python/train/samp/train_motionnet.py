"""Trains MotionNet on an `hsi dataset samp` export, with SAMP's scheduled sampling: roll-outs
of 60 consecutive frames; at each step, with probability 1 - P (one draw per step for the
batch), the input is the previous prediction re-rooted into its own frame (`reroot.py`, what
the runtime does) instead of the ground truth; the goal section (last 143 dims) is always
ground truth. P = 1 until `--ss-start`, falls linearly to 0 at `--ss-end`.
Loss: sum-MSE / batch + kl_weight * KL (SAMP: 0.1). Checkpoints every epoch; --resume goes on.

    python -m samp.train_motionnet --data /tmp/samp --out runs/motionnet --epochs 20
"""

import argparse
import json
import os
import random
import time

import numpy as np
import torch

from .loader import SampExport
from .models import MotionNet, kl_divergence
from .reroot import reroot

GOAL_OFFSET = 504


def load_split(data, split, length):
    xs, ys, vs, starts = [], [], [], []
    base = 0
    for k, name in enumerate(data.shards(split)):
        x, y, v = data.motionnet(split, k)
        xs.append(x), ys.append(y), vs.append(v)
        seq, frame = data.sequence_ids(split, k), data.frame_ids(split, k)
        for s in range(0, len(seq) - length + 1, length):
            e = s + length - 1
            if seq[s] == seq[e] and frame[e] - frame[s] == length - 1:
                starts.append(base + s)
        base += len(seq)
    return (torch.from_numpy(np.concatenate(xs)), torch.from_numpy(np.concatenate(ys)),
            torch.from_numpy(np.concatenate(vs)), torch.tensor(starts))


class Norm:
    def __init__(self, norms):
        t = {k: torch.from_numpy(np.array(v, dtype=np.float32)) for k, v in norms.items()}
        self.x1m, self.x1s = t["x1mean"], t["x1std"]
        self.x2m, self.x2s = t["x2mean"], t["x2std"]
        self.ym, self.ys = t["Ymean"], t["Ystd"]


def teacher_probability(epoch, start, end):
    if epoch <= start:
        return 1.0
    if epoch >= end:
        return 0.0
    return 1.0 - (epoch - start) / (end - start)


def rollout_loss(model, norm, X, Y, I, starts, length, p_teacher, kl_weight, opt=None, gen=None):
    """One batch of roll-outs; steps the optimiser every frame when `opt` is given (SAMP)."""
    idx = starts[:, None] + torch.arange(length)[None, :]
    total_rec, total_kl, prev = 0.0, 0.0, None
    for t in range(length):
        rows = idx[:, t]
        x = (X[rows] - norm.x1m) / norm.x1s
        if prev is not None and torch.rand(1, generator=gen).item() >= p_teacher:
            fed = (reroot(prev_x, prev) - norm.x1m) / norm.x1s
            x = torch.cat([fed[:, :GOAL_OFFSET], x[:, GOAL_OFFSET:]], dim=1)
        v = (I[rows] - norm.x2m) / norm.x2s
        y = (Y[rows] - norm.ym) / norm.ys
        y_hat, mu, logvar = model(x, v, y)
        rec = (y_hat - y).pow(2).sum(dim=1).mean()
        kl = kl_divergence(mu, logvar)
        loss = rec + kl_weight * kl
        if opt is not None:
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
        total_rec += rec.item()
        total_kl += kl.item()
        with torch.no_grad():
            prev_x = x * norm.x1s + norm.x1m
            prev = y_hat.detach() * norm.ys + norm.ym
    return total_rec / length, total_kl / length


@torch.no_grad()
def evaluate(model, norm, split, length, batch, latent_std=0.1, seed=0):
    """Held-out: one-step error (teacher forced, z from the prior) and the error of fully
    autoregressive roll-outs, in normalised units summed over dims (as the loss)."""
    X, Y, I, starts = split
    g = torch.Generator().manual_seed(seed)
    model.eval()
    one, auto, n = 0.0, 0.0, 0
    for b in range(0, len(starts), batch):
        st = starts[b: b + batch]
        idx = st[:, None] + torch.arange(length)[None, :]
        prev = None
        for t in range(length):
            rows = idx[:, t]
            gt = (X[rows] - norm.x1m) / norm.x1s
            v = (I[rows] - norm.x2m) / norm.x2s
            y = (Y[rows] - norm.ym) / norm.ys
            z = torch.randn(len(st), model.decoder.latent, generator=g) * latent_std
            one += (model.decoder(z, gt, v) - y).pow(2).sum(dim=1).sum().item() / length
            x = gt if prev is None else torch.cat(
                [((reroot(prev_x, prev) - norm.x1m) / norm.x1s)[:, :GOAL_OFFSET], gt[:, GOAL_OFFSET:]], dim=1)
            y_hat = model.decoder(z, x, v)
            auto += (y_hat - y).pow(2).sum(dim=1).sum().item() / length
            prev_x, prev = x * norm.x1s + norm.x1m, y_hat * norm.ys + norm.ym
        n += len(st)
    model.train()
    return one / max(n, 1), auto / max(n, 1)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="an `hsi dataset samp` export folder")
    ap.add_argument("--out", required=True, help="run folder: checkpoints and log.json")
    ap.add_argument("--epochs", type=int, default=20)
    ap.add_argument("--ss-start", type=int, default=6, help="last epoch of pure teacher forcing")
    ap.add_argument("--ss-end", type=int, default=12, help="first epoch of pure self-feeding")
    ap.add_argument("--length", type=int, default=60, help="roll-out frames (SAMP: 60)")
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=1e-4)
    ap.add_argument("--kl-weight", type=float, default=0.1)
    ap.add_argument("--experts", type=int, default=12)
    ap.add_argument("--hidden", type=int, default=512)
    ap.add_argument("--gate-hidden", type=int, default=512)
    ap.add_argument("--voxel-hidden", type=int, default=256)
    ap.add_argument("--latent", type=int, default=64)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--max-windows", type=int, default=0, help="use at most this many training windows per epoch (0: all)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resume", action="store_true")
    args = ap.parse_args()

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    random.seed(args.seed)
    os.makedirs(args.out, exist_ok=True)
    data = SampExport(args.data)
    norm = Norm(data.norms())
    t0 = time.time()
    train = load_split(data, "train", args.length)
    test = load_split(data, "test", args.length)
    print(f"loaded {len(train[3])} train / {len(test[3])} test windows in {time.time() - t0:.0f} s", flush=True)

    model = MotionNet(args.experts, args.hidden, args.gate_hidden, args.voxel_hidden, args.latent)
    opt = torch.optim.Adam(model.parameters(), lr=args.lr)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda e: max(0.0, (args.epochs - e) / args.epochs))
    log, first = [], 1
    ckpt = os.path.join(args.out, "checkpoint.pt")
    if args.resume and os.path.exists(ckpt):
        state = torch.load(ckpt, weights_only=False)
        model.load_state_dict(state["model"]), opt.load_state_dict(state["opt"])
        sched.load_state_dict(state["sched"])
        log, first = state["log"], state["epoch"] + 1
        print(f"resumed after epoch {state['epoch']}", flush=True)
    params = sum(p.numel() for p in model.decoder.parameters())
    print(f"decoder parameters: {params}", flush=True)
    gen = torch.Generator().manual_seed(args.seed)
    for epoch in range(first, args.epochs + 1):
        p = teacher_probability(epoch, args.ss_start, args.ss_end)
        order = train[3][torch.randperm(len(train[3]), generator=gen)]
        if args.max_windows:
            order = order[: args.max_windows]
        t1, rec, kl, nb = time.time(), 0.0, 0.0, 0
        for b in range(0, len(order), args.batch):
            r, k = rollout_loss(model, norm, *train[:3], order[b: b + args.batch], args.length, p,
                                args.kl_weight, opt, gen)
            rec, kl, nb = rec + r, kl + k, nb + 1
        sched.step()
        train_s = time.time() - t1
        one, auto = evaluate(model, norm, test, args.length, 256)
        entry = dict(epoch=epoch, teacher_p=p, train_rec=rec / nb, train_kl=kl / nb, test_one_step=one,
                     test_rollout=auto, train_s=train_s, frames_per_s=len(order) * args.length / train_s)
        log.append(entry)
        print(json.dumps(entry), flush=True)
        torch.save(dict(model=model.state_dict(), opt=opt.state_dict(), sched=sched.state_dict(),
                        log=log, epoch=epoch, config=model.config, args=vars(args)), ckpt + ".tmp")
        os.replace(ckpt + ".tmp", ckpt)
    with open(os.path.join(args.out, "log.json"), "w") as f:
        json.dump(dict(config=model.config, args=vars(args), log=log, decoder_parameters=params), f, indent=1)


if __name__ == "__main__":
    main()
