"""Trains GoalNet (cVAE, latent 3) on the GoalNet samples of an `hsi dataset samp` export:
the object-frame interaction voxel -> the pelvis goal (position, forward) in the object frame.
Loss: sum-MSE / batch + kl_weight * KL. Reports the position and forward error of the
prior's mean sample (z = 0) on the training and the held-out (test object) samples.

    python -m samp.train_goalnet --data /tmp/samp --out runs/goalnet
"""

import argparse
import json
import os
import time

import numpy as np
import torch

from .loader import SampExport
from .models import GoalNet, kl_divergence


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--epochs", type=int, default=600)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--kl-weight", type=float, default=0.5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    os.makedirs(args.out, exist_ok=True)
    data = SampExport(args.data)
    n = {k: torch.from_numpy(np.array(v, dtype=np.float32)) for k, v in data.norms().items()}
    xm, xs, ym, ys = n["goalnet_Xmean"], n["goalnet_Xstd"], n["goalnet_Ymean"], n["goalnet_Ystd"]

    def split(name):
        x, y = data.goalnet(name)
        return (torch.from_numpy(np.array(x)) - xm) / xs, (torch.from_numpy(np.array(y)) - ym) / ys

    (xtr, ytr), (xte, yte) = split("train"), split("test")
    model = GoalNet()
    opt = torch.optim.Adam(model.parameters(), lr=args.lr)
    t0, log = time.time(), []
    for epoch in range(1, args.epochs + 1):
        perm = torch.randperm(len(xtr))
        for b in range(0, len(perm), args.batch):
            i = perm[b: b + args.batch]
            y_hat, mu, logvar = model(ytr[i], xtr[i])
            loss = (y_hat - ytr[i]).pow(2).sum(dim=1).mean() + args.kl_weight * kl_divergence(mu, logvar)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
        if epoch % 50 == 0 or epoch == args.epochs:
            with torch.no_grad():
                entry = dict(epoch=epoch, **metrics(model, xtr, ytr, ym, ys, "train"),
                             **metrics(model, xte, yte, ym, ys, "test"))
            log.append(entry)
            print(json.dumps(entry), flush=True)
    torch.save(dict(model=model.state_dict(), args=vars(args), log=log), os.path.join(args.out, "checkpoint.pt"))
    with open(os.path.join(args.out, "log.json"), "w") as f:
        json.dump(dict(args=vars(args), log=log, train_s=time.time() - t0,
                       samples=[len(xtr), len(xte)]), f, indent=1)


def metrics(model, x, y, ym, ys, name):
    """Position error (cm) and forward angle error (deg) of the prior's z = 0 sample."""
    pred = model.decode(torch.zeros(len(x), model.latent), x) * ys + ym
    true = y * ys + ym
    pos = (pred[:, :3] - true[:, :3]).norm(dim=1).mean().item() * 100
    f1 = torch.nn.functional.normalize(pred[:, [3, 5]], dim=1)
    f2 = torch.nn.functional.normalize(true[:, [3, 5]], dim=1)
    ang = torch.rad2deg(torch.acos((f1 * f2).sum(dim=1).clamp(-1, 1))).mean().item()
    return {f"{name}_position_cm": pos, f"{name}_forward_deg": ang}


if __name__ == "__main__":
    main()
