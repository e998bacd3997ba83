"""Adds `hsi eval interphys --json` reports (and a status line) to a shipped policy's model card.

    hsi eval interphys --task sit --trials 4096 --seed 0 --json > /tmp/sit.json
    python -m python.train.interphys.add_eval --card assets/models/interphys/sit/model_card.json \
        --report heldout=/tmp/sit.json --status "weak: ..."

Reports are stored under `evaluation.<name>` as printed, so the card carries the measured numbers,
not a summary typed by hand. The card is replaced atomically.
"""

import argparse
import json
import os


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--card", required=True)
    p.add_argument("--report", action="append", default=[], help="NAME=FILE (an `hsi eval interphys --json` output)")
    p.add_argument("--status", help="one line on what the policy can and cannot do")
    p.add_argument("--note", action="append", default=[], help="KEY=TEXT added under training.notes")
    a = p.parse_args()
    card = json.load(open(a.card))
    card.setdefault("evaluation", {})
    for r in a.report:
        name, _, path = r.partition("=")
        if not name or not path:
            raise SystemExit(f"--report {r!r}: expected NAME=FILE")
        with open(path) as f:
            try:
                rep = json.load(f)
            except json.JSONDecodeError as e:
                raise SystemExit(f"{path}: not an `hsi eval interphys --json` report ({e})")
        if "success_rate" not in rep or "trials" not in rep:
            raise SystemExit(f"{path}: no success_rate / trials keys")
        card["evaluation"][name] = rep
    for n in a.note:
        key, _, text = n.partition("=")
        card.setdefault("training", {}).setdefault("notes", {})[key] = text
    if a.status:
        card["status"] = a.status
    tmp = a.card + ".tmp"
    with open(tmp, "w") as f:
        json.dump(card, f, indent=1)
    os.replace(tmp, a.card)
    print(f"updated {a.card}: evaluation {sorted(card['evaluation'])}")


if __name__ == "__main__":
    main()
