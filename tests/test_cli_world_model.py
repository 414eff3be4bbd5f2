import json

import cv2
import numpy as np
import pytest
import torch
from conftest import weights_differ

from wmhri import artefacts, checkpoints
from wmhri.model import load_mdn
from wmhri.vision import OBJECTIVES, VAE, VAEConfig, load_vae


def test_chain_writes_every_artefact(chain):
    d = chain["dir"]
    vae = json.loads((d / "vae.json").read_text())
    assert {"recon_mse", "kl", "probe_accuracy"} <= vae.keys()
    tr = artefacts.read(chain["transitions"], "transitions")
    assert tr["mu"].shape[1] == 4 and tr["coverage"].sum() == len(tr["action"])
    assert tr.inputs[1]["role"] == "vae"
    assert (tr["episode"][1:] >= tr["episode"][:-1]).all()
    assert not tr["terminated"][tr["truncated"]].any()
    m, art = load_mdn(chain["mdn"])
    assert m.cfg.components == 4 and art["centroids"].shape == (12, 4)
    metrics = json.loads((d / "mdn.json").read_text())
    assert 0 <= metrics["fidelity"]["tv_mean"] <= 1 and "worst_pair" in metrics["fidelity"]
    assert 0 <= metrics["reward_accuracy"] <= 1
    assert (d / "plots" / "vae_recon.png").stat().st_size > 0
    assert (d / "plots" / "mdn_loss.csv").read_text().startswith("epoch,train_loss,val_loss")


def test_collect_observations_are_the_latents_of_the_shown_images(chain):
    """next_mu of step t is mu of step t+1 within an episode: the same image, encoded once."""
    tr = artefacts.read(chain["transitions"], "transitions")
    same = tr["episode"][1:] == tr["episode"][:-1]
    assert np.array_equal(tr["next_mu"][:-1][same], tr["mu"][1:][same])
    assert np.array_equal(tr["next_state"][:-1][same], tr["state"][1:][same])


def test_latent_mismatch_is_refused(cli, chain, tmp_path):
    other = tmp_path / "vae3.h5"
    checkpoints.save(
        other,
        "vae",
        VAE(VAEConfig(latent=3)),
        {"loss_curve": np.zeros((1, 3), np.float32)},
        params={},
        inputs={},
    )
    out = tmp_path / "mdn.h5"
    r = cli(
        "train-mdn",
        "--transitions",
        chain["transitions"],
        "--vae",
        other,
        "--images",
        chain["images"],
        "--out",
        out,
    )
    assert r.exit_code == 1 and "4 dimensions" in r.stderr and "3" in r.stderr
    assert not out.exists()


def test_transitions_from_another_vae_are_refused(cli, chain, tmp_path):
    other = tmp_path / "vae.h5"
    checkpoints.save(
        other,
        "vae",
        VAE(VAEConfig(latent=4, size=64)),
        {"loss_curve": np.zeros((1, 3), np.float32)},
        params={},
        inputs={},
    )
    r = cli(
        "train-mdn",
        "--transitions",
        chain["transitions"],
        "--vae",
        other,
        "--images",
        chain["images"],
        "--out",
        tmp_path / "mdn.h5",
    )
    assert r.exit_code == 1 and "provenance" in r.stderr


def test_no_live_transitions_is_refused(cli, chain, tmp_path):
    tr = artefacts.read(chain["transitions"], "transitions")
    data = dict(tr.data)
    data["terminated"] = np.ones_like(data["terminated"])
    path = artefacts.write(tmp_path / "t.h5", "transitions", data, inputs=tr.inputs)
    r = cli(
        "train-mdn",
        "--transitions",
        path,
        "--vae",
        chain["vae"],
        "--images",
        chain["images"],
        "--out",
        tmp_path / "mdn.h5",
    )
    assert r.exit_code == 1 and "no non-terminal" in r.stderr


