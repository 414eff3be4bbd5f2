"""A pessimistic dream against collect's floor on tuning Ms: one record
(data/metrics/variants/photo-pessimism-prereg.md).

    .venv/bin/python scripts/pessimism_report.py OUT.json M_DIR ...

Each M_DIR holds a collect's `transitions.h5` and train-mdn's `mdn.json` (with its
`model_policy`), and one folder per arm that ran on it (`plain`, `pessimism`, `floor`), each
with the `wmhri evaluate --json` outputs `eval-N.json` of its dream-only Cs; the floor arm's M
is `M_DIR-f0.1/mdn.json`. Per M: its smallest margin (and whether it is flagged, below
`--min-margin`'s default), each arm's Cs; over the flagged Ms, each arm's mean paired
difference against `plain`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ARMS = ("plain", "pessimism", "floor", "pessimism-state")
FLAG = 1.5  # train-mdn --min-margin's default


def m_row(folder: Path) -> dict:
    """One M's margin and its arms' success."""
    mdn = json.loads((folder / "mdn.json").read_text())
    policy = mdn["model_policy"]
    row = {
        "m": folder.name,
        "margin": policy["margin"],
        "margin_state": policy["margin_state"],
        "margin_action": policy["margin_action"],
        "any_action_mean": mdn["reward_any_action"]["mean"],
        "flagged": policy["margin"] < FLAG,
        "arms": {},
    }
    floor = folder.parent / f"{folder.name}-f0.1" / "mdn.json"
    if floor.exists():
        row["floor_margin"] = json.loads(floor.read_text())["model_policy"]["margin"]
    for arm in ARMS:
        files = sorted((folder / arm).glob("eval-*.json"))
        if files:
            success = [json.loads(f.read_text())["success_rate"] for f in files]
            row["arms"][arm] = {"per_seed": success, "mean": float(np.mean(success))}
    return row


def paired(rows: list[dict], flagged: bool) -> dict:
    """Each arm's mean difference against plain over the Ms flagged (or not)."""
    out = {}
    for arm in ARMS[1:]:
        diffs = [
            r["arms"][arm]["mean"] - r["arms"]["plain"]["mean"]
            for r in rows
            if r["flagged"] == flagged and arm in r["arms"] and "plain" in r["arms"]
        ]
        if diffs:
            out[arm] = {"ms": len(diffs), "diffs": diffs, "mean": float(np.mean(diffs))}
    return out


def main() -> None:
    out, folders = Path(sys.argv[1]), [Path(p) for p in sys.argv[2:]]
    rows = [m_row(f) for f in folders]
    record = {"ms": rows, "flagged": paired(rows, True), "unflagged": paired(rows, False)}
    out.write_text(json.dumps(record, indent=2) + "\n")
    for r in rows:
        arms = ", ".join(f"{a} {v['mean']:.1%}" for a, v in r["arms"].items())
        print(f"{r['m']}: margin {r['margin']:.2f} at {r['margin_state']} ({arms})")
    print(json.dumps({k: record[k] for k in ("flagged", "unflagged")}))


if __name__ == "__main__":
    main()
