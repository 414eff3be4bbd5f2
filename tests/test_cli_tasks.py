"""The task and the recurrent M through the CLI: a tiny `memory` chain with an rnn M, and
the clear refusals when artefacts of one task or arch meet a stage of another."""

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch
import yaml
from conftest import Cli, weights_differ

from wmhri import artefacts
from wmhri.controller import load_controller
from wmhri.model import load_mdn

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def memory_chain(tmp_path_factory) -> dict[str, Path]:
    """generate-images -> train-vae -> collect -> train-mdn --arch rnn -> C (dream, real and
    mixed), on `memory`."""
    d, run = tmp_path_factory.mktemp("memory"), Cli()
    p = {k: d / f"{k}.h5" for k in ("images", "test", "vae", "transitions", "mdn")}
    p |= {"dream": d / "dream.h5", "real": d / "real.h5", "mixed": d / "mixed.h5", "dir": d}
    quiet = ("--plots", d / "plots")
    steps = [
        ("generate-images", "--task", "memory", "--per-state", "4", "--out", p["images"],
         "--plot", d / "images.png"),
        ("generate-images", "--task", "memory", "--per-state", "3", "--seed", "9", "--role",
         "test", "--out", p["test"], "--plot", d / "test.png"),
        ("train-vae", "--images", p["images"], "--epochs", "2", "--out", p["vae"], "--metrics",
         d / "vae.json", *quiet),
        ("collect", "--task", "memory", "--images", p["images"], "--vae", p["vae"],
         "--episodes", "30", "--policy", "oracle-epsilon", "--out", p["transitions"]),
        ("train-mdn", "--arch", "rnn", "--rnn-state", "8", "--transitions", p["transitions"],
         "--vae", p["vae"], "--images", p["images"], "--components", "3", "--hidden", "16",
         "--epochs", "2", "--out", p["mdn"], "--metrics", d / "mdn.json", *quiet),
    ]  # fmt: skip
    for source, episodes in (("dream", "20"), ("real", "8"), ("mixed", "12")):
        steps.append(
            ("train-controller", "--task", "memory", "--arch", "rnn", "--source", source,
             "--episodes", episodes, "--images", p["images"], "--vae", p["vae"], "--mdn",
             p["mdn"], "--out", p[source], "--metrics", d / f"{source}.json", *quiet)
        )  # fmt: skip
    for args in steps:
        result = run(*args)
        assert result.exit_code == 0, (args[0], result.output)
    return p


def test_memory_bank_shows_the_resting_arm(memory_chain):
    art = artefacts.read(memory_chain["images"], "images")
    assert art.attrs["task"] == "memory" and art.params["task"] == "memory"
    assert list(art["state_names"])[-1] == "neutral-empty" and len(art["state_names"]) == 13


def test_rnn_m_and_controllers_record_task_arch_and_memory(memory_chain):
    mdn = artefacts.read(memory_chain["mdn"], "mdn")
    assert (mdn.attrs["task"], mdn.attrs["arch"]) == ("memory", "rnn")
    assert mdn.attrs["config"]["state"] == 8 and mdn.attrs["fidelity"] is None
    metrics = json.loads((memory_chain["dir"] / "mdn.json").read_text())
    assert "reward_accuracy_hidden" in metrics  # the resting-arm steps, scored apart
    for source in ("dream", "real", "mixed"):
        art = artefacts.read(memory_chain[source], "controller")
        assert art.attrs["task"] == "memory" and art.attrs["memory"] == 8
        assert art.attrs["config"]["obs_dim"] == 4 + 8  # C reads [z, h]
        assert any(i["role"] == "mdn" for i in art.inputs)
    mixed = json.loads((memory_chain["dir"] / "mixed.json").read_text())
    assert mixed["imagined_transitions"] > 0 and mixed["real_steps"] > 0  # imagined in M
    # its pessimism counts what M learnt from as tried: it records M's transitions
    art = artefacts.read(memory_chain["mixed"], "controller")
    tried = [i for i in art.inputs if i["role"] == "transitions"]
    assert tried and tried[0]["sha256"] == artefacts.sha256(memory_chain["transitions"])
    assert art.params["optimism"] == -4.9


