"""Where the sit trials that neither succeed nor fall end up, from `hsi eval interphys --output` files.

Each trial's `final_seat_offset_m` is the pelvis less the target in the seat's frame (left, up,
forward towards the front edge). A trial that ran out of time is behind the target (more than
0.1 m back: at the backrest), beside it (more than 0.3 m aside) or in front of it or over the seat;
with its pelvis within `--seated-up` of the target's height it sat down elsewhere, higher than
`--standing-up` it stands.

    python -m python.train.interphys.near_misses --trials /tmp/a_trials.json [/tmp/b_trials.json ...] \
        [--labels A B ...] [--json] [--plot docs/img/interphys_sit_near_misses.png]

`--plot` draws the trials that ran out of time from above, in each seat's frame (the target at
the origin, the seat's front edge up the page), coloured by the pelvis's height above the target:
one row per trials file.
"""

import argparse
import json
import statistics
import sys


# A timed-out pelvis this far behind the target (m) stopped at the back of the seat; one this far to a
# side of it, not behind, stopped beside the seat; the rest are in front of it or over it.
BEHIND_M = 0.1
BESIDE_M = 0.3


def position(offset):
    """Where a timed-out pelvis stopped against the seat: `behind`, `beside` or `in_front`."""
    left, _, forward = offset
    if forward < -BEHIND_M:
        return "behind"
    return "beside" if abs(left) > BESIDE_M else "in_front"


def median(values):
    values = list(values)
    return round(statistics.median(values), 3) if values else None


def summarize(trials, seated_up, standing_up):
    rows = {}
    for t in trials:
        rows.setdefault(t["object"], []).append(t)
    out = []
    for obj in sorted(rows):
        ts = rows[obj]
        up = [t for t in ts if not t["success"] and not t["fell"] and t.get("final_seat_offset_m")]
        seated = [t for t in up if abs(t["final_seat_offset_m"][1]) < seated_up]
        standing = [t for t in up if t["final_seat_offset_m"][1] > standing_up]
        at = {"behind": [], "beside": [], "in_front": []}
        for t in up:
            at[position(t["final_seat_offset_m"])].append(t)
        out.append({
            "object": obj,
            "trials": len(ts),
            "success": sum(t["success"] for t in ts),
            "fell": sum(t["fell"] for t in ts),
            # Success counts a trial that reached the target once, so these are in both counts.
            "sat_then_fell": sum(t["success"] and t["fell"] for t in ts),
            "timed_out": len(up),
            "seated_elsewhere": len(seated),
            "seated_median_forward_m": median(t["final_seat_offset_m"][2] for t in seated),
            "seated_median_side_m": median(abs(t["final_seat_offset_m"][0]) for t in seated),
            "seated_within_0_3_m": sum(t["final_distance_m"] < 0.3 for t in seated),
            "standing": len(standing),
            "standing_median_forward_m": median(t["final_seat_offset_m"][2] for t in standing),
            "between": len(up) - len(seated) - len(standing),
            "behind": len(at["behind"]),
            "beside": len(at["beside"]),
            "in_front": len(at["in_front"]),
            "in_front_median_distance_m": median(t["final_distance_m"] for t in at["in_front"]),
        })
    return out


def plot(runs, path):
    """`runs`: (label, trials) pairs, one row of panels each, one panel per object."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    objects = sorted({t["object"] for _, trials in runs for t in trials})
    fig, axes = plt.subplots(len(runs), len(objects), figsize=(3.0 * len(objects), 3.0 * len(runs)),
                             sharex=True, sharey=True, squeeze=False)
    sc = None
    for row, (label, trials) in zip(axes, runs):
        for ax, obj in zip(row, objects):
            ts = [t for t in trials if t["object"] == obj and t.get("final_seat_offset_m")]
            up = [t for t in ts if not t["success"] and not t["fell"]]
            depths = [t["seat_depth_m"] for t in ts if t.get("seat_depth_m") is not None]
            if depths:
                ax.axhline(statistics.median(depths), color="0.5", lw=0.8, ls="--")
            sc = ax.scatter([-t["final_seat_offset_m"][0] for t in up], [t["final_seat_offset_m"][2] for t in up],
                            c=[t["final_seat_offset_m"][1] for t in up], s=4, cmap="viridis", vmin=0.0, vmax=0.45)
            ax.add_patch(plt.Circle((0, 0), 0.2, fill=False, color="red", lw=0.8))
            ok = sum(t["success"] for t in ts)
            ax.set_title(f"{label}, {obj}\n{ok} sat, {len(up)} out of time (of {len(ts)})", fontsize=8)
            ax.set_xlim(-1.5, 1.5)
            ax.set_ylim(-1.5, 1.5)
            ax.set_aspect("equal")
        row[0].set_ylabel("ahead of the target (m)")
    for ax in axes[-1]:
        ax.set_xlabel("right of the target (m)")
    if sc is not None:
        fig.colorbar(sc, ax=axes, label="pelvis above the target (m)", shrink=0.6)
    fig.savefig(path, dpi=100, bbox_inches="tight")
    print("wrote", path, file=sys.stderr)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trials", required=True, nargs="+", help="`hsi eval interphys --output` files (sit)")
    p.add_argument("--labels", nargs="+", help="one per trials file, for the printout and the plot's rows")
    p.add_argument("--seated-up", type=float, default=0.12,
                   help="|pelvis height - target height| below this counts as seated (m)")
    p.add_argument("--standing-up", type=float, default=0.25,
                   help="pelvis this far above the target counts as standing (m)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", help="also draw the timed-out trials' end points (PNG)")
    a = p.parse_args()
    labels = a.labels or a.trials
    if len(labels) != len(a.trials):
        raise SystemExit(f"{len(labels)} labels for {len(a.trials)} trials files")
    runs = []
    for label, path in zip(labels, a.trials):
        with open(path) as f:
            trials = json.load(f)["trials"]
        if not any(t.get("final_seat_offset_m") for t in trials):
            raise SystemExit(f"{path}: no final_seat_offset_m in its trials (a sit evaluation from before"
                             " 2026-12-24, or another task)")
        runs.append((label, trials))
    if a.plot:
        plot(runs, a.plot)
    results = {label: summarize(trials, a.seated_up, a.standing_up) for label, trials in runs}
    if a.json:
        print(json.dumps(results, indent=1))
        return
    for label, rows in results.items():
        print(label)
        for r in rows:
            print(f"{r['object']:>10}: {r['trials']} trials, {r['success']} sat on the target, {r['fell']} fell"
                  f" ({r['sat_then_fell']} of them after sitting),"
                  f" {r['timed_out']} ran out of time: {r['behind']} behind the target, {r['beside']} beside it,"
                  f" {r['in_front']} in front or over the seat (median {r['in_front_median_distance_m']} m"
                  f" from the target); {r['seated_elsewhere']} of them seated, {r['standing']} standing")


if __name__ == "__main__":
    main()
