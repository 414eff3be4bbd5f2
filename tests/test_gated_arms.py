"""scripts/gated_arms.py: the committed gated-arms summary is what it computes from its runs."""

import json
import runpy
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
ARMS = runpy.run_path(str(ROOT / "scripts" / "gated_arms.py"))  # its functions, not __main__
VARIANTS = ROOT / "data" / "metrics" / "variants"
COMMITTED = VARIANTS / "pickplace-gated-dropout-expected.json"
# the capped-refit arms (README "A refit that does not grow with the data")
REFIT = {"pickplace-gated-refit.json": "G-cap8", "pickplace-gated-refit16.json": "G-cap16"}


def _record(summary: dict, name: str) -> dict:
    """The `gated_mixed.py --out` record an arm of the summary was made from."""
    arm = summary["arms"][name]
    keys = ("seeds", "omp_num_threads")
    return {k: summary[k] for k in keys} | {
        "commit": summary["code"],
        "settings": arm["settings"],
        "runs": arm["runs"],
    }


def test_the_committed_summary_is_what_its_runs_give():
    """The README's G / GE figures (means, intervals, worst seeds, the paired difference)
    recomputed from the per-seed runs stored beside them."""
    committed = json.loads(COMMITTED.read_text())
    again = ARMS["summary"](_record(committed, "G"), _record(committed, "GE"), ("G", "GE"))
    for name in ("G", "GE"):
        for key in ("per_seed", "seeds_at_100", "episodes_to_solve_per_seed"):
            assert again["arms"][name][key] == committed["arms"][name][key], (name, key)
        for key in ("mean", "worst"):
            assert again["arms"][name][key] == pytest.approx(committed["arms"][name][key], 1e-6)
        assert again["arms"][name]["std"] == pytest.approx(committed["arms"][name]["std"], 1e-3)
        assert again["arms"][name]["t95"] == pytest.approx(committed["arms"][name]["t95"], 1e-4)
    paired = again["paired_GE_minus_G"]
    assert paired["per_seed"] == committed["paired_GE_minus_G"]["per_seed"]
    assert paired["t95"] == pytest.approx(committed["paired_GE_minus_G"]["t95"], abs=1e-5)
    row = ARMS["table_row"]("GE", again["arms"]["GE"])
    assert row.startswith("| GE | 100, 100, 99.7, 100, 100 | 99.94% |")


@pytest.mark.parametrize("name", sorted(REFIT))
def test_the_capped_refit_summaries_and_their_rules_are_what_their_runs_give(name):
    committed = json.loads((VARIANTS / name).read_text())
    cap = REFIT[name]
    again = ARMS["summary"](_record(committed, "G"), _record(committed, cap), ("G", cap))
    for arm in ("G", cap):
        assert again["arms"][arm]["per_seed"] == committed["arms"][arm]["per_seed"]
        assert again["arms"][arm]["mean"] == pytest.approx(committed["arms"][arm]["mean"], 1e-6)
    g, c = again["arms"]["G"], again["arms"][cap]
    rules = committed["rules"]  # the pre-registered rules 1 and 2
    assert rules["success_no_worse"] == {
        "mean_ok": c["mean"] >= g["mean"] - 0.01,
        "worst_ok": c["worst"] >= g["worst"] - 0.01,
    }
    rounds = committed["speed"]["rounds_in_order_run"]
    ratios = sorted(r["gated"] / r["old-default"] for r in rounds)
    median = (ratios[1] + ratios[2]) / 2  # four rounds
    assert committed["speed"]["median_gated_over_reference"] == pytest.approx(median, abs=1e-3)
    assert rules["speed_met"] == (median <= 1.5)


@pytest.mark.parametrize("key", ["commit", "omp_num_threads", "seeds"])
def test_records_from_other_commits_threads_or_seeds_are_refused(key):
    committed = json.loads(COMMITTED.read_text())
    a, b = _record(committed, "G"), _record(committed, "GE")
    with pytest.raises(SystemExit, match=key):
        ARMS["summary"](a, b | {key: "other"}, ("G", "GE"))


def test_runs_in_another_seed_order_are_refused():
    committed = json.loads(COMMITTED.read_text())
    a, b = _record(committed, "G"), _record(committed, "GE")
    b["runs"] = b["runs"][::-1]
    with pytest.raises(SystemExit, match="same seeds"):
        ARMS["summary"](a, b, ("G", "GE"))


def test_a_seed_short_of_100_is_not_shown_as_100():
    row = ARMS["table_row"](
        "X",
        {
            "per_seed": [1.0, 0.9996],
            "mean": 0.9998,
            "t95": [0.99, 1.0],
            "worst": 0.9996,
            "episodes_to_solve_per_seed": [10, None],
        },
    )
    assert row.startswith("| X | 100, 99.96 |") and row.endswith("| 10, never |")


def test_the_pooled_ten_seed_comparison_is_what_the_stored_runs_give():
    """README: over seeds 10-19, G-cap16 against G, paired (both files' G, the cap's
    pre-registered arm and its exploratory rerun on seeds 10-14)."""
    first = json.loads((VARIANTS / "pickplace-gated-refit.json").read_text())
    second = json.loads((VARIANTS / "pickplace-gated-refit16.json").read_text())
    g = first["arms"]["G"]["per_seed"] + second["arms"]["G"]["per_seed"]
    cap = second["exploratory_seeds_10_14"]["per_seed"] + second["arms"]["G-cap16"]["per_seed"]
    seeds = [r["seed"] for r in second["exploratory_seeds_10_14"]["record"]["runs"]]
    assert seeds == first["seeds"] == list(range(10, 15))
    assert second["seeds"] == list(range(15, 20))
    pooled = second["pooled_10_seeds"]
    diff = np.array(cap) - np.array(g)
    assert pooled["G_mean"] == pytest.approx(np.mean(g), abs=1e-4)
    assert pooled["G_cap16_mean"] == pytest.approx(np.mean(cap), abs=1e-4)
    assert pooled["paired_mean"] == pytest.approx(diff.mean(), abs=1e-4)
    assert pooled["paired_t95"] == pytest.approx(list(ARMS["t_interval"](diff)), abs=1e-4)
    assert (pooled["G_seeds_at_100"], pooled["G_cap16_seeds_at_100"]) == (
        sum(s == 1.0 for s in g),
        sum(s == 1.0 for s in cap),
    )