def test_mixed_in_an_rnn_m_hands_the_pairs_m_learnt_from_to_its_pessimism(
    monkeypatch, memory_chain
):
    """learn() passes `known` on to mixed's imagination in a trained rnn M (else it would
    fall back to C's buffer unseen), and refuses pessimism there without it."""
    import wmhri.learn as learn
    from stages._shared import load_vae_and_bank
    from wmhri.errors import UsageError

    got = {}

    def capture(*args, **kwargs):
        got["known"] = args[-1]
        raise RuntimeError("captured")

    monkeypatch.setattr(learn, "train_in_env", capture)
    v, bank = load_vae_and_bank(memory_chain["vae"], memory_chain["images"], task="memory")
    model, art = load_mdn(memory_chain["mdn"])
    s = learn.Settings(source="mixed", episodes=20, optimism=-4.9).resolved()
    x = np.zeros((3, 4 + model.memory), np.float32)
    known = (x, np.array([0, 1, 2]))
    run = (s, v, bank, torch.Generator(), "cpu", model, art["initial_latents"])
    with pytest.raises(RuntimeError, match="captured"):
        learn.learn(*run, known=known)
    assert torch.equal(got["known"][0], torch.from_numpy(x))
    assert got["known"][1].tolist() == [0, 1, 2]
    with pytest.raises(UsageError, match="pairs M's data tried"):
        learn.learn(*run)


def test_mixed_with_an_rnn_m_refuses_what_needs_an_online_m(cli, memory_chain, tmp_path):
    out = tmp_path / "c.h5"
    base = ("train-controller", "--task", "memory", "--arch", "rnn", "--source", "mixed",
            "--episodes", "2", "--images", memory_chain["images"], "--vae", memory_chain["vae"],
            "--mdn", memory_chain["mdn"], "--out", out)  # fmt: skip
    # the gate's own check ("add --model-ensemble 5") must not speak first: that is refused too
    for extra in (("--model-ensemble", "3"), ("--act-plan", "1"), ("--gate-quantile", "0.9")):
        result = cli(*base, *extra)
        _refused(result, extra[0], "recurrent M", code=2)
        assert "add --model-ensemble" not in result.stderr
        assert not out.exists()


def test_a_params_file_must_name_m_as_mixeds_need_with_the_rnn_arch(cli, memory_chain, tmp_path):
    """Else DVC could run mixed before train-mdn: the params file is refused, by name."""
    p = yaml.safe_load((ROOT / "params.yaml").read_text())
    p["task"], p["mdn"]["arch"] = "memory", "rnn"
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(p))
    out = tmp_path / "c.h5"
    args = ("train-controller", "--params", params, "--source", "mixed", "--images",
            memory_chain["images"], "--vae", memory_chain["vae"], "--mdn", memory_chain["mdn"],
            "--out", out)  # fmt: skip
    result = cli(*args)
    _refused(result, "controller.sources.mixed.needs", code=2)
    assert not out.exists()


def test_evaluate_runs_a_controller_with_memory_through_its_m(cli, memory_chain, tmp_path):
    out = tmp_path / "eval.json"
    result = cli("evaluate", "--controller", memory_chain["dream"], "--vae",
                 memory_chain["vae"], "--images", memory_chain["test"], "--mdn",
                 memory_chain["mdn"], "--runs", "1", "--episodes", "5", "--out", out)  # fmt: skip
    assert result.exit_code == 0, result.output
    got = json.loads(out.read_text())
    assert got["runs"] == 1 and got["policy_accuracy"] is None  # no image alone says it


def test_dream_pictures_from_an_rnn_m(cli, memory_chain, tmp_path):
    out = tmp_path / "dreams.h5"
    result = cli("dream", "--controller", memory_chain["dream"], "--mdn", memory_chain["mdn"],
                 "--vae", memory_chain["vae"], "--images", memory_chain["images"], "--rollouts",
                 "2", "--steps", "3", "--out", out, "--plot", tmp_path / "d.png")  # fmt: skip
    assert result.exit_code == 0, result.output
    with h5py.File(out) as f:
        assert f["latents"].shape == (2, 4, 4)  # z only: h is not a picture


