"""One JSON of a `scripts/sequence_optimism.sh` run: the five dream C's test-bank success
(mean, std, 95% t interval, worst), each round's recollecting, and per order what M's data
hold at the last ask (visits after the two right gives / rewarded last gives; the true
states are read only to count).

    .venv/bin/python scripts/optimism_summary.py OUT [OPTIMISM] > summary.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from sequence_holes import data_counts

from wmhri.report import t_interval


def dream_summary(out: Path) -> dict:
    """The five dream C's test-bank success in OUT (eval-dream-10..14.json)."""
    evals = [json.loads((out / f"eval-dream-{s}.json").read_text()) for s in range(10, 15)]
    rates = np.array([e["success_rate"] for e in evals])
    return {
        "per_seed": rates.round(4).tolist(),
        "success_mean": float(rates.mean()),
        "success_std": float(rates.std(ddof=1)),
        "success_ci95_t": t_interval(rates),
        "success_worst": float(rates.min()),
    }


def summary(out: Path, optimism: float | None) -> dict:
    rounds = json.loads((out / "iterate" / "iterate.json").read_text())["rounds"]
    visits, paid = data_counts(out / "iterate" / "transitions.h5")
    mdn = json.loads((out / "mdn.json").read_text())
    return {
        "optimism": optimism,
        "dream": dream_summary(out),
        "iterate": [{k: r[k] for k in ("round", "real_steps", "success_rate")} for r in rounds],
        "last_asks_visits_rewarded": {o: [visits[o], paid[o]] for o in sorted(visits)},
        "mdn": {k: mdn[k] for k in ("nll_per_dim", "reward_accuracy") if k in mdn},
    }


if __name__ == "__main__":
    opt = float(sys.argv[2]) if len(sys.argv) > 2 else None
    print(json.dumps(summary(Path(sys.argv[1]), opt), indent=2))
