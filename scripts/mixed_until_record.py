"""The record of mixed-until-avoid-prereg.md: mixed imagining until 0.6 of the episodes (the
default) against imagining to the end, both exploring with `avoid`, on two data draws, and
the pre-registered rule.

    .venv/bin/python scripts/mixed_until_record.py OUT.json DRAW=RUN_DIR ...

Each RUN_DIR is what `scripts/mixed_until_arms.sh RUN_DIR` wrote.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from default_record import print_arms, two_arms


def rule(old: dict, new: dict) -> dict:
    """The pre-registered clauses on one draw."""
    return {
        "mean_no_lower": new["success_mean"] >= old["success_mean"] - 1e-9,
        "worst_no_lower": new["success_worst"] >= old["success_worst"] - 1e-9,
        "episodes_within_10": new["episodes_to_solve_mean"] <= old["episodes_to_solve_mean"] + 10,
    }


def main() -> None:
    out, draws = Path(sys.argv[1]), dict(a.split("=", 1) for a in sys.argv[2:])
    record, passed, every = {"draws": {}}, [], []
    for draw, folder in draws.items():
        row = two_arms(Path(folder), "mixed")
        row["rule"] = rule(row["old"], row["new"])
        passed.append(all(row["rule"].values()))
        every.append(row["new"]["success_worst"] >= 1.0)
        print_arms(draw, "mixed", row)
        record["draws"][draw] = row
    record["imagine_to_the_end_becomes_default"] = all(passed)
    record["to_the_end_100_every_seed_on_every_draw"] = all(every)
    out.write_text(json.dumps(record, indent=2) + "\n")
    print("imagining to the end becomes the default:", all(passed))
    print("issue 14's 100% every seed (to the end), every draw:", all(every))


if __name__ == "__main__":
    main()
