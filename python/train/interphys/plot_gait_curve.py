"""Draws `eval_from_gait --out` curves (walk starts facing a held-out object) to a PNG: the
share that came within 1 m of the target, the share that sat down (the task's success), the
share that fell, and the time up, against training samples; rows without samples (`zero`,
`playback`) are drawn as reference lines. `--mark M` draws a vertical line at M million samples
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
    a = p.parse_args()
    rows = [r for path in a.csv for r in csv.DictReader(open(path))]
    curve = sorted((r for r in rows if r["samples"]), key=lambda r: float(r["samples"]))
    refs = [r for r in rows if not r["samples"]]
    x = [float(r["samples"]) / 1e6 for r in curve]
    panels = [("reached_1m", "came within 1 m of the target (%)", 100),
              ("success_rate", "sat down (%)", 100),
              ("fell", "fell within 10 s (%)", 100),
              ("up_s", "time up (s, of 10)", 1)]
    fig, ax = plt.subplots(1, 4, figsize=(15, 3.4))
    for a_, (k, _, f) in zip(ax, panels):
        a_.plot(x, [f * float(r[k]) for r in curve], "k^-", ms=3, lw=0.8, label="policy")
        for r, style in zip(refs, ["--", ":", "-."]):
            a_.axhline(f * float(r[k]), color="0.5", ls=style, lw=0.8, label=r["policy"])
        for m in a.mark:
            a_.axvline(m, color="0.7", lw=0.6)
    save(fig, ax, [t for _, t, _ in panels], a.out)


if __name__ == "__main__":
    main()
