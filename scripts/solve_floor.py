"""The exploration floor of issue 14's episode targets (wmhri/floor.py): episodes to solve
`pickplace` for an oracle learner that reads the true state, against the targets and the
pipeline's measured mixed and baseline figures (data/metrics/results.json); and the best
evaluation success after a few real episodes (the young-M planning target's 25). Each
figure with ideal exploration and with mixed's epsilon schedule (params.yaml), which the
matched baseline and the young-M runs share. Writes data/metrics/solve_floor.json.

    .venv/bin/python scripts/solve_floor.py [RUNS]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import yaml

from wmhri.floor import floor, success_after

DECAYS = (5, 10, 15, 30)  # epsilon schedules (episodes from 1 to 0) the oracle is run on
YOUNG = (25, 50, 100)  # real episodes after which the oracle's success is measured
SEEDS = 5  # a report's controller seeds: the targets are on their mean
TARGET = 50  # issue 14: mixed's real episodes to solve, mean
RATIO = 0.33  # issue 14: ... and at most this times the matched baseline's


def solving(runs: int, seed: int, decay: int, baseline: float) -> dict:
    solved = floor(runs, seed=seed, epsilon_decay=decay)
    means = solved[: runs // SEEDS * SEEDS].reshape(-1, SEEDS).mean(1)  # 5-seed means
    return {
        "epsilon_decay": decay,
        "runs": runs,
        "mean": float(solved.mean()),
        "std": float(solved.std(ddof=1)),
        "percentiles_5_50_95": [float(np.percentile(solved, q)) for q in (5, 50, 95)],
        "p_one_run_within_target": float(np.mean(solved <= TARGET)),
        "p_mean_of_5_within_target": float(np.mean(means <= TARGET)),
        "vs_baseline": float(solved.mean() / baseline),
        "p_mean_of_5_within_ratio_target": float(np.mean(means <= RATIO * baseline)),
    }


def young(runs: int, seed: int, decay: int) -> dict:
    rng, out = np.random.default_rng(seed), {}
    for n in YOUNG:
        success = np.array([success_after(n, rng, epsilon_decay=decay) for _ in range(runs)])
        out[f"after_{n}"] = {
            "mean": float(success.mean()),
            "std": float(success.std(ddof=1)),
            "p_within_95": float(np.mean(success >= 0.95)),
        }
    return out


def main(runs: int = 20000) -> None:
    params = yaml.safe_load(Path("params.yaml").read_text())
    decay = params["controller"]["sources"]["mixed"]["epsilon_decay"]
    results = json.loads(Path("data/metrics/results.json").read_text())["sources"]
    baseline = results["baseline"]["episodes_to_solve_mean"]
    out = {
        "command": f".venv/bin/python scripts/solve_floor.py {runs}",
        "targets": {"episodes_to_solve_mean": TARGET, "vs_baseline": RATIO, "young": 0.95},
        "pipeline_mixed_mean": results["mixed"]["episodes_to_solve_mean"],
        "pipeline_baseline_mean": baseline,
        "solve_ideal": solving(runs, 0, 0, baseline),
        "solve_mixed_epsilon": solving(runs // 4, 2, decay, baseline),
        "solve_by_decay": {
            str(d): solving(runs // 4, 4, d, baseline) for d in DECAYS if d != decay
        },
        "success_ideal": young(runs // 10, 1, 0),
        "success_mixed_epsilon": young(runs // 10, 3, decay),
    }
    Path("data/metrics/solve_floor.json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
