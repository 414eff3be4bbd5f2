"""The exploration floor of issue 14's episode targets (wmhri/floor.py): episodes to solve
`pickplace` for an oracle learner that reads the true state, against the targets and the
pipeline's measured mixed and baseline figures (data/metrics/results.json); and the best
evaluation success after a few real episodes (the young-M planning target's 25). Writes
data/metrics/solve_floor.json.

    .venv/bin/python scripts/solve_floor.py [RUNS]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from wmhri.floor import floor, success_after

YOUNG = (25, 50, 100)  # real episodes after which the oracle's success is measured
SEEDS = 5  # a report's controller seeds: the targets are on their mean
TARGET = 50  # issue 14: mixed's real episodes to solve, mean
RATIO = 0.33  # issue 14: ... and at most this times the matched baseline's


def main(runs: int = 20000) -> None:
    solved = floor(runs, seed=0)
    means = solved[: runs // SEEDS * SEEDS].reshape(-1, SEEDS).mean(1)
    results = json.loads(Path("data/metrics/results.json").read_text())["sources"]
    baseline = results["baseline"]["episodes_to_solve_mean"]
    out = {
        "command": f".venv/bin/python scripts/solve_floor.py {runs}",
        "runs": runs,
        "mean": float(solved.mean()),
        "std": float(solved.std(ddof=1)),
        "percentiles_5_50_95": [float(np.percentile(solved, q)) for q in (5, 50, 95)],
        "p_one_run_within_target": float(np.mean(solved <= TARGET)),
        "p_mean_of_5_within_target": float(np.mean(means <= TARGET)),
        "pipeline_mixed_mean": results["mixed"]["episodes_to_solve_mean"],
        "pipeline_baseline_mean": baseline,
        "floor_vs_baseline": float(solved.mean() / baseline),
        "target_vs_baseline": RATIO,
        "p_mean_of_5_within_ratio_target": float(np.mean(means <= RATIO * baseline)),
    }
    rng = np.random.default_rng(1)
    for n in YOUNG:
        young = np.array([success_after(n, rng) for _ in range(runs // 10)])
        out[f"success_after_{n}"] = {
            "mean": float(young.mean()),
            "std": float(young.std(ddof=1)),
            "p_within_95": float(np.mean(young >= 0.95)),
        }
    Path("data/metrics/solve_floor.json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
