"""The record of input-noise-prereg.md: C learning from V's mean latents (input noise 0)
against draws from V's posterior (0.5) for the sources with real steps, on two data draws,
and the pre-registered rule.

    .venv/bin/python scripts/input_noise_record.py OUT.json DRAW=RUN_DIR ...
    .venv/bin/python scripts/input_noise_record.py --rule fresh OUT.json DRAW=RUN_DIR ...

`--rule fresh` applies input-noise-fresh-prereg.md's rule instead (real and baseline ruled,
mixed reported; the baseline's mean success over the draws higher with the noise, real's no
lower).

Each RUN_DIR is what `scripts/input_noise_arms.sh RUN_DIR` wrote: `SOURCE-ARM/` folders (ARM
old for `--input-noise 0`, new for `--input-noise 0.5`) with train-controller's
`SOURCE-N.json` and `eval-N.json` for N = 10..14, and `times`; and, where present,
`misacted.jsonl` (`scripts/misacted_images.py data/test-images.h5` over the arm's five C's:
the test images each C misacts on, reported and not ruled).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from default_record import print_arms, two_arms, write_verdict
from explore_record import rule

SOURCES = ("real", "mixed", "baseline")  # every one is ruled
GAIN = ("real", "mixed")  # the episodes the tuning seeds saved must be saved here too
FRESH_RULED = ("real", "baseline")  # input-noise-fresh-prereg.md: mixed is reported only


def fresh(out: Path, draws: dict[str, str]) -> None:
    """input-noise-fresh-prereg.md's record and rule."""
    record, passed, gain = {"draws": {}}, [], {s: [] for s in FRESH_RULED}
    for draw, folder in draws.items():
        rows = record["draws"][draw] = {}
        for source in SOURCES:
            rows[source] = row = _arms(folder, source)
            print_arms(draw, source, row)
            if source in FRESH_RULED:
                row["rule"] = rule(row["old"], row["new"])
                passed.append(all(row["rule"].values()))
                gain[source].append(row["new"]["success_mean"] - row["old"]["success_mean"])
    record["success_gain_mean"] = {s: float(np.mean(v)) for s, v in gain.items()}
    g = record["success_gain_mean"]
    verdict = all(passed) and g["baseline"] > 0 and g["real"] >= -1e-9
    label = "input noise 0.5 becomes real's and the baseline's default"
    shown = [("success gain, mean over draws", g), (label, verdict)]
    write_verdict(out, record, "input_noise_for_real_and_baseline", verdict, shown)


def _arms(folder: str, source: str) -> dict:
    """Both arms of one source, with each arm's misacted test images where counted."""
    row = two_arms(Path(folder), source)
    for name in ("old", "new"):
        found = Path(folder) / f"{source}-{name}" / "misacted.jsonl"
        if found.exists():
            lines = found.read_text().splitlines()
            row[name]["misacted_test_images"] = [json.loads(x)["misacted"] for x in lines]
    return row


def main() -> None:
    args = sys.argv[1:]
    if args[0] == "--rule":
        if args[1] != "fresh":
            sys.exit(f"--rule must be fresh, got {args[1]!r}")
        fresh(Path(args[2]), dict(a.split("=", 1) for a in args[3:]))
        return
    out, draws = Path(args[0]), dict(a.split("=", 1) for a in args[1:])
    record, passed, saved = {"draws": {}}, [], {s: [] for s in GAIN}
    for draw, folder in draws.items():
        rows = record["draws"][draw] = {}
        for source in SOURCES:
            rows[source] = row = _arms(folder, source)
            row["rule"] = rule(row["old"], row["new"])
            passed.append(all(row["rule"].values()))
            print_arms(draw, source, row)
            if source in GAIN:
                old, new = row["old"], row["new"]
                saved[source].append(old["episodes_to_solve_mean"] - new["episodes_to_solve_mean"])
    record["episodes_saved_mean"] = {s: float(np.mean(v)) for s, v in saved.items()}
    verdict = all(passed) and all(v > 0 for v in record["episodes_saved_mean"].values())
    shown = [("episodes saved, mean over draws", record["episodes_saved_mean"])]
    shown.append(("input noise 0.5 becomes the default", verdict))
    write_verdict(out, record, "input_noise_becomes_default", verdict, shown)


if __name__ == "__main__":
    main()
