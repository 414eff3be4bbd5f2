"""scripts/arms_report.py: V seeds are the unit, arms are paired with the base on the same V
seed, and the committed record's summary is what its arms give."""

import json
import runpy
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
REPORT = runpy.run_path(str(ROOT / "scripts" / "arms_report.py"))  # its functions only
RECORD = ROOT / "data" / "metrics" / "variants" / "photo-pessimism-state.json"


def _table(rows: dict) -> dict:
    return {
        name: {v: {"per_seed": s, "mean": sum(s) / len(s)} for v, s in by_v.items()}
        for name, by_v in rows.items()
    }


def test_the_summary_pairs_each_arm_with_the_base_on_its_v_seeds():
    table = _table({"plain": {10: [0.8, 0.6], 11: [0.9, 0.9]},
                    "fix": {10: [0.9, 0.9], 11: [0.95, 0.95], 12: [1.0, 1.0]}})  # fmt: skip
    got = REPORT["summary"](table, "plain")
    assert got["plain"]["mean"] == pytest.approx(0.8) and got["plain"]["worst_c"] == 0.6
    assert "vs_plain" not in got["plain"]
    paired = got["fix"]["vs_plain"]
    assert paired["v_seeds"] == [10, 11] and paired["diffs"] == pytest.approx([0.2, 0.05])
    assert got["fix"]["v_means"] == pytest.approx([0.9, 0.95, 1.0])
    assert got["fix"]["std"] == pytest.approx(0.05) and got["fix"]["t95"][0] < 0.95


def test_an_arm_without_evaluations_is_refused(tmp_path):
    with pytest.raises(SystemExit, match="no evaluations match"):
        REPORT["per_v"]([["plain", "10", str(tmp_path / "eval-*.json")]])


@pytest.mark.skipif(not RECORD.exists(), reason="no committed record yet")
def test_the_committed_summary_is_what_its_arms_give():
    record = json.loads(RECORD.read_text())
    table = {n: {int(v): r for v, r in by_v.items()} for n, by_v in record["arms"].items()}
    assert REPORT["summary"](table, record["base"]) == record["summary"]
    for by_v in table.values():
        assert all(len(r["per_seed"]) == 5 for r in by_v.values())
