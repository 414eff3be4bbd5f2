"""A real `dvc repro` of the whole pipeline on tiny parameters, in a scratch git repo."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SMOKE = yaml.safe_load((ROOT / "params-smoke.yaml").read_text())
SEEDS = SMOKE["seeds"]
SOURCES = list(SMOKE["controller"]["sources"])
STAGES = {
    "generate-images",
    "generate-test-images",
    "train-vae",
    "collect",
    "train-mdn",
    *(f"train-controller@{s}-{seed}" for s in ("mixed", "baseline") for seed in SEEDS),
    *(f"train-controller-real@{seed}" for seed in SEEDS),
    *(f"train-controller-dream@{seed}" for seed in SEEDS),
    "evaluate",
    "dream",
    "report",
}


def _run(args: list[str], cwd: Path) -> str:
    env = {
        **os.environ,
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
        "DVC_NO_ANALYTICS": "1",
    }
    done = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True)
    assert done.returncode == 0, f"{args}: {done.stdout}\n{done.stderr}"
    return done.stdout + done.stderr


def _ran(output: str) -> set[str]:
    return {
        line.split("'")[1] for line in output.splitlines() if line.startswith("Running stage '")
    }


@pytest.fixture(scope="module")
def repo(tmp_path_factory) -> Path:
    """A fresh repo as a user would have it: the tracked files, git init, dvc init."""
    if shutil.which("dvc", path=str(Path(sys.executable).parent)) is None:
        pytest.skip("dvc is not installed in this environment")
    dest = tmp_path_factory.mktemp("repo")
    tracked = _run(["git", "ls-files"], ROOT).split()
    for name in tracked:
        if name.startswith((".dvc/", "data/")) or name == "dvc.lock":
            continue
        target = dest / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, target)
    shutil.copy2(ROOT / "params-smoke.yaml", dest / "params.yaml")
    _run(["git", "init", "-q"], dest)
    _run(["dvc", "init", "-q"], dest)
    _run(["dvc", "config", "core.analytics", "false"], dest)
    return dest


@pytest.fixture(scope="module")
def first_repro(repo) -> str:
    return _run(["dvc", "repro"], repo)


def test_repro_runs_every_stage_and_records_it(repo, first_repro):
    assert _ran(first_repro) == STAGES
    lock = yaml.safe_load((repo / "dvc.lock").read_text())
    assert set(lock["stages"]) == STAGES


def test_metrics_exist_with_sane_values(repo, first_repro):
    metrics = repo / "data" / "metrics"
    vae = json.loads((metrics / "vae.json").read_text())
    assert 0 < vae["recon_mse"] < 0.1 and 0 <= vae["probe_accuracy"] <= 1
    mdn = json.loads((metrics / "mdn.json").read_text())
    assert 0 <= mdn["fidelity"]["tv_mean"] <= 1 and 0 <= mdn["reward_accuracy"] <= 1
    for source in SOURCES:
        for seed in SEEDS:
            ev = json.loads((metrics / "evaluate" / f"{source}-{seed}.json").read_text())
            assert len(ev["per_run"]) == SMOKE["evaluate"]["runs"] and ev["bank"] == "test"
            assert ev["train_seed"] == seed and ev["own_bank"]["images"] == "data/images.h5"
    results = json.loads((metrics / "results.json").read_text())
    assert results["seeds"] == SEEDS and list(results["sources"]) == SOURCES
    assert results["bank"] == "test" and results["collect_policy"] == "epsilon-greedy"
    for source in SOURCES:
        ev = json.loads((metrics / "evaluate" / f"{source}-{SEEDS[0]}.json").read_text())
        assert results["sources"][source]["per_seed"][0] == ev["success_rate"]
    table = (repo / "data" / "results.md").read_text()
    assert all(f"| {source} |" in table for source in SOURCES)
    shown = _run(["dvc", "metrics", "show", "--json"], repo)
    assert "results.json" in shown and "tv_mean" in shown
    for png in ("images.png", "test-images.png", "vae_recon.png", "dreams.png", "results.png"):
        assert (repo / "data" / "plots" / png).stat().st_size > 1000


def test_second_repro_does_nothing(repo, first_repro):
    again = _run(["dvc", "repro"], repo)
    assert _ran(again) == set()
    assert "up to date" in _run(["dvc", "status"], repo)


def test_one_param_reruns_only_what_depends_on_it(repo, first_repro):
    params = yaml.safe_load((repo / "params.yaml").read_text())
    params["mdn"]["components"] = 4
    (repo / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    ran = _ran(_run(["dvc", "repro"], repo))
    # report reruns only if an evaluation or curve actually changed (DVC compares outputs)
    assert ran - {"report"} == {
        "train-mdn",
        *(f"train-controller-dream@{seed}" for seed in SEEDS),
        "evaluate",
        "dream",
    }


def test_report_check_passes_the_smoke_targets_and_fails_a_missed_one(repo, first_repro):
    """CI's regression gate: the smoke pipeline meets its own targets; a target it cannot
    meet makes `report --check` exit 1 with a line naming it."""
    wmhri = str(Path(sys.executable).parent / "wmhri")
    done = subprocess.run([wmhri, "report", "--check"], cwd=repo, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    params = yaml.safe_load((repo / "params.yaml").read_text())
    params["report"]["targets"].append({"source": "real", "metric": "success_mean", "min": 1.01})
    (repo / "strict.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    args = [wmhri, "report", "--check", "--params", "strict.yaml", "--out", "s.json"]
    args += ["--table", "s.md", "--plot", "s.png"]
    done = subprocess.run(args, cwd=repo, capture_output=True, text=True)
    assert done.returncode == 1
    assert "target missed: real success_mean >= 1.01" in done.stderr


def test_bad_params_fail_before_any_stage(repo, first_repro):
    out = subprocess.run(
        [str(Path(sys.executable).parent / "wmhri"), "check-params", str(repo / "params.yaml")],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0
    broken = repo / "broken.yaml"
    params = yaml.safe_load((repo / "params.yaml").read_text())
    params["mdn"]["components"] = "many"
    broken.write_text(yaml.safe_dump(params))
    out = subprocess.run(
        [str(Path(sys.executable).parent / "wmhri"), "check-params", str(broken)],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 1 and "'mdn.components' must be int" in out.stderr


def test_report_counts_what_m_learnt_from_after_iterate(repo, first_repro, tmp_path):
    """With M learning from iterate's last round (mdn.transitions), the dream source's real
    cost is every real step M saw (recollect's totals beside those transitions), not
    collect's alone; by default it is collect's."""
    wmhri = str(Path(sys.executable).parent / "wmhri")
    collect = json.loads((repo / "data/metrics/collect.json").read_text())
    default = json.loads((repo / "data/metrics/results.json").read_text())
    assert default["sources"]["dream"]["model_data_real_steps"] == collect["real_steps"]
    rounds = tmp_path / "iterate"
    rounds.mkdir()
    total = {"episodes": collect["episodes"] + 50, "real_steps": collect["real_steps"] + 77}
    (rounds / "transitions.json").write_text(json.dumps(total))
    params = yaml.safe_load((repo / "params.yaml").read_text())
    params["mdn"]["transitions"] = str(rounds / "transitions.h5")
    (repo / "iterated.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    args = [wmhri, "report", "--params", "iterated.yaml", "--out", "i.json", "--table", "i.md"]
    done = subprocess.run([*args, "--plot", "i.png"], cwd=repo, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    results = json.loads((repo / "i.json").read_text())
    assert results["sources"]["dream"]["model_data_real_steps"] == total["real_steps"]
    assert results["collect_real_steps"] == collect["real_steps"]
    text = (repo / "i.md").read_text()
    assert f"then `iterate`'s rounds: {total['real_steps']} in all" in text
    assert "model_data_real_steps" not in results["sources"]["real"]  # mlp: C reads z alone
    # with the rnn arch the real-trained C reads M's h: M's data is its cost too
    params["mdn"]["arch"] = "rnn"
    (repo / "rnn.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    args = [wmhri, "report", "--params", "rnn.yaml", "--out", "r.json", "--table", "r.md"]
    done = subprocess.run([*args, "--plot", "r.png"], cwd=repo, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    rnn = json.loads((repo / "r.json").read_text())["sources"]
    real = rnn["real"]
    assert real["model_data_real_steps"] == total["real_steps"]
    assert rnn["mixed"]["model_data_real_steps"] == total["real_steps"]  # it imagines in M
    assert "model_data_real_steps" not in rnn["baseline"]
    row = next(ln for ln in (repo / "r.md").read_text().splitlines() if ln.startswith("| real "))
    assert row.endswith(
        f"{real['real_steps_to_solve_mean']:.0f} + {total['real_steps']} (M's data) |"
    )