def _refused(result, *words: str, code: int = 1) -> None:
    assert result.exit_code == code, result.output
    line = result.stderr.strip()
    assert "\n" not in line and "Traceback" not in line, line
    for w in words:
        assert w in line, line


def test_a_bank_of_another_task_is_refused_naming_both(cli, memory_chain, tmp_path):
    out = tmp_path / "t.h5"
    result = cli("collect", "--task", "pickplace", "--images", memory_chain["images"], "--vae",
                 memory_chain["vae"], "--episodes", "2", "--out", out)  # fmt: skip
    _refused(result, "'memory'", "--task pickplace")
    assert not out.exists()


def test_unknown_task_is_a_usage_error(cli, tmp_path):
    result = cli("generate-images", "--task", "chess", "--out", tmp_path / "x.h5")
    assert result.exit_code == 2 and "chess" in result.output


def test_an_rnn_m_where_an_mlp_one_is_expected_is_refused(cli, memory_chain, tmp_path):
    base = ("--task", "memory", "--images", memory_chain["images"], "--vae",
            memory_chain["vae"], "--mdn", memory_chain["mdn"], "--episodes", "2")  # fmt: skip
    out = tmp_path / "c.h5"
    result = cli("train-controller", "--source", "dream", *base, "--out", out)
    _refused(result, "is an rnn M", "--arch rnn")
    assert not out.exists()


def test_planning_in_an_rnn_m_carries_h_and_needs_a_c_that_reads_it(cli, memory_chain, tmp_path):
    plan = ("--vae", memory_chain["vae"], "--images", memory_chain["test"], "--mdn",
            memory_chain["mdn"], "--plan", "1", "--plan-samples", "2", "--runs", "1",
            "--episodes", "3")  # fmt: skip
    out = tmp_path / "e.json"
    result = cli("evaluate", "--controller", memory_chain["dream"], *plan, "--out", out)
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text())["plan"]["depth"] == 1
    z_only = tmp_path / "z.h5"  # a C on z alone: the planner's leaves [z', h'] do not fit it
    result = cli("train-controller", "--task", "memory", "--source", "real", "--episodes", "2",
                 "--images", memory_chain["images"], "--vae", memory_chain["vae"], "--out",
                 z_only, "--metrics", tmp_path / "z.json", "--plots", tmp_path)  # fmt: skip
    assert result.exit_code == 0, result.output
    result = cli("evaluate", "--controller", z_only, *plan, "--out", tmp_path / "f.json")
    _refused(result, "--plan", "rnn M", "reads z alone", code=2)
    assert not (tmp_path / "f.json").exists()
    # planning for the dream source only: the z-only (real) C acts alone, as without --plan
    alone, skipped = tmp_path / "a.json", tmp_path / "s.json"
    result = cli("evaluate", "--controller", z_only, *plan[:6], *plan[10:], "--out", alone)
    assert result.exit_code == 0, result.output
    result = cli("evaluate", "--controller", z_only, *plan, "--plan-source", "dream",
                 "--out", skipped)  # fmt: skip
    assert result.exit_code == 0, result.output
    alone, skipped = (json.loads(p.read_text()) for p in (alone, skipped))
    assert "plan" not in skipped and skipped["per_run"] == alone["per_run"]
    result = cli("evaluate", "--controller", memory_chain["dream"], *plan, "--plan-source",
                 "dream", "--plan-reward", "expected", "--out", out)  # fmt: skip
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text())["plan"]["reward"] == "expected"  # dream's C plans


def test_a_controller_of_another_task_is_refused(cli, memory_chain, chain, tmp_path):
    """A pickplace bank shown to a memory C (both encoded by the memory V)."""
    result = cli("evaluate", "--controller", memory_chain["dream"], "--vae", memory_chain["vae"],
                 "--images", chain["images"], "--mdn", memory_chain["mdn"], "--runs", "1",
                 "--episodes", "2", "--out", tmp_path / "e.json")  # fmt: skip
    _refused(result, "'memory'", "not 'pickplace'")


