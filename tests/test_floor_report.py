"""scripts/floor_report.py: floors are paired within a V seed, and the committed records'
summaries are what their arms give."""

import json
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
REPORT = runpy.run_path(str(ROOT / "scripts" / "floor_report.py"))  # its functions only
VARIANTS = ROOT / "data" / "metrics" / "variants"
RECORDS = [VARIANTS / "photo-floor.json", VARIANTS / "photo-floor-tuning.json"]


def _arm(seed: int, floor: float, mean: float) -> dict:
    return {"v_seed": seed, "epsilon_floor": floor, "dream_mean": mean}


def test_each_floor_is_compared_with_the_lowest_floor_of_the_same_v_seed():
    arms = [_arm(10, 0.0, 0.8), _arm(10, 0.1, 0.9), _arm(11, 0.1, 0.95), _arm(11, 0.0, 0.9)]
    arms.append(_arm(12, 0.1, 0.5))  # no floor-0 arm: unpaired, left out
    got = REPORT["paired"](arms)["floor 0.1"]
    assert got["v_seeds"] == 2 and got["diffs"] == pytest.approx([0.1, 0.05])
    assert got["mean"] == pytest.approx(0.075) and got["t95"][0] < 0.075 < got["t95"][1]


def test_pair_counts_count_every_state_action_pair_even_unseen():
    from wmhri.tasks import pickplace_task

    task = pickplace_task()

    class Tr(dict):
        pass

    tr = Tr(state=np.array([0, 0, 3]), action=np.array([1, 1, 2]))
    counts = REPORT["_pair_counts"](tr, task)
    assert len(counts) == task.n_states * 4 and counts[1] == 2 and counts[3 * 4 + 2] == 1
    assert counts.sum() == 3


@pytest.mark.parametrize("path", RECORDS, ids=lambda p: p.name)
def test_the_committed_records_summaries_are_what_their_arms_give(path):
    if not path.exists():
        pytest.skip("no committed record yet")
    record = json.loads(path.read_text())
    assert REPORT["paired"](record["arms"]) == record["paired"]
    for arm in record["arms"]:
        assert arm["dream_mean"] == pytest.approx(np.mean(arm["dream_success"]))
        assert len(arm["dream_success"]) == len(arm["evaluations"]) == 5