def test_images_of_another_size_are_refused(cli, chain, tmp_path):
    small = tmp_path / "small.h5"
    assert (
        cli(
            "generate-images",
            "--per-state",
            "2",
            "--size",
            "32",
            "--out",
            small,
            "--plot",
            tmp_path / "s.png",
        ).exit_code
        == 0
    )
    r = cli("collect", "--images", small, "--vae", chain["vae"], "--out", tmp_path / "t.h5")
    assert r.exit_code == 1 and "32x32" in r.stderr and not (tmp_path / "t.h5").exists()


def test_options_out_of_range(cli, chain, tmp_path):
    for args, needle in [
        (("train-mdn", "--components", "0"), "--components"),
        (("train-vae", "--latent", "-1"), "--latent"),
        (("train-vae", "--copies", "-1"), "--copies"),
        (("collect", "--episodes", "-1"), "--episodes"),
        (("train-mdn", "--dropout", "1.5"), "--dropout"),
        (("train-mdn", "--balance", "1.5"), "--balance"),
    ]:
        r = cli(*args, "--out", tmp_path / "x.h5")
        assert r.exit_code == 2 and r.stderr.startswith(f"error: {needle}"), r.stderr
        assert not (tmp_path / "x.h5").exists()


@pytest.mark.parametrize("uncertainty", ["ensemble", "dropout"])
def test_train_mdn_with_members_writes_their_calibration(cli, chain, tmp_path, uncertainty):
    """--ensemble 3 (bootstrap members or MC-dropout masks) writes an M that loads back as
    that kind, and mdn.json carries how well its disagreement ranks M's errors."""
    out, metrics = tmp_path / "m.h5", tmp_path / "m.json"
    r = cli(
        "train-mdn",
        *("--transitions", chain["transitions"], "--vae", chain["vae"]),
        *("--images", chain["images"], "--components", "4", "--hidden", "16"),
        *("--epochs", "2", "--ensemble", "3", "--uncertainty", uncertainty),
        *("--out", out, "--metrics", metrics, "--plots", tmp_path),
    )
    assert r.exit_code == 0, r.stderr
    assert f"(mlp, {uncertainty} of 3)" in " ".join(r.stderr.split())
    model, art = load_mdn(out)
    assert type(model).__name__ == {"ensemble": "EnsembleWorldModel"}.get(
        uncertainty, "DropoutWorldModel"
    )
    assert model.cfg.uncertainty == art.params["uncertainty"] == uncertainty
    report = json.loads(metrics.read_text())
    assert "spread_nll_spearman" in report and 0 <= report["reward_ece"] <= 1
    assert "spread_tv_spearman" in report["fidelity"]  # (NaN here: too few held-out rows)
    assert 0 <= report["reward_any_action"]["mean"] <= 1  # the members' mean probabilities


def test_train_mdn_scores_the_reward_head_on_every_action(chain):
    """mdn.json has the head's accuracy over every (state, action) pair of the held-out
    steps, the tried and the untried; mdn.h5 keeps each pair's figure."""
    report = json.loads((chain["dir"] / "mdn.json").read_text())["reward_any_action"]
    _, art = load_mdn(chain["mdn"])
    pairs = art.attrs["reward_any_action"]["per_pair"]
    assert "per_pair" not in report and len(pairs) % 4 == 0 and pairs
    assert report["mean"] == pytest.approx(np.mean([p["accuracy"] for p in pairs.values()]))
    assert report["worst"] == min(p["accuracy"] for p in pairs.values())
    assert pairs[report["worst_pair"]]["accuracy"] == report["worst"]