def test_rnn_real_in_a_params_file_must_name_m_as_its_dependency(cli, memory_chain, tmp_path):
    import yaml

    root = Path(__file__).resolve().parents[1]
    params = yaml.safe_load((root / "params-smoke.yaml").read_text())
    params["task"], params["mdn"]["arch"] = "memory", "rnn"
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(params))
    result = cli("train-controller", "--params", tmp_path / "p.yaml", "--source", "real",
                 "--images", memory_chain["images"], "--vae", memory_chain["vae"], "--mdn",
                 memory_chain["mdn"], "--out", tmp_path / "c.h5")  # fmt: skip
    assert result.exit_code == 2 and "controller.sources.real.needs" in result.output


def test_inspect_shows_the_task_and_arch(cli, memory_chain):
    result = cli("inspect", memory_chain["mdn"])
    assert result.exit_code == 0, result.output
    rows = {line.split("│")[1].strip(): line.split("│")[2].strip()
            for line in result.stdout.splitlines() if line.count("│") >= 3}  # fmt: skip
    assert rows["task"] == "memory" and rows["arch"] == "rnn"


def test_recollect_appends_what_a_trained_c_saw(cli, memory_chain, tmp_path):
    """World Models' iterative procedure: the dream-trained C (with its M's h) acts, and its
    transitions follow the earlier ones, episodes numbered on, coverage summed."""
    out = tmp_path / "tr2.h5"
    args = ("recollect", "--controller", memory_chain["dream"], "--mdn", memory_chain["mdn"],
            "--transitions", memory_chain["transitions"], "--images", memory_chain["images"],
            "--vae", memory_chain["vae"], "--episodes", "5", "--epsilon", "0.5")  # fmt: skip
    result = cli(*args, "--out", out)
    assert result.exit_code == 0, result.output
    old = artefacts.read(memory_chain["transitions"], "transitions")
    new = artefacts.read(out, "transitions")
    n = len(old["action"])
    assert (new["action"][:n] == old["action"]).all() and len(new["action"]) > n
    assert new["episode"][n:].min() == old["episode"].max() + 1
    assert new["episode"].max() == old["episode"].max() + 5
    assert new["coverage"].sum() == len(new["action"])
    assert {i["role"] for i in new.inputs} >= {"controller", "appended", "vae"}
    totals = json.loads(out.with_suffix(".json").read_text())
    assert totals["episodes"] == 35 and totals["new_episodes"] == 5
    same = cli(*args, "--out", memory_chain["transitions"])
    assert same.exit_code == 2 and "--out must differ" in same.output


def test_an_rnn_ensemble_m_trains_a_dream_c_on_every_members_h(cli, memory_chain, tmp_path):
    """train-mdn --arch rnn --ensemble 2 writes the stacked ensemble; a dream C trained in
    it reads [z, h_1, h_2], evaluate and planning run it, and the single rnn M it was not
    trained with is refused."""
    d, m = memory_chain, tmp_path / "ens.h5"
    base = ("--vae", d["vae"], "--images", d["images"])
    result = cli("train-mdn", "--arch", "rnn", "--rnn-state", "8", "--ensemble", "2",
                 "--transitions", d["transitions"], *base, "--components", "3", "--hidden",
                 "16", "--epochs", "2", "--out", m, "--metrics", tmp_path / "m.json",
                 "--plots", tmp_path)  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "(rnn, ensemble of 2)" in " ".join(result.stderr.split())
    model, art = load_mdn(m)
    assert type(model).__name__ == "RecurrentEnsemble" and model.memory == 16
    assert art.attrs["config"]["members"] == 2 and art.params["ensemble"] == 2
    assert model.cfg.resample == "bootstrap" == art.params["resample"]
    c = tmp_path / "c.h5"
    result = cli("train-controller", "--task", "memory", "--arch", "rnn", "--source", "dream",
                 "--episodes", "20", *base, "--mdn", m, "--out", c, "--metrics",
                 tmp_path / "c.json", "--plots", tmp_path)  # fmt: skip
    assert result.exit_code == 0, result.output
    ctrl = artefacts.read(c, "controller")
    assert ctrl.attrs["memory"] == 16 and ctrl.attrs["config"]["obs_dim"] == 4 + 16
    ev = ("--vae", d["vae"], "--images", d["test"], "--runs", "1", "--episodes", "3")
    result = cli("evaluate", "--controller", c, "--mdn", m, *ev, "--plan", "1",
                 "--plan-samples", "2", "--out", tmp_path / "e.json")  # fmt: skip
    assert result.exit_code == 0, result.output
    result = cli("evaluate", "--controller", c, "--mdn", d["mdn"], *ev, "--out",
                 tmp_path / "f.json")  # fmt: skip
    _refused(result, "another mdn", "give --mdn the rnn M")
    assert not (tmp_path / "f.json").exists()


