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


def ruled(draws: dict[str, str], sources: tuple[str, ...]) -> tuple[dict, list[bool]]:
    """Every draw's arms of every source, printed; the `sources` given each get the
    clauses of `rule`. Returns the record and each ruled row's verdict."""
    record, passed = {"draws": {}}, []
    for draw, folder in draws.items():
        rows = record["draws"][draw] = {}
        for source in SOURCES:
            rows[source] = row = _arms(folder, source)
            print_arms(draw, source, row)
            if source in sources:
                row["rule"] = rule(row["old"], row["new"])
                passed.append(all(row["rule"].values()))
    return record, passed


def _arms(folder: str, source: str) -> dict:
    """Both arms of one source, with each arm's misacted test images where counted."""
    row = two_arms(Path(folder), source)
    for name in ("old", "new"):
        found = Path(folder) / f"{source}-{name}" / "misacted.jsonl"
        if found.exists():
            lines = found.read_text().splitlines()
            row[name]["misacted_test_images"] = [json.loads(x)["misacted"] for x in lines]
    return row


def _mean_over_draws(record: dict, sources: tuple[str, ...], change) -> dict[str, float]:
    """{source: the mean over draws of change(old, new)}."""
    rows = record["draws"].values()
    return {s: float(np.mean([change(r[s]["old"], r[s]["new"]) for r in rows])) for s in sources}


def fresh(out: Path, draws: dict[str, str]) -> None:
    """input-noise-fresh-prereg.md's record and rule."""
    record, passed = ruled(draws, FRESH_RULED)
    g = record["success_gain_mean"] = _mean_over_draws(
        record, FRESH_RULED, lambda old, new: new["success_mean"] - old["success_mean"]
    )
    verdict = all(passed) and g["baseline"] > 0 and g["real"] >= -1e-9
    label = "input noise 0.5 becomes real's and the baseline's default"
    shown = [("success gain, mean over draws", g), (label, verdict)]
    write_verdict(out, record, "input_noise_for_real_and_baseline", verdict, shown)


def main() -> None:
    args = sys.argv[1:]
    if args[0] == "--rule":
        if args[1] != "fresh":
            sys.exit(f"--rule must be fresh, got {args[1]!r}")
        fresh(Path(args[2]), dict(a.split("=", 1) for a in args[3:]))
        return
    out, draws = Path(args[0]), dict(a.split("=", 1) for a in args[1:])
    record, passed = ruled(draws, SOURCES)
    saved = record["episodes_saved_mean"] = _mean_over_draws(
        record, GAIN, lambda old, new: old["episodes_to_solve_mean"] - new["episodes_to_solve_mean"]
    )
    verdict = all(passed) and all(v > 0 for v in saved.values())
    shown = [("episodes saved, mean over draws", saved)]
    shown.append(("input noise 0.5 becomes the default", verdict))
    write_verdict(out, record, "input_noise_becomes_default", verdict, shown)


if __name__ == "__main__":
    main()
