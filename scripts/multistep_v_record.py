"""The record of mixed-multistep-v-prereg.md: mixed and its matched baseline on the
draw's default V (old) against a `multistep` V (new), on two data draws, issue 14's
targets on the new arm, and the pre-registered rule.

    .venv/bin/python scripts/multistep_v_record.py OUT.json DRAW=RUN_DIR:V_METRICS ...

Each RUN_DIR is what `OLD_VAE=data/vae.h5 NEW_VAE=data/vae-multistep.h5 scripts/arms.sh
RUN_DIR "mixed baseline" ...` wrote; V_METRICS is the `multistep` V's train-vae metrics
(its probe and its own play: real episodes and steps before C's first).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from default_record import print_arms, two_arms, write_verdict

TARGET_EPISODES, TARGET_RATIO = 50, 0.33  # issue 14


def rule(old: dict, new: dict) -> dict:
    """The pre-registered clauses for mixed on one draw."""
    return {
        "episodes_lower": new["episodes_to_solve_mean"] < old["episodes_to_solve_mean"],
        "mean_within_0.2": new["success_mean"] >= old["success_mean"] - 0.002 - 1e-9,
        "worst_within_0.5": new["success_worst"] >= old["success_worst"] - 0.005 - 1e-9,
    }


def targets(mixed: dict, baseline: dict) -> dict:
    """Issue 14's targets for one arm, the baseline on the same V."""
    ratio = mixed["episodes_to_solve_mean"] / baseline["episodes_to_solve_mean"]
    return {
        "ratio_to_baseline": ratio,
        "episodes_within_50": mixed["episodes_to_solve_mean"] <= TARGET_EPISODES,
        "ratio_within_0.33": ratio <= TARGET_RATIO,
        "every_seed_100": all(s["success"] == 1.0 for s in mixed["per_seed"]),
    }


def main() -> None:
    out, record, passed, shown = Path(sys.argv[1]), {"draws": {}}, [], []
    for spec in sys.argv[2:]:
        draw, rest = spec.split("=", 1)
        folder, v_metrics = rest.rsplit(":", 1)
        v = json.loads(Path(v_metrics).read_text())
        d = record["draws"][draw] = {
            "multistep_v": {k: v[k] for k in ("probe_accuracy", "real_episodes", "real_steps")}
        }
        for source in ("mixed", "baseline"):
            d[source] = two_arms(Path(folder), source)
            print_arms(draw, source, d[source])
        d["mixed"]["rule"] = rule(d["mixed"]["old"], d["mixed"]["new"])
        passed.append(all(d["mixed"]["rule"].values()))
        for arm in ("old", "new"):
            d["mixed"][arm]["targets"] = t = targets(d["mixed"][arm], d["baseline"][arm])
            shown.append(
                (f"{draw} mixed ({arm}) / baseline ({arm})", round(t["ratio_to_baseline"], 3))
            )
        shown.append(
            (f"{draw} issue 14's targets on the multistep V", d["mixed"]["new"]["targets"])
        )
        shown.append((f"{draw} rule", d["mixed"]["rule"]))
    shown.append(("the multistep V is mixed's recipe", all(passed)))
    write_verdict(out, record, "multistep_v_is_mixed_recipe", all(passed), shown)


if __name__ == "__main__":
    main()
