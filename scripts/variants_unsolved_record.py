"""The verdicts of variants-unsolved-prereg.md: each rnn variant's run at session 42's
defaults (real exploring with `unsolved`) against its session-39 record (`avoid`).

    .venv/bin/python scripts/variants_unsolved_record.py NAME=RESULTS_JSON ...

NAME is `pickplace-rnn` or `memory-rnn`; RESULTS_JSON is the run's `data/metrics/
results.json`, copied to `data/metrics/variants/NAME-s42.json`. Prints, per variant, whether
the draw repeated (collect, and every source but real, equal to the s39 record) and the
rule's clauses for real.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

VARIANTS = Path(__file__).parent.parent / "data/metrics/variants"
UNCHANGED = ("dream", "mixed", "baseline")  # sources whose settings did not change


def verdict(now: dict, was: dict) -> dict:
    """The draw check and the pre-registered clauses for real."""
    real, old = now["sources"]["real"], was["sources"]["real"]
    return {
        "draw_repeated": now["collect_real_steps"] == was["collect_real_steps"]
        and all(now["sources"][s] == was["sources"][s] for s in UNCHANGED),
        "real_now": [real["success_mean"], real["success_worst"], real["episodes_to_solve_mean"]],
        "real_s39": [old["success_mean"], old["success_worst"], old["episodes_to_solve_mean"]],
        "mean_within_0.2": real["success_mean"] >= old["success_mean"] - 0.002,
        "worst_within_1": real["success_worst"] >= old["success_worst"] - 0.01,
        "episodes_no_higher": real["episodes_to_solve_mean"] <= old["episodes_to_solve_mean"],
    }


def main() -> None:
    for arg in sys.argv[1:]:
        name, path = arg.split("=", 1)
        out = VARIANTS / f"{name}-s42.json"
        shutil.copyfile(path, out)
        v = verdict(
            json.loads(out.read_text()), json.loads((VARIANTS / f"{name}-s39.json").read_text())
        )
        holds = all(v[k] for k in ("mean_within_0.2", "worst_within_1", "episodes_no_higher"))
        print(name, json.dumps(v), "unsolved holds" if holds else "pin real at avoid")


if __name__ == "__main__":
    main()