@pytest.mark.parametrize("least", [0.0, 1.0])
def test_train_mdn_warns_with_a_remedy_when_m_misreads_untried_actions(
    cli, tiny_mdn_args, tmp_path, least
):
    """Below --min-any-action the command still writes M, and says which pair is worst and
    what to collect; at 0 it stays quiet."""
    out = tmp_path / "m.h5"
    r = cli(*tiny_mdn_args(out, "--min-any-action", str(least)))
    assert r.exit_code == 0, r.stderr
    report = json.loads((tmp_path / "m.json").read_text())
    warning = report["health"]["warning"]
    assert out.exists() and report["health"]["min_any_action"] == least
    if least == 0.0:
        assert warning == "" and "M's reward head" not in r.stderr
    else:
        assert report["reward_any_action"]["worst_pair"] in warning
        assert "a higher --epsilon-floor (these transitions had " in warning
        assert "warning: M's reward head" in " ".join(r.stderr.split())


@pytest.mark.parametrize("least", [0.0, 100.0])
def test_train_mdn_reports_what_m_would_teach_and_warns_below_min_margin(
    cli, tiny_mdn_args, tmp_path, least
):
    """mdn.json and mdn.h5 carry M's own greedy policy; below --min-margin (or where that
    policy is wrong) the command warns, naming the state, the action and the remedy."""
    from wmhri.model import load_mdn

    out = tmp_path / "m.h5"
    r = cli(*tiny_mdn_args(out, "--min-margin", str(least)))
    assert r.exit_code == 0, r.stderr
    report = json.loads((tmp_path / "m.json").read_text())
    policy, health = report["model_policy"], report["health"]
    assert load_mdn(out)[1].attrs["model_policy"] == policy
    shown = " ".join(cli("inspect", out).stdout.split())
    assert f"M's own policy │ success {policy['success']:.1%}, smallest margin" in shown
    assert health["min_margin"] == least and 0.0 <= policy["success"] <= 1.0
    assert policy["margin"] == min(policy["margins"].values())
    assert f"smallest margin {policy['margin']:.2f}" in " ".join(r.stderr.split())
    if least == 0.0 and policy["margin"] >= 0:
        assert health["policy_warning"] == "" and "a C trained only in M" not in r.stderr
    else:
        warning = health["policy_warning"]
        assert policy["margin_state"] in warning and policy["margin_action"] in warning
        assert "a higher --epsilon-floor (these transitions had " in warning
        assert "a C trained only in M" in " ".join(r.stderr.split())


def test_a_recurrent_m_on_pickplace_reports_what_it_would_teach(cli, tiny_mdn_args, tmp_path):
    from wmhri.tasks import pickplace_task

    out = tmp_path / "m.h5"
    r = cli(*tiny_mdn_args(out, "--arch", "rnn", "--rnn-state", "8"))
    assert r.exit_code == 0, r.stderr
    policy = json.loads((tmp_path / "m.json").read_text())["model_policy"]
    names = set(pickplace_task().state_names)
    assert set(policy["margins"]) | set(policy["unseen"]) == names
    assert policy["margin"] == min(policy["margins"].values())


def test_the_policy_warning_is_quiet_where_no_policy_is_computed():
    from stages.train_mdn import policy_warning

    assert policy_warning(None, 100.0) == ""  # an rnn M, or a task that hides its state
    wrong = {"margin": -1.2, "margin_state": "s", "margin_action": "a", "success": 0.5}
    said = policy_warning(wrong, 0.0, 0.1)
    assert "in s a, a wrong action, is worth 1.20 more than the right one" in said
    close = wrong | {"margin": 0.5}
    assert "in s the right action is worth only 0.50 more than a" in policy_warning(close, 1.0)
    assert policy_warning(close, 0.5) == ""  # at the threshold: passes


def test_the_remedy_for_a_hidden_state_task_with_an_mlp_m_is_the_rnn():
    from stages.train_mdn import any_action_warning
    from wmhri.tasks import get_task

    every = {"mean": 0.6, "worst": 0.0, "worst_pair": "rest-holding1/object1"}
    assert "--arch rnn" in any_action_warning(every, 0.9, get_task("memory"), "mlp")
    rnn = any_action_warning(every, 0.9, get_task("memory"), "rnn", 0.3)
    assert "a higher --epsilon-floor (these transitions had 0.3)" in rnn
    assert any_action_warning(every, 0.5, get_task("memory"), "mlp") == ""


