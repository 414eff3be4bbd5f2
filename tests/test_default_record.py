"""scripts/default_record.py applies the pre-registered rules clause by clause, and the
committed mixed record is what its rule says of its own figures."""

import json
import runpy
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))  # the script imports its sibling _runs, as when run
SCRIPT = runpy.run_path(str(ROOT / "scripts" / "default_record.py"))
decide = SCRIPT["decide"]


def _arm(success, episodes=100.0):
    rows = [{"success": s} for s in success]
    return {"per_seed": rows, "success_mean": sum(success) / len(success),
            "success_worst": min(success), "episodes_to_solve_mean": episodes}  # fmt: skip


def test_mixed_rule_needs_mean_worst_and_episodes():
    old = _arm([1.0, 0.9, 1.0, 1.0, 1.0], 100)
    assert decide("mixed", {"default": old, "pessimism-end": _arm([1.0] * 5, 110)})[
        "becomes_default"
    ]
    slower = decide("mixed", {"default": old, "pessimism-end": _arm([1.0] * 5, 110.5)})
    assert not slower["becomes_default"] and not slower["episodes_within_10"]
    low = _arm([0.95] * 5)
    worse_worst = _arm([1.0, 1.0, 1.0, 1.0, 0.94])  # a higher mean, a lower worst seed
    got = decide("mixed", {"default": low, "pessimism-end": worse_worst})
    assert got["mean_no_lower"] and not got["worst_no_lower"] and not got["becomes_default"]


def test_dream_rule_refuses_a_seed_more_than_a_point_below():
    plain = _arm([0.99, 0.99, 0.99, 0.99, 0.99])
    fine = _arm([1.0, 1.0, 1.0, 1.0, 0.98])  # exactly one point below on one seed
    assert decide("dream", {"plain": plain, "pessimism": fine})["becomes_default"]
    worse = _arm([1.0, 1.0, 1.0, 1.0, 0.979])
    assert not decide("dream", {"plain": plain, "pessimism": worse})["becomes_default"]


def test_the_committed_records_follow_their_rules():
    for kind in ("mixed", "dream"):
        name = f"pickplace-{kind}-default.json"
        record = json.loads((ROOT / "data" / "metrics" / "variants" / name).read_text())
        assert decide(kind, record["arms"]) == record["decision"]
        assert record["decision"]["becomes_default"]
