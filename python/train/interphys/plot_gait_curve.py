"""Draws `eval_from_gait --out` curves (walk starts facing a held-out object) to a PNG: the
share that came within 1 m of the target, the share that sat down (the task's success), the
share that fell, and the time up, against training samples; rows without samples (`zero`,
`playback`) are drawn as reference lines. Each CSV is its own line (`--label`, e.g. for
evaluations under different settings). `--mark M` draws a vertical line at M million samples
(e.g. where the training settings changed).

    python -m python.train.interphys.plot_gait_curve --csv docs/bench/interphys_sit_curve_gait.csv \
        --out docs/img/interphys_sit_gait.png
"""

import argparse
import csv

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .plot_curve import save  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--csv", required=True, nargs="+")
    p.add_argument("--out", required=True)
    p.add_argument("--mark", type=float, nargs="*", default=[], help="million samples to mark")
    p.add_argument("--label", nargs="*", default=[], help="one per CSV, each drawn as its own line")
    a = p.parse_args()
    tables = [list(csv.DictReader(open(path))) for path in a.csv]
    rows = [r for t in tables for r in t]
    refs = [r for r in rows if not r["samples"]]
    curves = [sorted((r for r in t if r["samples"]), key=lambda r: float(r["samples"])) for t in tables]
    labels = a.label + ["policy"] * (len(curves) - len(a.label))
    panels = [("reached_1m", "came within 1 m of the target (%)", 100),
              ("success_rate", "sat down (%)", 100),
              ("fell", "fell within 10 s (%)", 100),
              ("up_s", "time up (s, of 10)", 1)]
    fig, ax = plt.subplots(1, 4, figsize=(15, 3.4))
    for a_, (k, _, f) in zip(ax, panels):
        for curve, label, style in zip(curves, labels, ["k^-", "bo-", "gs-"]):
            x = [float(r["samples"]) / 1e6 for r in curve]
            a_.plot(x, [f * float(r[k]) for r in curve], style, ms=3, lw=0.8, label=label)
        for r, style in zip(refs, ["--", ":", "-."]):
            a_.axhline(f * float(r[k]), color="0.5", ls=style, lw=0.8, label=r["policy"])
        for m in a.mark:
            a_.axvline(m, color="0.7", lw=0.6)
    save(fig, ax, [t for _, t, _ in panels], a.out)


if __name__ == "__main__":
    main()
