"""Adds evaluation reports (`hsi eval samp ... --json > task.json`) to a model folder's
model_card.json, under "evaluation", keyed by task. The numbers come from the reports as
written; nothing is recomputed here.

    python -m samp.card --models ../../assets/models/samp sit.json lie.json locomotion.json
"""

import argparse
import json
import os


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", required=True)
    ap.add_argument("reports", nargs="+")
    args = ap.parse_args()
    path = os.path.join(args.models, "model_card.json")
    with open(path) as f:
        card = json.load(f)
    ev = card.setdefault("evaluation", {})
    for r in args.reports:
        with open(r) as f:
            rep = json.load(f)
        rep.pop("per_trial", None)
        ev[rep["task"]] = rep
    with open(path + ".tmp", "w") as f:
        json.dump(card, f, indent=1)
    os.replace(path + ".tmp", path)
    print(f"{path}: evaluation for {sorted(ev)}")


if __name__ == "__main__":
    main()