CHOICES = [
    ("collect", "--policy", ("random", "epsilon-greedy", "oracle-epsilon")),
    ("train-controller", "--source", ("real", "dream", "mixed", "baseline")),
    ("evaluate", "--source", ("real", "dream", "mixed", "baseline")),
    ("evaluate", "--split", ("all", "train", "val")),
    ("generate-images", "--role", ("train", "test")),
    ("train-mdn", "--device", ("auto", "cpu", "cuda")),
    ("train-mdn", "--uncertainty", ("ensemble", "dropout")),
    ("train-mdn", "--fit-on", ("train", "all")),
    ("train-controller", "--model-uncertainty", ("ensemble", "dropout")),
    ("train-vae", "--objective", OBJECTIVES),
]


@pytest.mark.parametrize(("stage", "option", "values"), CHOICES)
def test_choice_options_list_their_values_and_refuse_others(cli, tmp_path, stage, option, values):
    """--help lists every allowed value; any other is one usage line naming the option."""
    help_text = " ".join(cli(stage, "--help").stdout.split())
    assert f"{option} <{'|'.join(values)}>" in help_text
    r = cli(stage, option, "nonsense", "--out", tmp_path / "x.h5")
    listed = ", ".join(f"'{v}'" for v in values)
    assert r.exit_code == 2 and len(r.stderr.strip().splitlines()) == 1
    assert f"'{option}': 'nonsense' is not one of {listed}." in r.stderr
    assert not (tmp_path / "x.h5").exists()


def test_collect_policies(cli, chain, tmp_path):
    for policy in ("random", "epsilon-greedy"):
        out = tmp_path / f"{policy}.h5"
        r = cli(
            "collect",
            "--images",
            chain["images"],
            "--vae",
            chain["vae"],
            "--policy",
            policy,
            "--episodes",
            "30",
            "--out",
            out,
        )
        assert r.exit_code == 0, r.output
        tr = artefacts.read(out)
        assert tr.params["policy"] == policy
        counts = np.bincount(tr["action"], minlength=4)
        assert (counts > 0).all()


def test_vae_health_check_warns_and_strict_fails(cli, tiny_bank, tmp_path):
    """A V trained one epoch cannot separate the states: train-vae warns in one line naming
    the most confused states and a remedy, writes everything, and inspect shows the probe;
    with --strict it is an error and nothing is written."""
    out, plots = tmp_path / "v.h5", tmp_path / "plots"
    args = ("train-vae", "--images", tiny_bank, "--epochs", "1", "--metrics", tmp_path / "v.json")
    r = cli(*args, "--out", out, "--plots", plots)
    assert r.exit_code == 0, r.stderr
    warning = [line for line in r.stderr.splitlines() if line.startswith("warning:")]
    assert len(warning) == 1 and "below --min-probe 99%" in warning[0]
    assert " read as " in warning[0] and "--objective multistep --interact" in warning[0]
    png = cv2.imread(str(plots / "vae_latents.png"))
    assert png is not None and png.shape[0] >= 400
    shown = " ".join(cli("inspect", out).stdout.split())
    probe = json.loads((tmp_path / "v.json").read_text())["probe_accuracy"]
    assert f"state probe │ {probe:.1%}" in shown and "read as" in shown

    strict = tmp_path / "strict"
    r = cli(
        *args[:-2],
        "--metrics",
        strict / "v.json",
        "--out",
        strict / "v.h5",
        "--plots",
        strict,
        "--strict",
    )
    errors = [line for line in r.stderr.splitlines() if line.startswith("error:")]
    assert r.exit_code == 1 and len(errors) == 1  # after the progress bar, one line
    assert errors[0].startswith("error: train-vae --strict: V's state probe is")
    assert "Traceback" not in r.stderr and not [p for p in strict.rglob("*") if p.is_file()]

    r = cli(*args, "--out", tmp_path / "v0.h5", "--plots", plots, "--min-probe", "0")
    assert r.exit_code == 0 and "warning:" not in r.stderr  # a threshold of 0 always passes
    r = cli(*args, "--out", tmp_path / "v1.h5", "--min-probe", "1.5")
    assert r.exit_code == 2 and "--min-probe" in r.stderr


