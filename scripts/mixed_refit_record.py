"""The record of mixed-refit-prereg.md: mixed with M's online refit uncapped against capped
at 32 minibatches, at the session-39 defaults, on two data draws, and the rule.

    .venv/bin/python scripts/mixed_refit_record.py OUT.json DRAW=RUN_DIR ...

Each RUN_DIR is what `scripts/mixed_refit_arms.sh RUN_DIR` wrote.
"""

from __future__ import annotations

from default_record import ruled_draws, write_verdict


def rule(old: dict, new: dict) -> dict:
    """The pre-registered clauses on one draw."""
    return {
        "mean_within_0.2": new["success_mean"] >= old["success_mean"] - 0.002 - 1e-9,
        "worst_within_1": new["success_worst"] >= old["success_worst"] - 0.01 - 1e-9,
        "episodes_within_5": new["episodes_to_solve_mean"] <= old["episodes_to_solve_mean"] + 5,
        "faster": new["seconds_mean"] < old["seconds_mean"],
    }


def main() -> None:
    out, record, passed = ruled_draws("mixed", rule)
    for draw, row in record["draws"].items():
        print(f"{draw} time new/old: {row['time_new_over_old']:.2f}")
    label = "a refit capped at 32 becomes the default"
    write_verdict(out, record, "refit_cap_32_becomes_default", all(passed), [(label, all(passed))])


if __name__ == "__main__":
    main()
