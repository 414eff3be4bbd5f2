"""`wmhri iterate`: rounds of train-mdn -> dream C -> recollect, each a command of its own."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from wmhri import artefacts

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def tiny_params(tmp_path) -> Path:
    """params.yaml with an M small enough for a test (the rounds read M's settings here)."""
    p = yaml.safe_load((ROOT / "params.yaml").read_text())
    p["mdn"] |= {"components": 4, "hidden": 16, "epochs": 2}
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(p))
    return path


def _iterate(cli, chain, params: Path, out: Path, *extra):
    return cli("iterate", "--params", params, "--transitions", chain["transitions"],
               "--images", chain["images"], "--vae", chain["vae"], "--out", out,
               "--episodes", "6", "--imagined-episodes", "8", "--epsilon-decay", "4",
               *extra)  # fmt: skip


def test_each_round_learns_from_all_transitions_so_far(cli, chain, tiny_params, tmp_path):
    out = tmp_path / "it"
    result = _iterate(cli, chain, tiny_params, out, "--rounds", "2",
                      "--first-imagined-episodes", "12", "--first-epsilon-decay", "6")  # fmt: skip
    assert result.exit_code == 0, result.output
    # round 1's C (M from the first collector alone) has its own budget, the later ones theirs
    budgets = [json.loads((out / f"dream-{k}.json").read_text())["episodes"] for k in (0, 1)]
    assert budgets == [12, 8]
    decays = [artefacts.read(out / f"dream-{k}.h5", "controller").params["epsilon_decay"]
              for k in (0, 1)]  # fmt: skip
    assert decays == [6, 4]
    first = artefacts.read(chain["transitions"], "transitions")
    one = artefacts.read(out / "transitions-1.h5", "transitions")
    last = artefacts.read(out / "transitions.h5", "transitions")
    n, n1 = len(first["action"]), len(one["action"])
    assert (one["action"][:n] == first["action"]).all() and n1 > n  # the earlier ones first
    assert (last["action"][:n1] == one["action"]).all() and len(last["action"]) > n1
    assert last["episode"].max() == first["episode"].max() + 12  # 6 new episodes a round
    # round 2's M learnt from round 1's transitions, and its C from that M
    m1 = artefacts.read(out / "mdn-1.h5", "mdn")
    paths = {i["role"]: Path(i["path"]).name for i in m1.inputs}
    assert paths["transitions"] == "transitions-1.h5"
    c1 = artefacts.read(out / "dream-1.h5", "controller")
    assert {Path(i["path"]).name for i in c1.inputs if i["role"] == "mdn"} == {"mdn-1.h5"}
    rounds = json.loads((out / "iterate.json").read_text())["rounds"]
    assert [r["round"] for r in rounds] == [1, 2]
    assert [r["real_steps"] for r in rounds] == [n1, len(last["action"])]


def test_bad_input_writes_nothing(cli, chain, tiny_params, tmp_path):
    out = tmp_path / "it"
    zero = _iterate(cli, chain, tiny_params, out, "--rounds", "0")
    assert zero.exit_code == 2 and "--rounds must be >= 1" in zero.output
    budget = _iterate(cli, chain, tiny_params, out, "--first-imagined-episodes", "0")
    assert budget.exit_code == 2 and "--first-imagined-episodes must be >= 1" in budget.output
    missing = cli("iterate", "--params", tiny_params, "--transitions", tmp_path / "none.h5",
                  "--images", chain["images"], "--vae", chain["vae"], "--out", out)  # fmt: skip
    assert missing.exit_code == 1 and "none.h5: no such file" in missing.stderr
    assert "Traceback" not in missing.output
    assert not out.exists()
    before = sorted(p.name for p in chain["dir"].iterdir())
    home = _iterate(cli, chain, tiny_params, chain["dir"], "--rounds", "2")  # collect's folder
    assert home.exit_code == 2 and "holds --transitions" in home.stderr
    assert sorted(p.name for p in chain["dir"].iterdir()) == before


def test_a_failing_round_is_one_line_naming_its_command(cli, chain, tiny_params, tmp_path):
    """A V other than the one the transitions were encoded with: train-mdn, run by the first
    round in its own process, refuses it, and iterate says which command failed and why."""
    other = tmp_path / "other-vae.h5"
    made = cli("train-vae", "--images", chain["images"], "--epochs", "1", "--seed", "9",
               "--out", other, "--metrics", tmp_path / "v.json", "--plots", tmp_path)  # fmt: skip
    assert made.exit_code == 0, made.output
    result = cli("iterate", "--params", tiny_params, "--transitions", chain["transitions"],
                 "--images", chain["images"], "--vae", other, "--out", tmp_path / "it",
                 "--rounds", "1")  # fmt: skip
    assert result.exit_code == 1
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("error: iterate: wmhri train-mdn failed:") and "collect" in last
    assert not (tmp_path / "it" / "mdn-0.h5").exists()


def test_optimism_reaches_each_rounds_dream_c_with_the_data_its_m_learnt_from(
    cli, chain, tiny_params, tmp_path
):
    """--optimism: every round's dream C is trained with it, its tried pairs read from the
    transitions that round's M learnt from (collect's, then the last round's)."""
    out = tmp_path / "it"
    bad = _iterate(cli, chain, tiny_params, out, "--optimism", "-5")  # no better than -5
    assert bad.exit_code == 2 and "--optimism" in bad.stderr and not out.exists()
    result = _iterate(cli, chain, tiny_params, out, "--rounds", "2", "--optimism", "2",
                      "--first-imagined-episodes", "8")  # fmt: skip
    assert result.exit_code == 0, result.output
    for k, data in ((0, chain["transitions"]), (1, out / "transitions-1.h5")):
        c = artefacts.read(out / f"dream-{k}.h5", "controller")
        m = artefacts.read(out / f"mdn-{k}.h5", "mdn")
        assert c.params["optimism"] == 2.0
        known = {i["role"]: i for i in c.inputs}["transitions"]
        learnt = {i["role"]: i for i in m.inputs}["transitions"]
        assert known["sha256"] == learnt["sha256"] == artefacts.sha256(data)


def test_every_mdn_setting_reaches_each_rounds_train_mdn():
    """iterate builds each round's train-mdn from the params file's mdn section: a key left
    out of MDN_OPTIONS would be ignored there (mdn.resample once was)."""
    from stages.iterate import MDN_OPTIONS
    from wmhri.params import SCHEMA

    # min_any_action, min_margin: health-check thresholds; transitions: iterate passes its own
    assert set(MDN_OPTIONS) == set(SCHEMA["mdn"]) - {"min_any_action", "min_margin", "transitions"}
    # and DVC reruns the rounds when one of them changes
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    assert {f"mdn.{k}" for k in MDN_OPTIONS} <= set(stages["iterate"]["do"]["params"])
