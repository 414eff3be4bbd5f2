"""The results protocol: no learner reads a label, the test bank stays unseen, and the report
sums seeds up honestly (unsolved runs at their budget, intervals over seeds, targets)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from wmhri import artefacts
from wmhri.controller import load_controller
from wmhri.env import HRIPickPlaceEnv, ImageBank
from wmhri.evaluation import policy_accuracy
from wmhri.report import (
    SeedRun,
    bootstrap_ci,
    check_targets,
    markdown,
    missed,
    summarize,
    t_interval,
)
from wmhri.task import N_STATES, optimal_action
from wmhri.vision import encode, load_vae


def _permuted_labels(src, dest, rng):
    """The same transitions with `state` and `next_state` shuffled: any learner that read
    them would now learn something else."""
    art = artefacts.read(src, "transitions")
    data = dict(art.data)
    data["state"], data["next_state"] = (
        rng.permutation(data["state"]),
        rng.permutation(data["next_state"]),
    )
    assert not np.array_equal(data["state"], art["state"])
    artefacts.write(
        dest, "transitions", data, params=art.params, inputs=art.inputs, attrs={"success_rate": 0}
    )


def _same_weights(a, b) -> bool:
    wa, wb = artefacts.read(a).weights, artefacts.read(b).weights
    return wa.keys() == wb.keys() and all(np.array_equal(wa[k], wb[k]) for k in wa)


def test_no_learner_reads_the_true_states(cli, chain, tiny_mdn_args, tmp_path):
    """M (and its dream start latents) and the dream-trained C come out bit for bit the same
    from transitions whose state labels are permuted."""
    permuted = tmp_path / "permuted.h5"
    _permuted_labels(chain["transitions"], permuted, np.random.default_rng(0))
    mdns = {}
    for name, transitions in (("orig", chain["transitions"]), ("perm", permuted)):
        out = tmp_path / name / "mdn.h5"
        args = tiny_mdn_args(out)
        args[args.index("--transitions") + 1] = transitions
        assert cli(*args).exit_code == 0
        mdns[name] = out
        ctrl = tmp_path / name / "dream.h5"
        r = cli(
            "train-controller",
            "--source",
            "dream",
            "--episodes",
            "30",
            "--images",
            chain["images"],
            "--vae",
            chain["vae"],
            "--mdn",
            out,
            "--out",
            ctrl,
            "--metrics",
            tmp_path / name / "c.json",
            "--plots",
            tmp_path / name,
        )
        assert r.exit_code == 0, r.output
    assert _same_weights(mdns["orig"], mdns["perm"])
    a, b = (artefacts.read(mdns[k], "mdn") for k in ("orig", "perm"))
    assert np.array_equal(a["initial_latents"], b["initial_latents"])
    assert _same_weights(tmp_path / "orig" / "dream.h5", tmp_path / "perm" / "dream.h5")


def test_dream_starts_are_the_recorded_episodes_first_latents(chain):
    tr = artefacts.read(chain["transitions"], "transitions")
    art = artefacts.read(chain["mdn"], "mdn")
    first = tr["mu"][tr["step"] == 0]
    assert len(first) == len(np.unique(tr["episode"]))
    assert np.array_equal(art["initial_latents"], first)


def test_training_stages_refuse_the_test_bank(cli, chain, tmp_path):
    test_bank = tmp_path / "test.h5"
    r = cli(
        "generate-images",
        "--per-state",
        "3",
        "--seed",
        "9",
        "--role",
        "test",
        "--out",
        test_bank,
        "--plot",
        tmp_path / "t.png",
    )
    assert r.exit_code == 0 and artefacts.read(test_bank).attrs["role"] == "test"
    for args in (
        ("train-vae", "--images", test_bank, "--epochs", "1", "--out", tmp_path / "v.h5"),
        ("collect", "--images", test_bank, "--vae", chain["vae"], "--out", tmp_path / "t.h5"),
        (
            "train-controller",
            "--images",
            test_bank,
            "--vae",
            chain["vae"],
            "--episodes",
            "2",
            "--out",
            tmp_path / "c.h5",
        ),
    ):
        r = cli(*args)
        assert r.exit_code == 1 and "is a test bank" in r.stderr, (args[0], r.output)
        assert not (tmp_path / args[-1]).exists()


def test_evaluate_reports_the_bank_role_accuracy_and_own_bank(cli, controllers, tmp_path):
    out = tmp_path / "e.json"
    r = cli(
        "evaluate",
        "--controller",
        controllers["real"],
        "--vae",
        controllers["vae"],
        "--images",
        controllers["images"],
        "--own-images",
        controllers["images"],
        "--runs",
        "2",
        "--episodes",
        "5",
        "--out",
        out,
    )
    assert r.exit_code == 0, r.output
    result = json.loads(out.read_text())
    assert result["bank"] == "train" and result["train_seed"] == 0
    assert result["own_bank"]["success_rate"] == result["success_rate"]  # same bank, same seed
    # policy accuracy is the greedy action against the optimal one, image by image
    q, _ = load_controller(controllers["real"])
    v, _ = load_vae(controllers["vae"])
    bank = ImageBank.load(controllers["images"])
    with torch.no_grad():
        greedy = q(torch.from_numpy(encode(v, bank.images)[0])).argmax(1).numpy()
    optimal = np.array([optimal_action(int(s)) for s in bank.states])
    assert result["policy_accuracy"] == pytest.approx(np.mean(greedy == optimal))


def test_policy_accuracy_counts_optimal_actions():
    states = np.repeat(np.arange(N_STATES), 3)
    latents = np.eye(N_STATES)[states]  # a latent that is the state itself
    optimal = np.array([optimal_action(s) for s in range(N_STATES)])
    assert policy_accuracy(lambda x: optimal[x.argmax(1)], latents, states) == 1.0
    always_zero = policy_accuracy(lambda x: np.zeros(len(x), int), latents, states)
    assert always_zero == pytest.approx(np.mean(optimal == 0))
    flipped = policy_accuracy(lambda x: (optimal[x.argmax(1)] + 1) % 4, latents, states)
    assert flipped == 0.0


def _run(seed, success, solved, episodes=150, steps=600):
    train = {
        "episodes": episodes,
        "episodes_to_solve": solved,
        "real_steps_to_solve": None if solved is None else 4 * solved,
        "real_steps": steps,
        "episodes_to_accurate": None,
    }
    evaluation = {"success_rate": success, "policy_accuracy": success, "bank": "test"}
    return SeedRun(seed, train, evaluation, np.zeros((episodes, 5)))


def test_summary_counts_an_unsolved_seed_at_its_budget():
    runs = [_run(0, 1.0, 50), _run(1, 0.9, None), _run(2, 0.95, 100)]
    r = summarize(runs, np.random.default_rng(0))
    assert r["episodes_to_solve_mean"] == pytest.approx((50 + 150 + 100) / 3)
    assert r["solved_fraction"] == pytest.approx(2 / 3)
    assert r["episodes_to_solve_per_seed"] == [50, None, 100]
    assert r["real_steps_to_solve_mean"] == pytest.approx((200 + 600 + 400) / 3)
    assert r["success_mean"] == pytest.approx(0.95) and r["success_worst"] == 0.9
    assert r["success_std"] == pytest.approx(np.std([1.0, 0.9, 0.95], ddof=1))
    lo, hi = r["success_ci95"]
    assert 0.9 <= lo < 0.95 < hi <= 1.0


def test_report_shows_a_dream_cs_greedy_success_inside_m():
    """A dream C's label-free success in M is summed up beside its test-bank success (a
    gap between them is where M is wrong), and absent for sources that never learn in M."""
    dream = [_run(s, x, 50) for s, x in ((0, 1.0), (1, 0.8))]
    for run, in_m in zip(dream, (0.99, 0.97), strict=True):
        run.train["imagined_success"] = in_m
    r = summarize(dream, np.random.default_rng(0))
    assert r["imagined_success_mean"] == pytest.approx(0.98)
    assert r["imagined_success_per_seed"] == [0.99, 0.97]
    real = summarize([_run(0, 1.0, 50)], np.random.default_rng(0))
    assert real["imagined_success_mean"] is None
    results = {"task": "pickplace", "arch": "mlp", "seeds": [0, 1], "protocol": "1 x 1",
               "bank": "test", "collect_policy": "random", "collect_real_steps": 1,
               "sources": {"real": real, "dream": r}, "comparisons": {}, "targets": []}  # fmt: skip
    lines = [line for line in markdown(results).splitlines() if "inside M" in line]
    assert lines == ["dream: greedy success inside M (label-free; only as good as M) 98.0% "
                     "(per seed 99.0, 97.0)"]  # fmt: skip


def test_bootstrap_interval_is_seeded_and_shrinks_with_more_seeds():
    values = np.array([0.9, 1.0, 0.95, 0.97, 0.99])
    a = bootstrap_ci(values, np.random.default_rng(1))
    assert a == bootstrap_ci(values, np.random.default_rng(1))
    wide = bootstrap_ci(values, np.random.default_rng(1))
    narrow = bootstrap_ci(np.tile(values, 10), np.random.default_rng(1))
    assert narrow[1] - narrow[0] < wide[1] - wide[0]
    assert bootstrap_ci(np.ones(5), np.random.default_rng(0)) == [1.0, 1.0]


def test_targets_name_what_is_missed():
    results = {
        "sources": {"dream": {"success_mean": 0.97}, "real": {"episodes_to_solve_mean": 210.0}},
        "comparisons": {"mixed": {"episodes_to_solve_vs_baseline": 0.4}},
    }
    targets = [
        {"source": "dream", "metric": "success_mean", "min": 0.98},
        {"source": "real", "metric": "episodes_to_solve_mean", "max": 200},
        {"source": "mixed", "metric": "episodes_to_solve_vs_baseline", "max": 0.5},
        {"source": "baseline", "metric": "success_mean", "min": 0.5},
    ]
    assert [met for _, _, met in check_targets(results, targets)] == [False, False, True, False]
    lines = missed(results, targets)
    assert len(lines) == 3
    assert "dream success_mean >= 0.98, measured 0.97" in lines[0]
    assert "real episodes_to_solve_mean <= 200, measured 210" in lines[1]
    assert "measured nothing" in lines[2]


def test_readme_results_are_the_report_table():
    """The README's Results table is `data/results.md` as `report` wrote it, not a copy
    that drifted (scripts/readme_results.py splices it in)."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    table = (root / "data" / "results.md").read_text()
    assert "<!-- data/results.md -->\n" + table + "<!-- end data/results.md -->" in readme


