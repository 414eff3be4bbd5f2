"""`--restarts K` against one C at K times the budget, per M (README: "Restarts against one
longer C"): arm A keeps, of the K single C's in DIR, the one with the highest greedy
success inside M (what `train-controller --restarts K` keeps); arm B is DIR's one long C.

    .venv/bin/python scripts/restarts_arms.py OUT.json PREREG.md DIR:SEEDS [DIR:SEEDS ...]

DIR is laid out as for scripts/imagined_choice.py (mdn.h5, dream-S.h5/.json,
eval-dream-S.json for S in SEEDS) and also holds `eval-long-10.json`, the long C's test-bank
evaluation. Writes per M: every C's signals and real success, the C kept by greedy success
in M and by training success, the long C's success; and over the M's: each arm's mean ±
std with a 95% t interval, the worst M, and the paired differences; with the
pre-registration's text.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from imagined_choice import choose

from wmhri.report import t_interval


def stats(values: list[float]) -> dict:
    v = np.asarray(values, float)
    return {
        "per_m": [round(float(x), 4) for x in v],
        "mean": float(v.mean()),
        "std": float(v.std(ddof=1)) if len(v) > 1 else None,
        "ci95_t": t_interval(v) if len(v) > 1 else None,
        "worst": float(v.min()),
    }


def main(out: Path, prereg: Path, specs: list[str]) -> None:
    per_m = choose(specs)
    for spec, row in zip(specs, per_m.values(), strict=True):
        d = Path(spec.split(":")[0])
        row["long"] = json.loads((d / "eval-long-10.json").read_text())["success_rate"]
        row["long_training"] = json.loads((d / "long-10.json").read_text())
    arms = {
        "restarts_kept_by_imagined": [m["kept_imagined"]["real"] for m in per_m.values()],
        "kept_by_final_success_rate": [m["kept_final"]["real"] for m in per_m.values()],
        "one_long_c": [m["long"] for m in per_m.values()],
        "single_c_average": [m["mean_real"] for m in per_m.values()],
    }
    a, b = np.asarray(arms["restarts_kept_by_imagined"]), np.asarray(arms["one_long_c"])
    avg = np.asarray(arms["single_c_average"])
    summary = {
        "arms": {k: stats(v) for k, v in arms.items()},
        "paired_restarts_minus_long": stats(list(a - b)),
        "paired_restarts_minus_average": stats(list(a - avg)),
        "rule_passed": bool(a.mean() >= b.mean() and a.min() >= b.min()),
    }
    result = {"prereg": prereg.read_text(), "per_m": per_m, "summary": summary}
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3:])
