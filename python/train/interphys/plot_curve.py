"""Draws a training run's learning curve (`log.csv`) to a PNG.

    python -m python.train.interphys.plot_curve --log assets/models/interphys/sit/training_log.csv \
        --out docs/img/interphys_sit_learning_curve.png
"""

import argparse
import csv

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def col(rows, k):
    out = []
    for r in rows:
        try:
            out.append(float(r[k]))
        except (KeyError, ValueError):
            out.append(float("nan"))
    return out


def smooth(v, n):
    if n <= 1:
        return v
    out = []
    for i in range(len(v)):
        w = [x for x in v[max(0, i - n + 1) : i + 1] if x == x]
        out.append(sum(w) / len(w) if w else float("nan"))
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--log", required=True, nargs="+", help="one or more log.csv files (labels: --label)")
    p.add_argument("--label", nargs="*", default=None)
    p.add_argument("--out", required=True)
    p.add_argument("--smooth", type=int, default=1, help="moving average over this many iterations")
    p.add_argument("--heldout", nargs="*", default=[],
                   help="CSVs of held-out evaluations (samples, mean_episode_s, success_rate), drawn as"
                        " markers on the episode-length and success panels (labels: --heldout-label)")
    p.add_argument("--heldout-label", nargs="*", default=None)
    a = p.parse_args()
    fig, ax = plt.subplots(1, 4, figsize=(16, 3.6))
    for i, path in enumerate(a.log):
        rows = list(csv.DictReader(open(path)))
        x = [v / 1e6 for v in col(rows, "samples")]
        label = a.label[i] if a.label and i < len(a.label) else path
        n = a.smooth
        ax[0].plot(x, smooth(col(rows, "task_reward"), n), label=label, lw=0.8)
        ax[1].plot(x, smooth(col(rows, "style_reward"), n), lw=0.8)
        ax[2].plot(x, smooth(col(rows, "mean_episode_s"), n), lw=0.8)
        ax[3].plot(x, smooth([100 * v for v in col(rows, "success_rate")], n), lw=0.8)
        if "assist" in rows[0] and any(v > 0 for v in col(rows, "assist")):
            ax[2].plot(x, [10 * v for v in col(rows, "assist")], "k--", lw=0.6, label="assist x 10")
    for i, path in enumerate(a.heldout):
        rows = list(csv.DictReader(open(path)))
        x = [v / 1e6 for v in col(rows, "samples")]
        name = a.heldout_label[i] if a.heldout_label and i < len(a.heldout_label) else path
        m = ["ko", "k^", "ks", "kd"][i % 4]
        ax[2].plot(x, col(rows, "mean_episode_s"), m, ms=3, label=f"held-out eval, {name} (20 s limit)")
        ax[3].plot(x, [100 * v for v in col(rows, "success_rate")], m, ms=3, label=f"held-out, {name}")
    ax[2].legend(fontsize=7)
    if a.heldout:
        ax[3].legend(fontsize=7)
    save(fig, ax, ["task reward per step", "style reward per step", "episode length (s)",
                   "success (% of episodes)"], a.out)


def save(fig, ax, titles, out):
    """Titles and samples axes on every panel, a legend on the first, then the PNG."""
    for a_, t in zip(ax, titles):
        a_.set_title(t, fontsize=9)
        a_.set_xlabel("samples (millions)")
        a_.grid(alpha=0.3)
    ax[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print("wrote", out)


if __name__ == "__main__":
    main()
