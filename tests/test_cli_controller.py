import json

import numpy as np
import pytest
from conftest import weights_differ

from wmhri import artefacts, checkpoints
from wmhri.controller import ControllerConfig, QNet, load_controller
from wmhri.sources import INPUT_NOISE_DEFAULT


def _evaluate(cli, c, controller, out, *extra):
    return cli(
        "evaluate",
        "--controller",
        controller,
        "--vae",
        c["vae"],
        "--images",
        c["images"],
        "--out",
        out,
        *extra,
    )


def _untrained_controller(path, cfg: ControllerConfig, inputs: dict):
    """A controller artefact with random weights and an empty learning curve."""
    curve = {
        "curve_return": np.zeros(1, np.float32),
        "curve_success": np.zeros(1, bool),
        "curve_real_steps": np.zeros(1, np.int64),
    }
    return checkpoints.save(path, "controller", QNet(cfg), curve, params={}, inputs=inputs)


@pytest.mark.parametrize("source", ["real", "dream", "mixed", "baseline"])
def test_each_source_writes_controller_curve_and_metrics(controllers, source):
    d = controllers["dir"]
    q, art = load_controller(controllers[source])
    assert art.attrs["source"] == source and q.cfg.obs_dim == 4
    n = len(art["curve_return"])
    assert n == art.params["episodes"]
    steps = art["curve_real_steps"]
    if source == "dream":
        assert (steps == 0).all() and art.attrs["summary"]["imagined_transitions"] > 0
    else:
        assert (np.diff(steps) >= 1).all()
    if source == "mixed":
        assert art.attrs["summary"]["imagined_transitions"] > 0
    metrics = json.loads((d / f"controller-{source}.json").read_text())
    assert 0 <= metrics["final_success_rate"] <= 1
    # a dream C's greedy success inside M, label-free; the others never learn in M alone
    assert (
        (0 <= metrics["imagined_success"] <= 1)
        if source == "dream"
        else ("imagined_success" not in metrics)
    )
    assert "restarts" not in metrics  # one C, no restarts
    csv = (d / "plots" / f"{source}-0.csv").read_text().splitlines()
    assert csv[0] == "episode,return,success,success_rate20,real_steps" and len(csv) == n + 1


def test_evaluate_json_and_min_success_gate(cli, controllers, tmp_path):
    out = tmp_path / "eval.json"
    r = _evaluate(
        cli, controllers, controllers["dream"], out, "--runs", "3", "--episodes", "20", "--json"
    )
    assert r.exit_code == 0, r.output
    result = json.loads(r.stdout)
    assert result == json.loads(out.read_text())
    assert len(result["per_run"]) == 3
    assert result["success_rate"] == pytest.approx(np.mean(result["per_run"]))
    # the same runs again: the measured rate passes a bar set at itself, and fails a bar
    # just above it (a gate that compared the wrong way round, or always passed, fails here)
    rate = result["success_rate"]
    gate = ("--runs", "3", "--episodes", "20", "--min-success")
    passed = _evaluate(cli, controllers, controllers["dream"], out, *gate, str(rate))
    assert passed.exit_code == 0, passed.output
    above = min(rate + 0.01, 1.0)
    failed = _evaluate(cli, controllers, controllers["dream"], out, *gate, str(above))
    assert failed.exit_code == (0 if above == rate else 1)
    assert (above == rate) or "below --min-success" in failed.stderr


def test_min_success_gate_fails_a_bad_controller(cli, controllers, tmp_path):
    bad = tmp_path / "bad.h5"
    _untrained_controller(bad, ControllerConfig(), {"vae": controllers["vae"]})
    r = _evaluate(
        cli,
        controllers,
        bad,
        tmp_path / "e.json",
        "--runs",
        "2",
        "--episodes",
        "10",
        "--min-success",
        "0.95",
    )
    assert r.exit_code == 1
    assert r.stderr.strip().splitlines()[-1].startswith("error: ")
    assert json.loads((tmp_path / "e.json").read_text())["success_rate"] < 0.95  # kept for CI


