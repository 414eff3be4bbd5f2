"""scripts/multistep_v_record.py's rule and issue 14's targets, clause by clause."""

import runpy
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))  # the script imports its siblings, as when run
SCRIPT = runpy.run_path(str(ROOT / "scripts" / "multistep_v_record.py"))
rule, targets = SCRIPT["rule"], SCRIPT["targets"]


def _arm(success, episodes):
    return {"per_seed": [{"success": s} for s in success],
            "success_mean": sum(success) / len(success), "success_worst": min(success),
            "episodes_to_solve_mean": episodes}  # fmt: skip


def test_the_rule_needs_fewer_episodes_and_success_within_its_margins():
    old = _arm([1.0, 1.0, 0.995, 1.0, 1.0], 80.8)
    assert all(rule(old, _arm([1.0, 1.0, 0.99, 1.0, 1.0], 60.0)).values())  # worst -0.5
    assert not rule(old, _arm([1.0] * 5, 80.8))["episodes_lower"]  # a tie is not lower
    worse = rule(old, _arm([1.0, 1.0, 0.989, 1.0, 1.0], 60.0))
    assert not worse["worst_within_0.5"] and worse["mean_within_0.2"]
    assert not rule(old, _arm([0.996] * 5, 60.0))["mean_within_0.2"]  # 0.3 below 99.9


def test_targets_compare_mixed_with_the_baseline_on_the_same_v():
    got = targets(_arm([1.0] * 5, 50.0), _arm([0.99] * 5, 152.0))  # 0.329
    assert got["episodes_within_50"] and got["ratio_within_0.33"] and got["every_seed_100"]
    got = targets(_arm([1.0, 0.999, 1.0, 1.0, 1.0], 50.2), _arm([1.0] * 5, 150.0))
    assert not got["episodes_within_50"] and not got["every_seed_100"]
    assert not got["ratio_within_0.33"] and round(got["ratio_to_baseline"], 3) == 0.335
