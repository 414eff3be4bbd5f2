"""The record of sequence-dream-pessimism-trace-prereg.md: the dream C on the sequence
variant without pessimism (`--optimism 0`) against session 41's default arm on the same
draw (`sequence-rnn-s40.json`), and the pre-registered reading.

    .venv/bin/python scripts/dream_pessimism_record.py OUT.json TRACE_DIR

TRACE_DIR holds, for S = 10, 15, 20, 25, 30, `dream-opt0-S.json` (train-controller's
metrics), `eval-opt0-S.json` (`wmhri evaluate --json`, C alone) and `eval-plan-opt0-S.json`
(the same with the planner), and `times` ("opt0 SEED SECONDS" lines).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from pessimism_trace_record import S40, SEEDS


def row(trace: Path, seed: int) -> dict:
    m = json.loads((trace / f"dream-opt0-{seed}.json").read_text())
    alone = json.loads((trace / f"eval-opt0-{seed}.json").read_text())
    plan = json.loads((trace / f"eval-plan-opt0-{seed}.json").read_text())
    return {
        "seed": seed,
        "success_c_alone": alone["success_rate"],
        "success": plan["success_rate"],
        "kept_seed": m["kept_seed"],
        "imagined_success": m["imagined_success"],
    }


def reading(p: float, d: float) -> str:
    """The pre-registered reading of P (optimism 0) against D (the defaults), C alone."""
    if p >= d + 0.01:
        return "pessimism named as the cause on this draw"
    if abs(p - d) <= 0.005:
        return "pessimism ruled out as the cause on this draw"
    return "inconclusive"


def main() -> None:
    out, trace = Path(sys.argv[1]), Path(sys.argv[2])
    default = json.loads(S40.read_text())["sources"]["dream"]
    rows = [row(trace, s) for s in SEEDS]
    alone = [r["success_c_alone"] for r in rows]
    p, d = float(np.mean(alone)), default["c_alone_mean"]
    times = dict(line.split()[1:] for line in (trace / "times").read_text().splitlines())
    record = {
        "what": "session 42: sequence-dream-pessimism-trace-prereg.md; session 41's rebuild "
        "of session 40's draw, one thread: wmhri train-controller --params params.yaml "
        "--source dream --seed S --transitions data/iterate/4/transitions.h5 --optimism 0, "
        "then wmhri evaluate --controller C --mdn data/mdn.h5 --seed 5000 --json (C alone) "
        "and with --plan 3 --plan-samples 1 --plan-temperature 0.01 --plan-reward expected",
        "optimism_0": {
            "per_seed": rows,
            "c_alone_mean": p,
            "c_alone_std": float(np.std(alone, ddof=1)),
            "c_alone_worst": min(alone),
            "success_mean": float(np.mean([r["success"] for r in rows])),
            "success_worst": min(r["success"] for r in rows),
            "seconds": {seed: float(s) for seed, s in times.items()},
        },
        "default_session_41": default,
        "paired_c_alone_diffs": [
            r["success_c_alone"] - was["success_c_alone"]
            for r, was in zip(rows, default["per_seed"], strict=True)
        ],
        "reading": reading(p, d),
    }
    out.write_text(json.dumps(record, indent=2) + "\n")
    print("optimism 0, C alone:", [(r["seed"], r["success_c_alone"]) for r in rows])
    print("optimism 0, planner:", [(r["seed"], r["success"]) for r in rows])
    print(f"C alone mean {100 * p:.2f} against {100 * d:.2f}: {record['reading']}")


if __name__ == "__main__":
    main()