def test_dream_writes_decoded_rollouts(cli, controllers, tmp_path):
    out, png = tmp_path / "dreams.h5", tmp_path / "dreams.png"
    r = cli(
        "dream",
        "--controller",
        controllers["dream"],
        "--mdn",
        controllers["mdn"],
        "--vae",
        controllers["vae"],
        "--images",
        controllers["images"],
        "--rollouts",
        "3",
        "--steps",
        "4",
        "--out",
        out,
        "--plot",
        png,
    )
    assert r.exit_code == 0, r.output
    art = artefacts.read(out, "dreams")
    assert art["images"].shape == (3, 5, 64, 64, 3) and art["latents"].shape == (3, 5, 4)
    assert art["dones"][:, -1].all()
    assert png.stat().st_size > 0


def test_unknown_source_and_zero_runs(cli, controllers, tmp_path):
    r = cli("train-controller", "--source", "imagined", "--out", tmp_path / "c.h5")
    assert r.exit_code == 2 and "'--source': 'imagined' is not one of 'real'" in r.stderr
    r = _evaluate(cli, controllers, controllers["real"], tmp_path / "e.json", "--runs", "0")
    assert r.exit_code == 2 and r.stderr.startswith("error: --runs")
    assert not (tmp_path / "c.h5").exists() and not (tmp_path / "e.json").exists()


def test_controller_of_another_latent_size_is_refused(cli, controllers, tmp_path):
    other = tmp_path / "c12.h5"
    _untrained_controller(other, ControllerConfig(obs_dim=12), {})
    r = _evaluate(cli, controllers, other, tmp_path / "e.json")
    assert r.exit_code == 1 and "12-dimensional" in r.stderr


def test_mdn_from_another_vae_is_refused(cli, controllers, tmp_path):
    from wmhri.vision import VAE, VAEConfig

    other = tmp_path / "vae.h5"
    checkpoints.save(
        other,
        "vae",
        VAE(VAEConfig()),
        {"loss_curve": np.zeros((1, 3), np.float32)},
        params={},
        inputs={},
    )
    r = cli(
        "train-controller",
        "--source",
        "dream",
        "--vae",
        other,
        "--mdn",
        controllers["mdn"],
        "--images",
        controllers["images"],
        "--out",
        tmp_path / "c.h5",
    )
    assert r.exit_code == 1 and "provenance" in r.stderr and not (tmp_path / "c.h5").exists()


def test_train_model_is_for_the_real_source_only(cli, controllers, tmp_path):
    r = cli("train-controller", "--source", "dream", "--train-model", "--out", tmp_path / "c.h5")
    assert r.exit_code == 2 and "--train-model applies to --source real" in r.stderr


def test_train_model_writes_the_online_m_with_its_loss_curve(cli, controllers, tmp_path):
    """Real with --train-model stores the M it grew: 4 epochs after each of its episodes,
    on a curve that falls, and an artefact that the dream stage can load."""
    from wmhri.model import load_mdn

    out, model_out = tmp_path / "c.h5", tmp_path / "online.h5"
    r = cli(
        "train-controller",
        *("--source", "real", "--episodes", "6", "--train-model", "--model-out", model_out),
        *("--images", controllers["images"], "--vae", controllers["vae"], "--out", out),
        *("--metrics", tmp_path / "m.json", "--plots", tmp_path),
    )
    assert r.exit_code == 0, r.output
    model, art = load_mdn(model_out)
    curve = art["loss_curve"]
    assert curve.shape == (6 * 4, 3) and (curve[:, 0] == np.arange(1, 25)).all()
    assert np.isfinite(curve[:, 1]).all() and curve[-4:, 1].mean() < curve[:4, 1].mean()
    # the default cap (32 minibatches) is recorded; these few transitions never reach it
    assert art.params["online"] and art.params["refit_steps"] == 32 and model.cfg.latent == 4
    dream = cli(
        "dream",
        *("--mdn", model_out, "--vae", controllers["vae"], "--images", controllers["images"]),
        *("--random-actions", "--out", tmp_path / "d.h5", "--plot", tmp_path / "d.png"),
    )
    assert dream.exit_code == 0, dream.output


