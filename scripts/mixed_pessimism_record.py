"""The record of pickplace-mixed-pessimism-prereg.md from its runs' files.

    .venv/bin/python scripts/mixed_pessimism_record.py RUN_DIR RESULTS_JSON OUT.json

RUN_DIR holds `plain/` and `pessimism/`, each with `mixed-N.json` (train-controller's
metrics) and `eval-N.json` (`wmhri evaluate --json` on the test bank) for N = 10..14;
RESULTS_JSON is the pipeline's results.json of the same data, for its matched baseline.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from _runs import success_spread

from wmhri.report import t_interval

SEEDS = range(10, 15)


def arm(folder: Path) -> dict:
    """One arm's seeds: test-bank success, episodes and real steps to solve."""
    rows = []
    for n in SEEDS:
        e = json.loads((folder / f"eval-{n}.json").read_text())
        m = json.loads((folder / f"mixed-{n}.json").read_text())
        keys = ("episodes_to_solve", "real_steps_to_solve", "episodes")
        rows.append({"seed": n, "success": e["success_rate"], **{k: m.get(k) for k in keys}})
    s = np.array([r["success"] for r in rows])
    return {
        "per_seed": rows,
        **success_spread(s),
        "episodes_to_solve_mean": float(np.mean([r["episodes_to_solve"] for r in rows])),
        "real_steps_to_solve_mean": float(np.mean([r["real_steps_to_solve"] for r in rows])),
    }


def main() -> None:
    run, results, out = map(Path, sys.argv[1:])
    arms = {a: arm(run / a) for a in ("plain", "pessimism")}
    pairs = zip(arms["pessimism"]["per_seed"], arms["plain"]["per_seed"], strict=True)
    d = np.array([a["success"] - b["success"] for a, b in pairs])
    base = json.loads(results.read_text())["sources"]["baseline"]
    record = {
        "arms": arms,
        "paired_pessimism_minus_plain": {
            "diffs": d.tolist(),
            "mean": float(d.mean()),
            "t95": t_interval(d),
        },
        "rule1_all_seeds_100": arms["pessimism"]["all_100"],
        "rule2_mean_no_lower": arms["pessimism"]["success_mean"] >= arms["plain"]["success_mean"],
        "matched_baseline_episodes_to_solve_mean": base["episodes_to_solve_mean"],
    }
    out.write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps({k: v for k, v in record.items() if k != "arms"}))


if __name__ == "__main__":
    main()
