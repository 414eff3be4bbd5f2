"""scripts/pessimism_report.py: arms are paired with the plain dream on the same M, flagged
and unflagged Ms apart, and the committed record is what its rows give."""

import json
import runpy
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
REPORT = runpy.run_path(str(ROOT / "scripts" / "pessimism_report.py"))  # its functions only
RECORD = ROOT / "data" / "metrics" / "variants" / "photo-pessimism-tuning.json"


def _row(flagged: bool, **means: float) -> dict:
    return {"flagged": flagged, "arms": {a: {"mean": m} for a, m in means.items()}}


def test_arms_are_paired_with_plain_on_the_same_m_and_flags_kept_apart():
    rows = [_row(True, plain=0.7, pessimism=0.9, floor=0.8), _row(True, plain=0.9, floor=0.95)]
    rows.append(_row(False, plain=0.9, pessimism=0.6))
    flagged, unflagged = REPORT["paired"](rows, True), REPORT["paired"](rows, False)
    assert flagged["pessimism"]["diffs"] == pytest.approx([0.2])
    assert flagged["floor"]["diffs"] == pytest.approx([0.1, 0.05])
    assert unflagged == {
        "pessimism": {"ms": 1, "diffs": [pytest.approx(-0.3)], "mean": pytest.approx(-0.3)}
    }


def test_an_m_is_flagged_below_the_default_min_margin(tmp_path):
    import inspect

    from stages.train_mdn import command

    default = inspect.signature(command).parameters["min_margin"].default
    assert REPORT["FLAG"] == default
    m = tmp_path / "r0-c1"
    (m / "plain").mkdir(parents=True)
    policy = {"margin": default - 0.01, "margin_state": "s", "margin_action": "a"}
    (m / "mdn.json").write_text(
        json.dumps({"model_policy": policy, "reward_any_action": {"mean": 0.9}})
    )
    (m / "plain" / "eval-10.json").write_text(json.dumps({"success_rate": 0.5}))
    row = REPORT["m_row"](m)
    assert row["flagged"] and row["arms"] == {"plain": {"per_seed": [0.5], "mean": 0.5}}


@pytest.mark.skipif(not RECORD.exists(), reason="no committed record yet")
def test_the_committed_record_is_what_its_rows_give():
    record = json.loads(RECORD.read_text())
    assert REPORT["paired"](record["ms"], True) == record["flagged"]
    assert REPORT["paired"](record["ms"], False) == record["unflagged"]
    for row in record["ms"]:
        assert row["flagged"] == (row["margin"] < REPORT["FLAG"])
        for arm in row["arms"].values():
            assert arm["mean"] == pytest.approx(np.mean(arm["per_seed"]))


def test_untried_check_counts_each_rule_on_the_inputs_given():
    import sys

    import torch

    sys.path.insert(0, str(ROOT / "scripts"))
    check = runpy.run_path(str(ROOT / "scripts" / "untried_check.py"))
    known, acts = torch.zeros(3, 2), torch.tensor([0, 0, 1])
    z = torch.tensor([[0.1, 0.0], [5.0, 5.0]])  # near the known inputs, and far from them
    assert check["fractions"](known, acts, z, 0) == {"pair": 0.5, "state": 0.0}
    assert check["fractions"](known, acts, z, 2) == {"pair": 1.0, "state": 0.5}
