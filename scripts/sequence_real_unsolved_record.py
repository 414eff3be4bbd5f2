"""The record of sequence-real-unsolved-prereg.md: real-trained C on the sequence variant
with `--explore unsolved` against session 40's avoid arm on the same draw
(`sequence-rnn-s40.json`), the reproduction check, and the pre-registered rule.

    .venv/bin/python scripts/sequence_real_unsolved_record.py OUT.json TRACE_DIR

TRACE_DIR holds `real-ARM-S.json` (train-controller's metrics) and `eval-ARM-S.json`
(`wmhri evaluate --json` on the test bank) for ARM `unsolved` at S = 10, 15, 20, 25, 30
and ARM `avoid` at S = 10 (the reproduction check), and `times` ("ARM SEED SECONDS").
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from pessimism_trace_record import S40, SEEDS, row


def main() -> None:
    out, trace = Path(sys.argv[1]), Path(sys.argv[2])
    avoid = json.loads(S40.read_text())["sources"]["real"]
    check, was = row(trace, "avoid", 10, "real"), avoid["per_seed"][0]
    reproduced = (round(check["success"], 3), check["episodes_to_solve"]) == (
        round(was["success"], 3),
        was["episodes_to_solve"],
    )
    rows = [row(trace, "unsolved", s, "real") for s in SEEDS]
    success = [r["success"] for r in rows]
    episodes = float(np.mean([r["episodes_to_solve"] or 10_000 for r in rows]))
    clauses = {
        "mean_within_0.2": float(np.mean(success)) >= avoid["success_mean"] - 0.002,
        "worst_within_1": min(success) >= avoid["success_worst"] - 0.01,
        "episodes_no_higher": episodes <= avoid["episodes_to_solve_mean"],
    }
    times = dict(
        (f"{arm}-{seed}", float(s))
        for arm, seed, s in (line.split() for line in (trace / "times").read_text().splitlines())
    )
    record = {
        "what": "session 42: sequence-real-unsolved-prereg.md; session 41's rebuild of "
        "session 40's draw, main's code, params.yaml with per-source explore keys (avoid), "
        "one thread: wmhri train-controller --params params.yaml --source real --seed S "
        "--explore unsolved|avoid, wmhri evaluate --controller C --mdn data/mdn.h5 --seed "
        "5000 --json (test bank, 10 x 100)",
        "reproduction_check": {"now": check, "session_40": was, "reproduced": reproduced},
        "unsolved": {
            "per_seed": rows,
            "success_mean": float(np.mean(success)),
            "success_worst": min(success),
            "episodes_to_solve_mean": episodes,
            "real_steps_mean": float(np.mean([r["real_steps"] for r in rows])),
        },
        "avoid_session_40": avoid,
        "seconds": times,
        "clauses": clauses,
        "pin_goes": reproduced and all(clauses.values()),
    }
    out.write_text(json.dumps(record, indent=2) + "\n")
    print("reproduced:", reproduced, check)
    print("unsolved:", [(r["seed"], r["success"], r["episodes_to_solve"]) for r in rows])
    print(f"mean {np.mean(success):.4f} worst {min(success):.3f} episodes {episodes:.1f}")
    print("clauses:", clauses, "pin goes:", record["pin_goes"])


if __name__ == "__main__":
    main()
