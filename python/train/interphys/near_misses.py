"""Where the sit trials that neither succeed nor fall end up, from `hsi eval interphys --output` files.

Each trial's `final_seat_offset_m` is the pelvis less the target in the seat's frame (left, up,
forward towards the front edge). A trial that ran out of time with the pelvis within
`--seated-up` of the target's height sat down, but elsewhere: on the front edge (forward), off to a
side, or behind. One higher than `--standing-up` stands (in front of the seat or beside it).

    python -m python.train.interphys.near_misses --trials /tmp/sit_trials.json [--json] \
        [--plot docs/img/interphys_sit_near_misses.png]

`--plot` draws the trials that ran out of time from above, in each seat's frame (the target at
the origin, the seat's front edge up the page), coloured by the pelvis's height above the target.
"""

import argparse
import json
import statistics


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

        def med(xs, i):
            return round(statistics.median(x["final_seat_offset_m"][i] for x in xs), 3) if xs else None

        out.append({
            "object": obj,
            "trials": len(ts),
            "success": sum(t["success"] for t in ts),
            "fell": sum(t["fell"] for t in ts),
            "timed_out": len(up),
            "seated_elsewhere": len(seated),
            "seated_median_forward_m": med(seated, 2),
            "seated_median_side_m": round(statistics.median(abs(x["final_seat_offset_m"][0]) for x in seated), 3)
            if seated else None,
            "seated_within_0_3_m": sum(t["final_distance_m"] < 0.3 for t in seated),
            "standing": len(standing),
            "standing_median_forward_m": med(standing, 2),
            "between": len(up) - len(seated) - len(standing),
        })
    return out


def plot(trials, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    objects = sorted({t["object"] for t in trials})
    fig, axes = plt.subplots(1, len(objects), figsize=(3.2 * len(objects), 3.8), sharey=True)
    axes = [axes] if len(objects) == 1 else axes
    for ax, obj in zip(axes, objects):
        ts = [t for t in trials if t["object"] == obj and t.get("final_seat_offset_m")]
        up = [t for t in ts if not t["success"] and not t["fell"]]
        depth = statistics.median(t["seat_depth_m"] for t in ts if t.get("seat_depth_m") is not None)
        sc = ax.scatter([-t["final_seat_offset_m"][0] for t in up], [t["final_seat_offset_m"][2] for t in up],
                        c=[t["final_seat_offset_m"][1] for t in up], s=4, cmap="viridis", vmin=0.0, vmax=0.45)
        ax.axhline(depth, color="0.5", lw=0.8, ls="--")
        ax.add_patch(plt.Circle((0, 0), 0.2, fill=False, color="red", lw=0.8))
        ax.set_title(f"{obj}: {len(up)} of {len(ts)} timed out", fontsize=9)
        ax.set_xlim(-1.5, 1.5)
        ax.set_ylim(-1.5, 1.5)
        ax.set_aspect("equal")
        ax.set_xlabel("right of the target (m)")
    axes[0].set_ylabel("ahead of the target (m); dashed: median front edge")
    fig.colorbar(sc, ax=axes, label="pelvis above the target (m)", shrink=0.8)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    print("wrote", path)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trials", required=True, help="an `hsi eval interphys --output` file (sit)")
    p.add_argument("--seated-up", type=float, default=0.12,
                   help="|pelvis height - target height| below this counts as seated (m)")
    p.add_argument("--standing-up", type=float, default=0.25,
                   help="pelvis this far above the target counts as standing (m)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", help="also draw the timed-out trials' end points (PNG)")
    a = p.parse_args()
    with open(a.trials) as f:
        trials = json.load(f)["trials"]
    if not any(t.get("final_seat_offset_m") for t in trials):
        raise SystemExit(f"{a.trials}: no final_seat_offset_m in its trials (a sit evaluation from before"
                         " 2026-12-24, or another task)")
    rows = summarize(trials, a.seated_up, a.standing_up)
    if a.plot:
        plot(trials, a.plot)
    if a.json:
        print(json.dumps(rows, indent=1))
        return
    for r in rows:
        print(f"{r['object']:>10}: {r['trials']} trials, {r['success']} sat on the target, {r['fell']} fell,"
              f" {r['timed_out']} ran out of time: {r['seated_elsewhere']} seated elsewhere"
              f" (median {r['seated_median_forward_m']} m forward, {r['seated_median_side_m']} m aside;"
              f" {r['seated_within_0_3_m']} within 0.3 m), {r['standing']} standing"
              f" (median {r['standing_median_forward_m']} m forward), {r['between']} in between")


if __name__ == "__main__":
    main()