def test_predictive_v_counts_its_real_interaction(cli, tiny_bank, tmp_path):
    """A predictive V plays --interact random episodes in the env before training; the
    metrics count them as real interaction, and the artefact loads with its heads."""
    args = ("train-vae", "--images", tiny_bank, "--epochs", "1", "--plots", tmp_path)
    r = cli(*args, "--objective", "predictive", "--out", tmp_path / "v.h5")
    assert r.exit_code == 2 and "--interact" in r.stderr and not (tmp_path / "v.h5").exists()
    r = cli(*args, "--objective", "multistep", "--interact", "15", "--head-batch", "16",
            "--balance", "0.5", "--out", tmp_path / "v.h5",
            "--metrics", tmp_path / "v.json")  # fmt: skip
    assert r.exit_code == 0, r.stderr
    warning = r.stderr[r.stderr.index("warning:") :]  # one epoch: the health check fails
    assert "try --objective multistep-free --rounds 2" in warning  # the next step measured
    metrics = json.loads((tmp_path / "v.json").read_text())
    assert metrics["real_episodes"] == 15 and metrics["real_steps"] >= 15
    vae, art = load_vae(tmp_path / "v.h5")
    assert hasattr(vae, "heads") and hasattr(vae, "second") and art.params["interact"] == 15
    assert vae.cfg.head_batch == 16 and art.params["head_batch"] == 16
    assert vae.cfg.balance == 0.5 and art.params["balance"] == 0.5
    r = cli(*args, "--objective", "multistep", "--interact", "15", "--balance", "1.5",
            "--out", tmp_path / "v4.h5")  # fmt: skip
    assert r.exit_code == 2 and "--balance must be <= 1" in r.stderr
    assert not (tmp_path / "v4.h5").exists()
    r = cli(*args, "--objective", "multistep", "--interact", "15", "--head-batch", "0",
            "--out", tmp_path / "v2.h5")  # fmt: skip
    assert r.exit_code == 2 and "--head-batch" in r.stderr and not (tmp_path / "v2.h5").exists()
    r = cli(*args, "--objective", "multistep", "--interact", "1", "--out", tmp_path / "v3.h5")
    assert r.exit_code == 2 and "no episode of two steps" in r.stderr  # one random step ends it
    assert "Traceback" not in r.stderr and not (tmp_path / "v3.h5").exists()


def test_remedy_after_rounds_reads_how_many_images_the_bank_has():
    """A V in rounds that fell short is told to bring more images only while its bank has
    fewer than 1,000 of some state; a bank that already has them is told the fallback, not
    to make the bank it has."""
    from stages.train_vae import MORE_IMAGES, after_rounds

    assert "this bank has 100" in after_rounds(100) and "--per-state 1000" in after_rounds(100)
    assert "--epochs 30" in after_rounds(300)  # more images come with more gradient steps
    for enough in (MORE_IMAGES, 2000):
        remedy = after_rounds(enough)
        assert f"already has {enough} images a state" in remedy
        assert "--per-state" not in remedy and "--latent 8" in remedy
    assert "this bank has 999" in after_rounds(999)  # the fewest state decides


