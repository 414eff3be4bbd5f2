"""The record of sequence-pessimism-trace-prereg.md: mixed on the sequence variant without
pessimism (`--optimism 0`, avoid kept) against session 40's default arm on the same draw,
and the pre-registered reading.

    .venv/bin/python scripts/pessimism_trace_record.py OUT.json TRACE_DIR

TRACE_DIR holds `mixed-ARM-S.json` (train-controller's metrics) and `eval-ARM-S.json`
(`wmhri evaluate --json` on the test bank) for ARM `opt0` at S = 10, 15, 20, 25, 30 and ARM
`def` at S = 10 (the reproduction check), and `times` ("ARM SEED SECONDS" lines).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

SEEDS = (10, 15, 20, 25, 30)
S40 = Path(__file__).parent.parent / "data/metrics/variants/sequence-rnn-s40.json"


def row(trace: Path, arm: str, seed: int, source: str = "mixed") -> dict:
    """One seed of a sequence trace: train-controller's `SOURCE-ARM-SEED.json` and
    `evaluate --json`'s `eval-ARM-SEED.json` in TRACE_DIR."""
    m = json.loads((trace / f"{source}-{arm}-{seed}.json").read_text())
    e = json.loads((trace / f"eval-{arm}-{seed}.json").read_text())
    return {
        "seed": seed,
        "success": e["success_rate"],
        "episodes_to_solve": m["episodes_to_solve"],
        "real_steps": m["real_steps"],
    }


def main() -> None:
    out, trace = Path(sys.argv[1]), Path(sys.argv[2])
    s40 = json.loads(S40.read_text())["sources"]["mixed"]
    check = row(trace, "def", 10)
    was = next(r for r in s40["per_seed"] if r["seed"] == 10)
    reproduced = (round(check["success"], 3), check["episodes_to_solve"]) == (
        round(was["success"], 3),
        was["episodes_to_solve"],
    )
    opt0 = [row(trace, "opt0", s) for s in SEEDS]
    p, d = float(np.mean([r["success"] for r in opt0])), s40["success_mean"]
    if p >= d + 0.01 and p >= 0.99:
        reading = "pessimism named as the cause on this draw"
    elif abs(p - d) <= 0.005:
        reading = "pessimism ruled out as the cause on this draw"
    else:
        reading = "inconclusive"
    seconds = {}
    for line in (trace / "times").read_text().splitlines():
        arm, seed, secs = line.split()
        seconds[f"{arm}-{seed}"] = None if secs == "na" else float(secs)  # na: not timed
    record = {
        "what": "session 41: sequence-pessimism-trace-prereg.md; the README's sequence command "
        "as dvc exp run ... train-mdn generate-test-images in a fresh clone of f654830 (two "
        "threads), then one thread: wmhri train-controller --params params.yaml --source "
        "mixed --seed S [--optimism 0], wmhri evaluate --controller C --mdn data/mdn.h5 "
        "--seed 5000 --json (test bank, 10 x 100)",
        "reproduction_check": {"now": check, "session_40": was, "reproduced": reproduced},
        "optimism_0": {
            "per_seed": opt0,
            "success_mean": p,
            "success_worst": min(r["success"] for r in opt0),
            "episodes_to_solve_mean": float(np.mean([r["episodes_to_solve"] or 500 for r in opt0])),
        },
        "default_session_40": {
            "success_mean": d,
            "success_worst": s40["success_worst"],
            "episodes_to_solve_mean": s40["episodes_to_solve_mean"],
        },
        "seconds": seconds,
        "reading": reading if reproduced else "draw not reproduced: " + reading,
    }
    out.write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps({k: record[k] for k in ("reproduction_check", "reading")}, indent=1))
    print("optimism 0:", [(r["seed"], r["success"], r["episodes_to_solve"]) for r in opt0])
    print(f"mean {100 * p:.2f} against {100 * d:.2f}")


if __name__ == "__main__":
    main()
