"""The record of settle-default-prereg.md (and, with `--kind unsolved`, of
unsolved-default-prereg.md): avoid against another explore kind (settle: avoid, and where
an action paid near the input and never failed there, C's best such action; unsolved:
avoid, exploring only where no action paid so) for the sources with real steps, on two
data draws, and the pre-registered rule (the same for both), one verdict for each of real
and mixed.

    .venv/bin/python scripts/settle_record.py [--kind KIND] OUT.json DRAW=RUN_DIR ...

Each RUN_DIR is what `scripts/arms.sh RUN_DIR "real mixed baseline" "--explore avoid"
"--explore KIND"` wrote: `SOURCE-ARM/` folders (ARM old for avoid, new for KIND) with
train-controller's `SOURCE-N.json` and `eval-N.json` for N = 10..14, and `times`.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from default_record import write_verdict
from explore_record import RULED, draw_rows


def main() -> None:
    args, kind = sys.argv[1:], "settle"
    if args[0] == "--kind":
        kind, args = args[1], args[2:]
    out, draws = Path(args[0]), dict(a.split("=", 1) for a in args[1:])
    record = {"draws": {}}
    for draw, folder in draws.items():
        record["draws"][draw] = draw_rows(draw, folder, [])
    shown, verdicts = [], {}
    for source in RULED:
        rows = [record["draws"][d][source] for d in draws]
        gains = [
            r["old"]["episodes_to_solve_mean"] - r["new"]["episodes_to_solve_mean"] for r in rows
        ]
        saved = float(np.mean(gains))
        record[f"{source}_episodes_saved_mean"] = saved
        verdicts[source] = all(all(r["rule"].values()) for r in rows) and saved > 0
        shown += [(f"{source} episodes saved, mean over draws", saved),
                  (f"{kind} becomes {source}'s default", verdicts[source])]  # fmt: skip
    for draw in draws:  # mixed against the matched baseline, which keeps avoid
        d = record["draws"][draw]
        for arm in ("old", "new"):
            ratio = (
                d["mixed"][arm]["episodes_to_solve_mean"]
                / d["baseline"]["old"]["episodes_to_solve_mean"]
            )
            d["mixed"][arm]["ratio_to_avoid_baseline"] = ratio
            shown.append((f"{draw} mixed ({arm}) / baseline (avoid)", round(ratio, 3)))
    record[f"{kind}_defaults"] = verdicts
    write_verdict(out, record, f"{kind}_becomes_a_default", any(verdicts.values()), shown)


if __name__ == "__main__":
    main()