def test_v_in_rounds_learns_from_the_play_its_first_round_taught(cli, tiny_bank, tmp_path):
    """--rounds 2: a first V, then collect's DQN plays --round-episodes more episodes from
    its latents, and a second V learns from all the play. The metrics count both plays as
    real interaction and score each round (round 1 is exactly the one-round V); a
    multistep-free V in rounds is told what is left to try. The paper's V learns from no
    play, so --rounds with it is refused and nothing is written."""
    args = ("train-vae", "--images", tiny_bank, "--epochs", "1", "--plots", tmp_path)
    args += ("--objective", "multistep-free", "--interact", "15", "--head-batch", "16")
    r = cli(*args, "--out", tmp_path / "v1.h5", "--metrics", tmp_path / "v1.json")
    assert r.exit_code == 0, r.stderr
    one = json.loads((tmp_path / "v1.json").read_text())
    r = cli(*args, "--rounds", "2", "--round-episodes", "10", "--round-epsilon-floor", "0.5",
            "--out", tmp_path / "v.h5", "--metrics", tmp_path / "v.json")  # fmt: skip
    assert r.exit_code == 0, r.stderr
    assert "round 1 of 2: state probe" in r.stderr and "round 2 of 2" in r.stderr
    warning = r.stderr[r.stderr.index("warning:") :]  # already in rounds: what is left
    assert "try more images a state (this bank has 6)" in warning  # read from the bank
    assert "--per-state 1000" in warning and "--rounds" not in warning
    two = json.loads((tmp_path / "v.json").read_text())
    assert two["real_episodes"] == 25 and two["real_steps"] >= one["real_steps"] + 10
    assert len(two["rounds"]) == 2 and "rounds" not in one
    scored = ("recon_mse", "kl", "probe_accuracy")
    assert {k: two["rounds"][0][k] for k in scored} == {k: one[k] for k in scored}
    assert {k: two["rounds"][1][k] for k in scored} == {k: two[k] for k in scored}  # the last
    assert two["rounds"][1]["kl"] != one["kl"]  # a V of its own, not round 1's again
    _, art = load_vae(tmp_path / "v.h5")
    assert art.params["rounds"] == 2 and art.params["round_episodes"] == 10
    assert art.params["round_epsilon_floor"] == 0.5
    r = cli("train-vae", "--images", tiny_bank, "--epochs", "1", "--rounds", "2",
            "--out", tmp_path / "v2.h5", "--plots", tmp_path / "p2")  # fmt: skip
    assert r.exit_code == 2 and "--rounds 2: --objective reconstruct" in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "v2.h5").exists()
    r = cli(*args, "--rounds", "0", "--out", tmp_path / "v3.h5")
    assert r.exit_code == 2 and "--rounds must be >= 1" in r.stderr


def test_copies_change_how_v_reads_not_how_it_trains(cli, tiny_bank, tmp_path):
    """train-vae --copies 3 trains the very V that --copies 0 trains (same seed, same
    weights), saves it reading images through 3 fixed jittered copies, and scores its probe
    and health check that way: the probe in the metrics is the copied V's."""
    from wmhri.env import ImageBank
    from wmhri.vision import probe_predictions

    base = ("train-vae", "--images", tiny_bank, "--epochs", "1", "--plots", tmp_path)
    for k in (0, 3):
        r = cli(*base, "--copies", k, "--out", tmp_path / f"v{k}.h5",
                "--metrics", tmp_path / f"v{k}.json")  # fmt: skip
        assert r.exit_code == 0, r.stderr
    (plain, _), (copied, art) = load_vae(tmp_path / "v0.h5"), load_vae(tmp_path / "v3.h5")
    assert plain.cfg.copies == 0 and copied.cfg.copies == 3 and art.params["copies"] == 3
    for (name, a), b in zip(plain.state_dict().items(), copied.state_dict().values(), strict=True):
        assert torch.equal(a, b), name
    train, val = ImageBank.load(tiny_bank, split=0), ImageBank.load(tiny_bank, split=1)
    for k, vae in ((0, plain), (3, copied)):
        probe = probe_predictions(vae, val.images, train.images, train.states) == val.states
        metrics = json.loads((tmp_path / f"v{k}.json").read_text())
        assert metrics["probe_accuracy"] == pytest.approx(float(probe.mean()))
    m0, m3 = (json.loads((tmp_path / f"v{k}.json").read_text()) for k in (0, 3))
    assert m0["kl"] != m3["kl"]  # the copies were read, not ignored
    shown = cli("inspect", tmp_path / "v3.h5")
    assert shown.exit_code == 0 and "each image and 3 fixed jittered copies" in shown.output
    assert "jittered copies" not in cli("inspect", tmp_path / "v0.h5").output