def test_model_refit_steps_caps_every_refit_of_the_online_m(cli, controllers, tmp_path):
    """--model-refit-steps 1 reaches the online M: each of the 6 refits is one minibatch (one
    row of the loss curve, in place of 4 epochs), and the artefact records the cap."""
    from wmhri.model import load_mdn

    model_out = tmp_path / "online.h5"
    r = cli(
        "train-controller",
        *("--source", "real", "--episodes", "6", "--train-model", "--model-out", model_out),
        *("--model-refit-steps", "1", "--images", controllers["images"]),
        *("--vae", controllers["vae"], "--out", tmp_path / "c.h5"),
        *("--metrics", tmp_path / "m.json", "--plots", tmp_path),
    )
    assert r.exit_code == 0, r.output
    _, art = load_mdn(model_out)
    assert art["loss_curve"].shape == (6, 3) and art.params["refit_steps"] == 1


def test_evaluate_plans_in_m_when_asked(cli, controllers, tmp_path):
    """--plan 2 acts by expectimax in M over C's values, and says so in its results."""
    out = tmp_path / "plan.json"
    r = _evaluate(
        cli, controllers, controllers["real"], out,
        *("--runs", "2", "--episodes", "10", "--plan", "2", "--plan-samples", "2"),
        *("--mdn", controllers["mdn"], "--json"),
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    result = json.loads(out.read_text())
    plan = {"depth": 2, "samples": 2, "reward": "class", "temperature": 1.0}
    assert result["plan"] == plan | {"mdn": str(controllers["mdn"])}
    assert len(result["per_run"]) == 2
    bad = _evaluate(cli, controllers, controllers["real"], tmp_path / "x.json", "--plan", "9")
    assert bad.exit_code == 2 and "--plan" in bad.stderr and not (tmp_path / "x.json").exists()


def test_evaluate_plans_on_m_s_expected_reward_when_asked(cli, controllers, tmp_path):
    """--plan-reward expected and --plan-temperature reach the planner and its record;
    --plan-source leaves other sources' C's to act alone; bad values are refused in one
    line, writing nothing."""
    out, mdn = tmp_path / "e.json", ("--mdn", controllers["mdn"])
    common = ("--runs", "1", "--episodes", "5", "--plan", "1", *mdn)
    r = _evaluate(
        cli, controllers, controllers["real"], out, *common, "--plan-reward", "expected",
        "--plan-temperature", "0.01",
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    plan = json.loads(out.read_text())["plan"]
    assert (plan["reward"], plan["temperature"]) == ("expected", 0.01)
    greedy, other = tmp_path / "g.json", tmp_path / "o.json"
    assert _evaluate(cli, controllers, controllers["real"], greedy, *common[:4]).exit_code == 0
    r = _evaluate(cli, controllers, controllers["real"], other, *common, "--plan-source", "dream")
    assert r.exit_code == 0, r.output  # a real C, planning for dream's only: C alone
    alone, skipped = (json.loads(p.read_text()) for p in (greedy, other))
    assert "plan" not in skipped and skipped["per_run"] == alone["per_run"]
    r = _evaluate(cli, controllers, controllers["real"], other, *common, "--plan-source", "real")
    assert r.exit_code == 0 and json.loads(other.read_text())["plan"]["depth"] == 1
    for opt, value in (
        ("--plan-reward", "mean"), ("--plan-temperature", "0"), ("--plan-source", "oracle"),
    ):  # fmt: skip
        bad = _evaluate(cli, controllers, controllers["real"], tmp_path / "y.json", opt, value)
        assert bad.exit_code == 2 and opt in bad.stderr and not (tmp_path / "y.json").exists()


def test_a_plan_too_big_for_memory_is_refused(cli, controllers, tmp_path):
    out = tmp_path / "x.json"
    r = _evaluate(cli, controllers, controllers["real"], out, "--plan", "4", "--plan-samples", "64")
    assert r.exit_code == 2 and "rows of M per decision" in r.stderr and not out.exists()


@pytest.mark.parametrize(
    "episodes, until, fix",
    [("8", "0.6", "give --episodes 9 or more"), ("5", "1.0", "give --episodes 6 or more"),
     ("20", "0", "give --imagine-until 1.0")],
)  # fmt: skip
def test_mixed_that_would_never_imagine_is_refused(
    cli, controllers, tmp_path, episodes, until, fix
):
    """M is first used after 5 warm-up episodes: 8 episodes imagining until 0.6 of them
    (4.8) would silently be real-only learning under the name mixed."""
    r = cli(
        "train-controller", "--source", "mixed", "--episodes", episodes, "--imagine-until",
        until, "--images", controllers["images"], "--vae", controllers["vae"],
        "--out", tmp_path / "c.h5",
    )  # fmt: skip
    assert r.exit_code == 2, r.output
    assert "would learn from real steps alone" in r.stderr and fix in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "c.h5").exists()


def test_dream_optimism_needs_the_transitions_m_learnt_from(cli, controllers, tmp_path):
    """Dream with --optimism reads the pairs M's data tried from --transitions (by default
    the file M records it learnt from); with transitions M did not learn from, a one-line
    error and nothing written; with them, the controller records them as an input."""
    c = controllers
    args = ["train-controller", "--source", "dream", "--episodes", "12", "--optimism", "1",
            "--vae", c["vae"], "--mdn", c["mdn"], "--images", c["images"],
            "--plots", tmp_path / "plots"]  # fmt: skip
    by_default = tmp_path / "default.h5"
    r = cli(*args, "--out", by_default, "--metrics", tmp_path / "default.json")
    assert r.exit_code == 0, r.output
    recorded = [i for i in artefacts.read(by_default, "controller").inputs
                if i["role"] == "transitions"]  # fmt: skip
    assert recorded and recorded[0]["sha256"] == artefacts.sha256(c["transitions"])
    out = tmp_path / "c.h5"
    r = cli(*args, "--transitions", tmp_path / "none.h5", "--out", out)
    assert r.exit_code == 1 and "none.h5" in r.stderr and "Traceback" not in r.output
    assert len(r.stderr.strip().splitlines()) == 1 and not out.exists()
    real = cli("train-controller", "--source", "real", "--transitions", c["transitions"],
               "--out", out)  # fmt: skip
    assert real.exit_code == 2 and "--transitions applies to --source dream" in real.stderr
    mixed = cli("train-controller", "--source", "mixed", "--transitions", c["transitions"],
                "--out", out)  # fmt: skip
    assert mixed.exit_code == 2 and "mixed with --arch rnn" in mixed.stderr  # mlp arch here
    other = tmp_path / "other.h5"
    made = cli("collect", "--images", c["images"], "--vae", c["vae"], "--episodes", "4",
               "--seed", "3", "--out", other)  # fmt: skip
    assert made.exit_code == 0, made.output
    r = cli(*args, "--transitions", other, "--out", out)
    assert r.exit_code == 1 and "provenance" in r.stderr and not out.exists()
    r = cli(*args, "--transitions", c["transitions"], "--optimism-where", "pair",
            "--out", out, "--metrics", tmp_path / "c.json")  # fmt: skip
    assert r.exit_code == 0, r.output
    art = artefacts.read(out, "controller")
    assert art.params["optimism"] == 1.0 and art.params["optimism_where"] == "pair"
    assert {i["role"] for i in art.inputs} >= {"mdn", "transitions"}
    state = tmp_path / "state.h5"  # the dream source's default rule
    r = cli(*args, "--transitions", c["transitions"],
            "--out", state, "--metrics", tmp_path / "s.json")  # fmt: skip
    assert r.exit_code == 0, r.output
    assert artefacts.read(state, "controller").params["optimism_where"] == "state"
    r = cli(*args, "--transitions", c["transitions"], "--optimism-where", "near",
            "--out", tmp_path / "bad.h5")  # fmt: skip
    assert (
        r.exit_code == 2 and "--optimism-where" in r.stderr and not (tmp_path / "bad.h5").exists()
    )


def _dream(cli, c, tmp_path, name, *extra):
    out = tmp_path / f"{name}.h5"
    r = cli("train-controller", "--source", "dream", "--episodes", "40", "--vae", c["vae"],
            "--mdn", c["mdn"], "--images", c["images"], "--out", out, "--metrics",
            tmp_path / f"{name}.json", "--plots", tmp_path / "plots", *extra)  # fmt: skip
    assert r.exit_code == 0, r.output
    return load_controller(out)[0], json.loads((tmp_path / f"{name}.json").read_text()), r


def test_restarts_train_each_c_as_its_own_seed_would(cli, controllers, tmp_path):
    """--restarts 3 trains the C's of seeds 4, 5 and 6 exactly as three separate runs of
    those seeds would (same training curves, same greedy success in M), records each, and
    writes the one kept. The tiny M never pays a handover in the dream, so all three score
    0 in M and the tie goes to the lowest seed (the choice itself, and each restart's
    seeding: tests/test_controller.py)."""
    alone = {s: _dream(cli, controllers, tmp_path, f"c{s}", "--seed", str(s)) for s in (4, 5, 6)}
    q, m, r = _dream(cli, controllers, tmp_path, "best", "--seed", "4", "--restarts", "3")
    tried = {row["seed"]: row for row in m["restarts"]}
    assert sorted(tried) == [4, 5, 6]
    for s, (_, one, _) in alone.items():
        assert tried[s]["imagined_success"] == one["imagined_success"] == 0.0
        assert tried[s]["final_success_rate"] == one["final_success_rate"]
    assert m["kept_seed"] == 4 and m["seed"] == 4
    assert m["final_success_rate"] == alone[4][1]["final_success_rate"]

    assert weights_differ(alone[4][0], alone[5][0])  # so matching one means something
    assert not weights_differ(q, alone[4][0])
    assert "dream seeds 4-6, kept seed 4, final success" in r.stderr
    assert "greedy success in M 0.0%" in r.stderr


def test_restarts_are_for_the_dream_source_and_at_least_one(cli, controllers, tmp_path):
    out = tmp_path / "c.h5"
    for args, message in (
        (("--source", "real", "--restarts", "2"), "--restarts applies to --source dream only"),
        (("--source", "dream", "--restarts", "0"), "--restarts must be >= 1"),
        (("--source", "dream", "--seed", "4294967295", "--restarts", "2"), "runs past the last"),
    ):
        r = cli("train-controller", *args, "--out", out)
        assert r.exit_code == 2 and message in r.stderr, r.output
        assert len(r.stderr.strip().splitlines()) == 1 and not out.exists()


def test_imagined_reward_expected_trains_another_c_and_is_recorded(cli, controllers, tmp_path):
    """--imagined-reward expected pays C M's expected reward: the same seed learns another C
    than on M's likeliest class, the artefact records which, and the dream's successes
    still count the class (the tiny M never pays a handover: 0 in M for both)."""
    q_class, m_class, _ = _dream(cli, controllers, tmp_path, "class", "--seed", "3")
    q_exp, m_exp, r = _dream(cli, controllers, tmp_path, "exp", "--seed", "3",
                             "--imagined-reward", "expected")  # fmt: skip
    assert artefacts.read(tmp_path / "exp.h5", "controller").params["imagined_reward"] == "expected"
    assert artefacts.read(tmp_path / "class.h5", "controller").params["imagined_reward"] == "class"
    assert weights_differ(q_class, q_exp)
    assert m_exp["imagined_success"] == m_class["imagined_success"] == 0.0
    assert m_exp["imagined_transitions"] > 0


def test_mixed_imagination_can_pay_the_expected_reward(cli, controllers, tmp_path):
    """--source mixed --imagined-reward expected: the online M's expected reward pays the
    imagined updates, so the same seed learns another C; the artefact records it."""
    qs = {}
    for kind in ("class", "expected"):
        out = tmp_path / f"{kind}.h5"
        r = cli("train-controller", "--source", "mixed", "--episodes", "8", "--images",
                controllers["images"], "--vae", controllers["vae"], "--imagined-per-real", "2",
                "--model-epochs", "1", "--imagine-until", "1.0", "--imagined-reward", kind,
                "--out", out, "--metrics", tmp_path / f"{kind}.json",
                "--plots", tmp_path)  # fmt: skip
        assert r.exit_code == 0, r.output
        assert artefacts.read(out, "controller").params["imagined_reward"] == kind
        qs[kind] = load_controller(out)[0]
    assert weights_differ(qs["class"], qs["expected"])


def test_imagined_reward_is_for_the_sources_that_imagine(cli, controllers, tmp_path):
    out = tmp_path / "c.h5"
    for args, message in (
        (("--source", "real", "--imagined-reward", "expected"), "--imagined-reward applies to"),
        (("--source", "baseline", "--imagined-reward", "expected"), "dream and mixed only"),
        (("--source", "dream", "--imagined-reward", "mean"), "'mean' is not one of"),
    ):
        r = cli("train-controller", *args, "--out", out)
        assert r.exit_code == 2 and message in r.stderr, r.output
        assert len(r.stderr.strip().splitlines()) == 1 and not out.exists()


def test_dream_optimism_without_transitions_names_what_is_missing():
    """No --transitions and M's recorded file gone (or none recorded): a usage error that
    says to give --transitions, naming the lost file."""
    from pathlib import Path
    from types import SimpleNamespace

    from stages._mdn import recorded_transitions
    from wmhri.errors import UsageError

    gone = SimpleNamespace(inputs=[{"role": "transitions", "path": "/nowhere/t.h5"}])
    with pytest.raises(UsageError, match=r"needs --transitions.*/nowhere/t.h5 is gone"):
        recorded_transitions(gone, Path("m.h5"))
    with pytest.raises(UsageError, match="needs --transitions"):
        recorded_transitions(SimpleNamespace(inputs=[]), Path("m.h5"))


def test_input_noise_is_recorded_reaches_c_and_is_refused_for_a_dream(cli, controllers, tmp_path):
    """train-controller records the input noise its C learnt with (the default when not
    given) and it changes what C learns; a dream, whose inputs are M's draws, refuses it in
    one line and writes nothing."""
    base = ("train-controller", "--source", "baseline", "--episodes", "60", "--images",
            controllers["images"], "--vae", controllers["vae"], "--plots", tmp_path)  # fmt: skip
    q = {}
    for name, extra in (("default", ()), ("noisy", ("--input-noise", "0.5"))):
        out = tmp_path / f"{name}.h5"
        r = cli(*base, *extra, "--out", out, "--metrics", tmp_path / f"{name}.json")
        assert r.exit_code == 0, r.output
        art = artefacts.read(out, "controller")
        assert art.params["input_noise"] == (INPUT_NOISE_DEFAULT if name == "default" else 0.5)
        q[name] = load_controller(out)[0]
    assert INPUT_NOISE_DEFAULT != 0.5 and weights_differ(q["default"], q["noisy"])
    out = tmp_path / "dream.h5"
    r = cli("train-controller", "--source", "dream", "--input-noise", "0.5", "--out", out)
    assert r.exit_code == 2 and "--input-noise applies to the sources with real steps" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not out.exists()


def test_explore_is_recorded_defaults_by_source_and_is_refused_for_a_dream(
    cli, controllers, tmp_path
):
    """train-controller records how its real steps explored: when not given, avoid for the
    baseline (and mixed) and unsolved for real; what --explore asked otherwise; a dream,
    whose exploration is free, refuses it in one line and writes nothing."""
    runs = (("baseline", (), "avoid"), ("baseline", ("--explore", "untried"), "untried"),
            ("real", (), "unsolved"))  # fmt: skip
    for i, (source, extra, want) in enumerate(runs):
        out = tmp_path / f"{i}.h5"
        r = cli("train-controller", "--source", source, "--episodes", "6", "--images",
                controllers["images"], "--vae", controllers["vae"], "--plots", tmp_path,
                *extra, "--out", out, "--metrics", tmp_path / f"{i}.json")  # fmt: skip
        assert r.exit_code == 0, r.output
        assert artefacts.read(out, "controller").params["explore"] == want
    out = tmp_path / "dream.h5"
    r = cli("train-controller", "--source", "dream", "--explore", "avoid", "--out", out)
    assert r.exit_code == 2 and "--explore applies to the sources with real steps" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not out.exists()
