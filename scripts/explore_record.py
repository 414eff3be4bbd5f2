"""The record of explore-default-prereg.md: uniform against untried exploration for the
sources with real steps, on two data draws, and the pre-registered rule.

    .venv/bin/python scripts/explore_record.py OUT.json DRAW=RUN_DIR ...

Each RUN_DIR holds `SOURCE-ARM/` folders (SOURCE real, mixed or baseline; ARM old for
`--explore uniform`, new for `--explore untried`), each with train-controller's
`SOURCE-N.json` and `eval-N.json` (`wmhri evaluate --json` on the draw's test bank) for
N = 10..14, and `times` ("SOURCE-ARM SEED SECONDS" lines).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from default_record import print_arms, two_arms

SOURCES = ("real", "mixed", "baseline")
RULED = ("real", "mixed")  # the rule reads these; the baseline is reported either way


def rule(old: dict, new: dict) -> dict:
    """The pre-registered clauses for one source on one draw."""
    return {
        "mean_within_0.2": new["success_mean"] >= old["success_mean"] - 0.002 - 1e-9,
        "worst_within_1": new["success_worst"] >= old["success_worst"] - 0.01 - 1e-9,
        "episodes_within_10": new["episodes_to_solve_mean"] <= old["episodes_to_solve_mean"] + 10,
    }


def draw_rows(draw: str, folder: str, passed: list[bool]) -> dict:
    """One draw's sources, old against new, each ruled source's verdict appended to
    `passed`; printed as they come."""
    rows = {}
    for source in SOURCES:
        rows[source] = row = two_arms(Path(folder), source)
        if source in RULED:
            row["rule"] = rule(row["old"], row["new"])
            passed.append(all(row["rule"].values()))
        print_arms(draw, source, row)
    return rows


def main() -> None:
    out, draws = Path(sys.argv[1]), dict(a.split("=", 1) for a in sys.argv[2:])
    record, passed = {"draws": {}}, []
    for draw, folder in draws.items():
        record["draws"][draw] = draw_rows(draw, folder, passed)
    record["untried_becomes_default"] = all(passed)
    out.write_text(json.dumps(record, indent=2) + "\n")
    print("untried becomes the default:", all(passed))


if __name__ == "__main__":
    main()