def test_learned_play_is_collects_play(cli, chain, tmp_path):
    """The play a V round adds is collect's: the same DQN, seeded as collect seeds it, on
    the same bank gives the same steps, whatever state torch's global stream is in."""
    from wmhri.env import ImageBank
    from wmhri.explore import learned_transitions

    out = tmp_path / "c.h5"
    r = cli("collect", "--images", chain["images"], "--vae", chain["vae"], "--episodes", "80",
            "--epsilon-floor", "0.3", "--seed", "5", "--out", out)  # fmt: skip
    assert r.exit_code == 0, r.stderr
    rec = artefacts.read(out)
    assert len(rec["action"]) > 64  # past the DQN's learning_starts: it learnt as it played
    vae, _ = load_vae(chain["vae"])
    torch.manual_seed(123)
    play = learned_transitions(vae, ImageBank.load(chain["images"]), 80, 5, 0.3)
    for key in ("action", "image_index", "next_image_index"):
        assert np.array_equal(play[key], rec[key]), key
    assert np.array_equal(play["done"], rec["terminated"].astype(np.float32))


def _train_mdn_runs(cli, chain, tmp_path, option: str, values, *extra) -> dict:
    """train-mdn on the chain's transitions once per value of `option` (tiny M, 2 epochs):
    {value: (stderr, (model, artefact), mdn.json)}."""
    args = (
        "train-mdn",
        *("--transitions", chain["transitions"], "--vae", chain["vae"]),
        *("--images", chain["images"], "--components", "4", "--hidden", "16"),
        *("--epochs", "2", "--plots", tmp_path, *extra),
    )
    runs = {}
    for value in values:
        out, metrics = tmp_path / f"{value}.h5", tmp_path / f"{value}.json"
        r = cli(*args, option, value, "--out", out, "--metrics", metrics)
        assert r.exit_code == 0, r.stderr
        runs[value] = (r.stderr, load_mdn(out), json.loads(metrics.read_text()))
    return runs


@pytest.mark.parametrize("uncertainty", ["ensemble", "dropout"])
def test_an_mlp_m_refit_on_all_episodes_keeps_its_held_out_report(
    cli, chain, tmp_path, uncertainty
):
    """--fit-on all on the MLP M (members, or MC dropout): the written M is a new fit on
    every episode, mdn.json keeps the held-out fit's figures and records the refit (M's
    own greedy policy is the written M's: what a dream-trained C meets)."""
    members = ("--ensemble", "2", "--uncertainty", uncertainty)
    runs = _train_mdn_runs(cli, chain, tmp_path, "--fit-on", ("train", "all"), *members)
    (_, (model, art), report), (_, (split, _), held) = runs["all"], runs["train"]
    assert art.attrs["model_policy"] == report["model_policy"]
    for r in (report, held):
        assert r.pop("model_policy")["samples"] == 500
        assert isinstance(r["health"].pop("policy_warning"), str)
    assert art.params["fit_on"] == "all" and 1 <= report.pop("refit")["epochs"] <= 2
    assert held.pop("refit") is None and report == held
    assert weights_differ(model, split)


def test_a_balanced_m_records_its_weighting(cli, chain, tmp_path):
    """--balance trains the reward head on weighted steps: the M differs from the unweighted
    one of the same seed, its artefact and summary line say so, its held-out report keeps
    the same keys."""
    runs = _train_mdn_runs(cli, chain, tmp_path, "--balance", ("0", "0.5"))
    (said, (model, art), report), (plain, (flat, _), held) = runs["0.5"], runs["0"]
    assert "weighted by frequency ** -0.5" in " ".join(said.split())
    assert "weighted by" not in plain and art.params["balance"] == 0.5
    assert report.keys() == held.keys()
    assert weights_differ(model, flat)