def test_an_rnn_m_refuses_dropout_members(cli, memory_chain, tmp_path):
    d = memory_chain
    result = cli("train-mdn", "--arch", "rnn", "--ensemble", "2", "--uncertainty", "dropout",
                 "--transitions", d["transitions"], "--vae", d["vae"], "--images", d["images"],
                 "--out", tmp_path / "x.h5")  # fmt: skip
    _refused(result, "--uncertainty dropout", "--arch mlp", code=2)
    assert not (tmp_path / "x.h5").exists()


def test_an_rnn_ensemble_on_all_the_data_is_recorded_and_a_bad_resample_refused(
    cli, memory_chain, tmp_path, monkeypatch
):
    """--resample none reaches the members' training columns, the artefact says so, and a
    value that is neither bootstrap nor none writes nothing."""
    import wmhri.learn_model

    seen, columns = [], wmhri.learn_model.ensemble_columns

    def spy(*args):
        seen.append(args[-1])
        return columns(*args)

    monkeypatch.setattr(wmhri.learn_model, "ensemble_columns", spy)
    d, m = memory_chain, tmp_path / "all.h5"
    args = ("train-mdn", "--arch", "rnn", "--rnn-state", "8", "--ensemble", "2",
            "--transitions", d["transitions"], "--vae", d["vae"], "--images", d["images"],
            "--components", "3", "--hidden", "16", "--epochs", "1", "--metrics",
            tmp_path / "m.json", "--plots", tmp_path)  # fmt: skip
    result = cli(*args, "--resample", "none", "--out", m)
    assert result.exit_code == 0, result.output
    assert "ensemble of 2, each on all the data" in " ".join(result.stderr.split())
    assert seen == ["none"]
    model, art = load_mdn(m)
    assert model.cfg.resample == "none" == art.params["resample"]
    result = cli(*args, "--resample", "sometimes", "--out", tmp_path / "x.h5")
    _refused(result, "--resample", code=2)
    assert not (tmp_path / "x.h5").exists()


def test_an_rnn_m_refit_on_all_episodes_is_recorded_and_its_report_kept(
    cli, memory_chain, tmp_path
):
    """--fit-on all writes the M fitted again on every episode (its epochs the held-out
    split's), says so, records it, and keeps the held-out fit's figures in mdn.json."""
    d = memory_chain
    args = ("train-mdn", "--arch", "rnn", "--rnn-state", "8", "--transitions",
            d["transitions"], "--vae", d["vae"], "--images", d["images"], "--components", "3",
            "--hidden", "16", "--epochs", "3", "--plots", tmp_path)  # fmt: skip
    runs = {}
    for fit_on in ("train", "all"):
        m, metrics = tmp_path / f"{fit_on}.h5", tmp_path / f"{fit_on}.json"
        result = cli(*args, "--fit-on", fit_on, "--out", m, "--metrics", metrics)
        assert result.exit_code == 0, result.output
        runs[fit_on] = (result, load_mdn(m), json.loads(metrics.read_text()))
    (said, (model, art), report), (_, (split, _), held) = runs["all"], runs["train"]
    episodes = len(np.unique(artefacts.read(d["transitions"], "transitions")["episode"]))
    assert report["refit"]["episodes"] == episodes and 1 <= report["refit"]["epochs"] <= 3
    assert f"refit on all {episodes} episodes" in " ".join(said.stderr.split())
    assert art.params["fit_on"] == "all" and held["refit"] is None
    assert report["nll_per_dim"] == held["nll_per_dim"]  # the split fit's, measured unseen
    assert not torch.equal(model.cell.weight_ih, split.cell.weight_ih)


