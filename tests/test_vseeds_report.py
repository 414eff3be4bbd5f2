"""scripts/vseeds_report.py: the committed photo reporting record is what its runs give, and a
run that did not finish, or whose files predate it, is never read as a result."""

import json
import os
import runpy
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))  # the script imports its sibling _runs, as when run
REPORT = runpy.run_path(str(ROOT / "scripts" / "vseeds_report.py"))  # its functions only
COMMITTED = ROOT / "data" / "metrics" / "variants" / "photo-1000.json"


@pytest.mark.skipif(not COMMITTED.exists(), reason="no committed record yet")
def test_the_committed_summary_is_what_its_runs_give():
    record = json.loads(COMMITTED.read_text())
    sources = [k for k in record["summary"] if k in ("real", "dream", "mixed", "baseline")]
    again = REPORT["across"](record["runs"], sources)
    assert again == record["summary"]
    for run in record["runs"]:
        if run.get("unfinished"):
            continue
        for figures in run["sources"].values():  # each V's mean is its C seeds' mean
            assert figures["mean"] == pytest.approx(sum(figures["per_seed"]) / 5, abs=1e-5)


def _run(tmp_path: Path, status: str | None) -> Path:
    run = tmp_path / "run"
    run.mkdir()
    (run / "params.yaml").write_text(yaml.safe_dump({"seed": 10, "seeds": [10, 11]}))
    if status is not None:
        (run / "status").write_text(status)
    return run


@pytest.mark.parametrize("status", [None, "FAIL1\n", "evalfail real 10\nDONE\n"])
def test_a_run_that_did_not_finish_cleanly_is_reported_unfinished(tmp_path, status):
    row = REPORT["v_seed_run"](_run(tmp_path, status), ["real"])
    assert row["unfinished"] and row["v_seed"] == 10


def test_a_file_older_than_the_run_is_refused(tmp_path):
    run = _run(tmp_path, "DONE\n")
    (run / "old.json").write_text("{}")
    os.utime(run / "old.json", (1_000, 1_000))
    with pytest.raises(SystemExit, match="older than the run"):
        REPORT["_json"](run, "old.json", 2_000)
    assert REPORT["_json"](run, "old.json", 500) == {}


def test_the_summary_counts_v_seeds_not_controllers():
    """Three Vs with five Cs each: the interval is over the three V means."""
    runs = [
        {"v_seed": s, "vae": {"probe_accuracy": p}, "test_probe": p,
         "mdn_fidelity": {"tv_mean": 0.03, "tv_worst": 0.1},
         "sources": {"real": {"per_seed": [m] * 5, "mean": m, "episodes_to_solve_mean": 200.0}}}
        for s, p, m in ((10, 0.98, 0.90), (11, 0.99, 0.92), (12, 0.97, 0.94))
    ] + [{"v_seed": 13, "unfinished": True, "status": ""}]  # fmt: skip
    summary = REPORT["across"](runs, ["real"])
    assert summary["v_seeds"] == [10, 11, 12] and summary["unfinished"] == [13]
    assert summary["real"]["mean"] == pytest.approx(0.92)
    assert summary["real"]["std"] == pytest.approx(0.02)
    lo, hi = summary["real"]["t95"]  # t(2) = 4.303: 0.92 -+ 4.303 * 0.02 / sqrt(3)
    assert (lo, hi) == pytest.approx((0.92 - 0.04969, 0.92 + 0.04969), abs=1e-4)
    assert summary["real"]["controllers"] == 15 and summary["real"]["worst_controller"] == 0.90
