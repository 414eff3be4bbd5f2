"""The record of real-epsilon-avoid-prereg.md: real-trained C with epsilon over 200 episodes
against over 50, both exploring with `avoid`, on two data draws, and the pre-registered rule.

    .venv/bin/python scripts/real_epsilon_record.py OUT.json DRAW=RUN_DIR ...

Each RUN_DIR is what `scripts/real_epsilon_arms.sh RUN_DIR` wrote: `real-old/` (epsilon over
200) and `real-new/` (over 50) with train-controller's `real-N.json` and `eval-N.json` for
N = 10..14, and `times`.
"""

from __future__ import annotations

from default_record import ruled_draws, write_verdict


def rule(old: dict, new: dict) -> dict:
    """The pre-registered clauses on one draw."""
    return {
        "mean_within_0.2": new["success_mean"] >= old["success_mean"] - 0.002 - 1e-9,
        "worst_within_1": new["success_worst"] >= old["success_worst"] - 0.01 - 1e-9,
        "episodes_fewer": new["episodes_to_solve_mean"] < old["episodes_to_solve_mean"],
    }


def main() -> None:
    out, record, passed = ruled_draws("real", rule)
    for draw, row in record["draws"].items():
        steps = {a: [x["real_steps_to_solve"] for x in row[a]["per_seed"]] for a in ("old", "new")}
        print(f"{draw} real steps to solve: {steps}")
    label = "epsilon over 50 becomes real's default"
    write_verdict(
        out, record, "epsilon_decay_50_becomes_default", all(passed), [(label, all(passed))]
    )


if __name__ == "__main__":
    main()
