"""The record of avoid-default-prereg.md: untried exploration against avoid (untried, and no
greedy repeat of a real failure near the input) for the sources with real steps, on two
data draws, and the pre-registered rule.

    .venv/bin/python scripts/avoid_record.py OUT.json DRAW=RUN_DIR ...

Each RUN_DIR is what `scripts/avoid_arms.sh RUN_DIR` wrote: `SOURCE-ARM/` folders (ARM old
for `--explore untried`, new for `--explore avoid`) with train-controller's `SOURCE-N.json`
and `eval-N.json` for N = 10..14, and `times`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from default_record import arm, paired, times
from explore_record import RULED, SOURCES, rule


def main() -> None:
    out, draws = Path(sys.argv[1]), dict(a.split("=", 1) for a in sys.argv[2:])
    record, passed, real_gain = {"draws": {}}, [], []
    for draw, folder in draws.items():
        run, rows = Path(folder), {}
        secs = times(run)
        for source in SOURCES:
            arms = {a: arm(run / f"{source}-{a}", source, secs.get(f"{source}-{a}", {}))
                    for a in ("old", "new")}  # fmt: skip
            rows[source] = {
                **arms,
                "paired_new_minus_old": paired(arms["new"], arms["old"]),
                "time_new_over_old": arms["new"]["seconds_mean"] / arms["old"]["seconds_mean"],
            }
            if source in RULED:
                rows[source]["rule"] = rule(arms["old"], arms["new"])
                passed.append(all(rows[source]["rule"].values()))
            if source == "real":
                real_gain.append(
                    arms["old"]["episodes_to_solve_mean"] - arms["new"]["episodes_to_solve_mean"]
                )
            for a in ("old", "new"):
                r = arms[a]
                print(
                    f"{draw} {source} {a}: "
                    f"{[round(100 * x['success'], 1) for x in r['per_seed']]} "
                    f"mean {100 * r['success_mean']:.1f} worst {100 * r['success_worst']:.1f} "
                    f"episodes {r['episodes_to_solve_mean']:.1f} "
                    f"{[x['episodes_to_solve'] for x in r['per_seed']]} s {r['seconds_mean']:.1f}"
                )
        record["draws"][draw] = rows
    record["real_episodes_saved_mean"] = float(np.mean(real_gain))
    clauses = all(passed) and record["real_episodes_saved_mean"] > 0
    record["avoid_becomes_default"] = clauses
    out.write_text(json.dumps(record, indent=2) + "\n")
    print("real episodes saved, mean over draws:", record["real_episodes_saved_mean"])
    print("avoid becomes the default:", clauses)


if __name__ == "__main__":
    main()
