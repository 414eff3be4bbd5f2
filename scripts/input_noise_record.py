"""The record of input-noise-prereg.md: C learning from V's mean latents (input noise 0)
against draws from V's posterior (0.5) for the sources with real steps, on two data draws,
and the pre-registered rule.

    .venv/bin/python scripts/input_noise_record.py OUT.json DRAW=RUN_DIR ...

Each RUN_DIR is what `scripts/input_noise_arms.sh RUN_DIR` wrote: `SOURCE-ARM/` folders (ARM
old for `--input-noise 0`, new for `--input-noise 0.5`) with train-controller's
`SOURCE-N.json` and `eval-N.json` for N = 10..14, and `times`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from default_record import print_arms, two_arms
from explore_record import rule

SOURCES = ("real", "mixed", "baseline")  # every one is ruled
GAIN = ("real", "mixed")  # the episodes the tuning seeds saved must be saved here too


def main() -> None:
    out, draws = Path(sys.argv[1]), dict(a.split("=", 1) for a in sys.argv[2:])
    record, passed, saved = {"draws": {}}, [], {s: [] for s in GAIN}
    for draw, folder in draws.items():
        rows = record["draws"][draw] = {}
        for source in SOURCES:
            rows[source] = row = two_arms(Path(folder), source)
            row["rule"] = rule(row["old"], row["new"])
            passed.append(all(row["rule"].values()))
            print_arms(draw, source, row)
            if source in GAIN:
                old, new = row["old"], row["new"]
                saved[source].append(old["episodes_to_solve_mean"] - new["episodes_to_solve_mean"])
    record["episodes_saved_mean"] = {s: float(np.mean(v)) for s, v in saved.items()}
    verdict = all(passed) and all(v > 0 for v in record["episodes_saved_mean"].values())
    record["input_noise_becomes_default"] = verdict
    out.write_text(json.dumps(record, indent=2) + "\n")
    print("episodes saved, mean over draws:", record["episodes_saved_mean"])
    print("input noise 0.5 becomes the default:", verdict)


if __name__ == "__main__":
    main()