def test_t_interval_is_wider_than_the_bootstrap_at_five_seeds():
    values = np.array([0.53, 0.33, 0.35, 0.46, 0.49])
    lo, hi = t_interval(values)
    assert (lo + hi) / 2 == pytest.approx(values.mean())
    assert hi - lo == pytest.approx(2 * 2.776 * values.std(ddof=1) / np.sqrt(5), rel=1e-3)
    blo, bhi = bootstrap_ci(values, np.random.default_rng(0))
    assert hi - lo > bhi - blo


@pytest.mark.parametrize("source", ["real", "mixed", "baseline"])
def test_controllers_in_the_env_do_not_read_the_true_state(chain, monkeypatch, source):
    """The env's info carries the true state for diagnostics; a learner that read it would
    train differently when it lies. Every source acting in the env trains bit for bit the
    same with info["state"] scrambled (the env's own dynamics untouched)."""
    from wmhri.learn import Settings, learn
    from wmhri.runtime import seed_everything

    v, _ = load_vae(chain["vae"])
    bank = ImageBank.load(chain["images"])
    s = Settings(source=source, episodes=100, imagined_per_real=2, model_epochs=1).resolved()

    def train():
        agent = learn(s, v, bank, seed_everything(0), torch.device("cpu")).agent
        assert agent.updates > 20  # enough learning for a state-reading chooser to show
        return agent.q.state_dict()

    honest = train()
    liar = np.random.default_rng(5)
    info = HRIPickPlaceEnv._info
    monkeypatch.setattr(
        HRIPickPlaceEnv,
        "_info",
        lambda self: {**info(self), "state": int(liar.integers(N_STATES))},
    )
    lied = train()
    assert all(torch.equal(honest[k], lied[k]) for k in honest)
