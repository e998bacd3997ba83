"""Draws success and falls against the object's start distance from `hsi eval interphys
--output` files (one line per file) to a PNG, and prints the table: where along 1-10 m a policy
stops working.

    hsi eval interphys --task sit --policy P --trials 4096 --output a.json
    python -m python.train.interphys.plot_distance --trials a.json b.json --label "as is" \\
        "within 1.5 m" --out docs/img/interphys_sit_distance.png
"""

import argparse
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def binned(trials, edges):
    """Per bin [lo, hi): trials, success share, fall share."""
    rows = []
    for lo, hi in zip(edges, edges[1:]):
        t = [x for x in trials if lo <= x["start_distance_m"] < hi]
        n = len(t)
        rows.append((lo, hi, n, sum(x["success"] for x in t) / max(n, 1), sum(x["fell"] for x in t) / max(n, 1)))
    return rows


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trials", required=True, nargs="+", help="`hsi eval interphys --output` files")
    p.add_argument("--label", nargs="*", default=[], help="one per file (default: the file names)")
    p.add_argument("--bin", type=float, default=1.0, help="bin width, metres")
    p.add_argument("--out", required=True)
    a = p.parse_args()
    labels = a.label + a.trials[len(a.label):]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.4))
    for path, label, style in zip(a.trials, labels, ["k^-", "bo-", "gs-", "r.-"]):
        body = json.load(open(path))
        trials = body["trials"]
        hi = max(x["start_distance_m"] for x in trials)
        edges = [i * a.bin for i in range(int(hi / a.bin) + 2)]
        rows = [r for r in binned(trials, edges) if r[2] >= 20]
        mid = [(r[0] + r[1]) / 2 for r in rows]
        ax[0].plot(mid, [100 * r[3] for r in rows], style, ms=3, lw=0.8, label=label)
        ax[1].plot(mid, [100 * r[4] for r in rows], style, ms=3, lw=0.8, label=label)
        print(f"{label} ({path}, {len(trials)} trials)")
        print("| start distance (m) | trials | success | fell |\n|---|---|---|---|")
        for lo, hi_, n, s, f in rows:
            print(f"| {lo:.0f}-{hi_:.0f} | {n} | {100 * s:.1f} % | {100 * f:.1f} % |")
    for a_, t in zip(ax, ["success (%)", "fell within 20 s (%)"]):
        a_.set_title(t, fontsize=9)
        a_.set_xlabel("start distance, pelvis to object centre (m)")
        a_.grid(alpha=0.3)
    ax[0].set_ylim(bottom=0)
    ax[1].set_ylim(0, 100)
    ax[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print("wrote", a.out)


if __name__ == "__main__":
    main()
