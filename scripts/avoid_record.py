"""The record of avoid-default-prereg.md: untried exploration against avoid (untried, and no
greedy repeat of a real failure near the input) for the sources with real steps, on two
data draws, and the pre-registered rule.

    .venv/bin/python scripts/avoid_record.py OUT.json DRAW=RUN_DIR ...

Each RUN_DIR is what `scripts/avoid_arms.sh RUN_DIR` wrote: `SOURCE-ARM/` folders (ARM old
for `--explore untried`, new for `--explore avoid`) with train-controller's `SOURCE-N.json`
and `eval-N.json` for N = 10..14, and `times`.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from default_record import write_verdict
from explore_record import draw_rows


def main() -> None:
    out, draws = Path(sys.argv[1]), dict(a.split("=", 1) for a in sys.argv[2:])
    record, passed, real_gain = {"draws": {}}, [], []
    for draw, folder in draws.items():
        rows = record["draws"][draw] = draw_rows(draw, folder, passed)
        old, new = rows["real"]["old"], rows["real"]["new"]
        real_gain.append(old["episodes_to_solve_mean"] - new["episodes_to_solve_mean"])
    record["real_episodes_saved_mean"] = float(np.mean(real_gain))
    clauses = all(passed) and record["real_episodes_saved_mean"] > 0
    shown = [("real episodes saved, mean over draws", record["real_episodes_saved_mean"])]
    write_verdict(out, record, "avoid_becomes_default", clauses,
                  [*shown, ("avoid becomes the default", clauses)])  # fmt: skip


if __name__ == "__main__":
    main()