def test_a_params_files_imagined_reward_reaches_a_dream_c_in_an_rnn_m(cli, memory_chain, tmp_path):
    """controller.imagined_reward from the params file: the rnn M's expected reward (read at
    [z, h]) pays the dream C, which then differs from the class-paid C of the same seed."""
    p = yaml.safe_load((ROOT / "params-smoke.yaml").read_text())
    p["task"], p["mdn"]["arch"] = "memory", "rnn"
    d, qs = memory_chain, {}
    for kind in ("class", "expected"):
        p["controller"]["imagined_reward"] = kind
        (tmp_path / f"{kind}.yaml").write_text(yaml.safe_dump(p))
        out = tmp_path / f"{kind}.h5"
        result = cli("train-controller", "--params", tmp_path / f"{kind}.yaml", "--source",
                     "dream", "--episodes", "20", "--images", d["images"], "--vae", d["vae"],
                     "--mdn", d["mdn"], "--out", out, "--metrics", tmp_path / f"{kind}.json",
                     "--plots", tmp_path)  # fmt: skip
        assert result.exit_code == 0, result.output
        assert artefacts.read(out, "controller").params["imagined_reward"] == kind
        qs[kind] = load_controller(out)[0]
    assert weights_differ(qs["class"], qs["expected"])


def test_evaluate_refuses_a_c_that_cannot_plan_before_evaluating_any(
    cli, memory_chain, tmp_path, monkeypatch
):
    """evaluate --params with --plan in an rnn M and plan_source all: the z-only baseline C
    cannot plan there, so the run is refused before any C is evaluated (no figures
    written); with plan_source dream the others act alone and all four are evaluated."""
    d = memory_chain
    z_only = tmp_path / "z.h5"
    result = cli("train-controller", "--task", "memory", "--source", "baseline", "--episodes",
                 "2", "--images", d["images"], "--vae", d["vae"], "--out", z_only, "--metrics",
                 tmp_path / "z.json", "--plots", tmp_path)  # fmt: skip
    assert result.exit_code == 0, result.output
    monkeypatch.chdir(tmp_path)
    (tmp_path / "data" / "controllers").mkdir(parents=True)
    for src, path in (("real", d["real"]), ("dream", d["dream"]), ("mixed", d["mixed"]),
                      ("baseline", z_only)):  # fmt: skip
        (tmp_path / "data" / "controllers" / f"{src}-10.h5").symlink_to(path)
    p = yaml.safe_load((ROOT / "params-smoke.yaml").read_text())
    p["task"], p["mdn"]["arch"], p["seeds"] = "memory", "rnn", [10]
    for src in ("real", "mixed"):
        p["controller"]["sources"][src]["needs"] = "data/mdn.h5"
    p["evaluate"] |= {"runs": 1, "episodes": 2, "plan": 1, "plan_samples": 2}
    args = ("evaluate", "--params", "p.yaml", "--vae", d["vae"], "--images", d["test"],
            "--mdn", d["mdn"])  # fmt: skip
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(p))
    result = cli(*args)
    _refused(result, "--plan", "baseline-10.h5 reads z alone", code=2)
    assert not [f for f in tmp_path.glob("data/metrics/**/*") if f.is_file()]
    p["evaluate"]["plan_source"] = "dream"
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(p))
    result = cli(*args)
    assert result.exit_code == 0, result.output
    figures = {f.stem: json.loads(f.read_text()) for f in tmp_path.glob("data/metrics/evaluate/*")}
    assert sorted(figures) == ["baseline-10", "dream-10", "mixed-10", "real-10"]
    assert [k for k, f in sorted(figures.items()) if "plan" in f] == ["dream-10"]


def test_evaluate_loads_no_m_to_plan_in_when_no_c_plans(cli, memory_chain, tmp_path, monkeypatch):
    """--plan with --plan-source naming another source: this C acts alone and M is never
    loaded as a planner (an unreadable --mdn does not matter to a z-only C)."""
    import stages.evaluate as ev

    def refuse(*args):
        raise AssertionError("M loaded to plan, but no C plans")

    monkeypatch.setattr(ev, "_planning_model", refuse)
    d, out = memory_chain, tmp_path / "e.json"
    result = cli("evaluate", "--controller", d["dream"], "--vae", d["vae"], "--images", d["test"],
                 "--mdn", d["mdn"], "--plan", "1", "--plan-source", "real", "--runs", "1",
                 "--episodes", "2", "--out", out)  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "plan" not in json.loads(out.read_text())
