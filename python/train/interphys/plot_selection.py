"""Draws the selection curves of several runs (`eval_curve.py` outputs: seed 1, 512 trials) on one
samples axis, so that what each run and the samples it added bought can be read off one picture.

    python -m python.train.interphys.plot_selection \
        --curve docs/bench/interphys_sit_runs/{long,seats,front,all}/eval/curve_seed1_512.csv \
        --label sit_long sit_seats sit_front sit_all --shipped 97.1 111.8 126.0 \
        --out docs/img/interphys_sit_selection.png

Panels: success and falls over all five kinds, then success on chairs and on low stools where the
CSV has per-object columns. `--shipped` marks the snapshots (millions of samples) that were shipped.
"""

import argparse
import csv

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from python.train.interphys.plot_curve import col, save  # noqa: E402

PANELS = [("success_rate", "success, all five kinds (%)"), ("fall_rate", "falls (%)"),
          ("success_chair", "success on chairs (%)"), ("success_low_stool", "success on low stools (%)")]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--curve", required=True, nargs="+", help="eval_curve.py CSVs, one per run")
    p.add_argument("--label", nargs="*", default=None)
    p.add_argument("--shipped", nargs="*", type=float, default=[],
                   help="shipped snapshots, millions of samples (matched to the nearest curve point)")
    p.add_argument("--out", required=True)
    a = p.parse_args()
    fig, ax = plt.subplots(1, len(PANELS), figsize=(16, 3.6))
    points = []
    for i, path in enumerate(a.curve):
        with open(path) as f:
            rows = list(csv.DictReader(f))
        if not rows:
            raise SystemExit(f"{path}: no rows")
        x = [v / 1e6 for v in col(rows, "samples")]
        label = a.label[i] if a.label and i < len(a.label) else path
        for panel, (key, _) in zip(ax, PANELS):
            y = [100 * v for v in col(rows, key)]
            panel.plot(x, y, "o-", ms=3, lw=0.8, label=label if panel is ax[0] else None)
        points.extend(zip(x, rows))
    for s in a.shipped:  # `points` is not empty: every CSV has rows
        x, row = min(points, key=lambda pr: abs(pr[0] - s))
        for panel, (key, _) in zip(ax, PANELS):
            first = panel is ax[0] and s == a.shipped[0]
            panel.plot([x], [100 * col([row], key)[0]], "k*", ms=10, label="shipped" if first else None)
    save(fig, ax, [t for _, t in PANELS], a.out)


if __name__ == "__main__":
    main()
