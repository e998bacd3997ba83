"""Draws sit success and the final distance (of the trials still up at the end) against how deep the target lies on its seat
(`seat_depth_m`: metres behind the seat's front edge, from `hsi eval interphys --output`), one
line per file, to a PNG, and prints the table per depth bin and per object kind. Sitting down
lands the pelvis about a thigh behind the edge (the `sit_enter` clip's pelvis travels 0.33 m),
so deeper targets ask the character to slide back on the seat.

    hsi eval interphys --task sit --trials 4096 --output a.json
    python -m python.train.interphys.plot_seat_depth --trials a.json --label shipped \\
        --out docs/img/interphys_sit_seat_depth.png
"""

import argparse
import json
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def rates(trials):
    """Trials, success share, fall share and the mean final distance (cm) of those still up."""
    n = max(len(trials), 1)
    up = [x["final_distance_m"] for x in trials if not x["fell"]]
    return (len(trials), sum(x["success"] for x in trials) / n, sum(x["fell"] for x in trials) / n,
            100 * sum(up) / max(len(up), 1))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trials", required=True, nargs="+", help="`hsi eval interphys --output` files (sit)")
    p.add_argument("--label", nargs="*", default=[], help="one per file (default: the file names)")
    p.add_argument("--bin", type=float, default=0.1, help="depth bin width, metres")
    p.add_argument("--min-trials", type=int, default=20, help="bins with fewer trials are not drawn")
    p.add_argument("--out", required=True)
    a = p.parse_args()
    labels = a.label + a.trials[len(a.label):]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.4))
    for path, label, style in zip(a.trials, labels, ["bo-", "gs-", "k^-", "r.-"]):
        trials = [t for t in json.load(open(path))["trials"] if t.get("seat_depth_m") is not None]
        if not trials:
            raise SystemExit(f"{path}: no trial has a seat_depth_m: re-run the sit evaluation with the current hsi")
        bins = defaultdict(list)
        for t in trials:
            bins[int(t["seat_depth_m"] / a.bin)].append(t)
        rows = [(k * a.bin, (k + 1) * a.bin, *rates(v)) for k, v in sorted(bins.items())
                if len(v) >= a.min_trials]
        mid = [(r[0] + r[1]) / 2 for r in rows]
        ax[0].plot(mid, [100 * r[3] for r in rows], style, ms=3, lw=0.8, label=label)
        ax[1].plot(mid, [r[5] for r in rows], style, ms=3, lw=0.8, label=label)
        print(f"{label} ({path}, {len(trials)} trials)")
        print("| target behind the seat's edge (m) | trials | success | fell | final distance, still up |\n|---|---|---|---|---|")
        for lo, hi, n, s, f, d in rows:
            print(f"| {lo:.1f}-{hi:.1f} | {n} | {100 * s:.1f} % | {100 * f:.1f} % | {d:.0f} cm |")
        kinds = defaultdict(list)
        for t in trials:
            kinds[t["object"]].append(t)
        print("| object | trials | depth (median) | success | fell | final distance, still up |\n|---|---|---|---|---|---|")
        for k, v in sorted(kinds.items()):
            n, s, f, d = rates(v)
            med = sorted(x["seat_depth_m"] for x in v)[len(v) // 2]
            print(f"| {k} | {n} | {med:.2f} m | {100 * s:.1f} % | {100 * f:.1f} % | {d:.0f} cm |")
    for a_, t in zip(ax, ["success (%)", "final distance, pelvis to target, of the trials still up (cm)"]):
        a_.set_title(t, fontsize=9)
        a_.set_xlabel("target depth behind the seat's front edge (m)")
        a_.axvline(0.33, color="0.5", lw=0.6, ls="--")
        a_.grid(alpha=0.3)
    ax[0].text(0.35, 0.9, "sit_enter's pelvis travel", fontsize=7, color="0.4",
               transform=ax[0].get_xaxis_transform())
    ax[0].set_ylim(bottom=0)
    ax[1].set_ylim(bottom=0)
    ax[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print("wrote", a.out)


if __name__ == "__main__":
    main()
