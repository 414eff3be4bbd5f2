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
STAGES = {
    "generate-images",
    "train-vae",
    "collect",
    "train-mdn",
    "train-controller@real",
    "train-controller@dream",
    "train-controller@mixed",
    "evaluate@real",
    "evaluate@dream",
    "evaluate@mixed",
    "dream",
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
    for source in ("real", "dream", "mixed"):
        ev = json.loads((metrics / f"evaluate-{source}.json").read_text())
        assert len(ev["per_run"]) == 2 and 0 <= ev["success_rate"] <= 1
        assert -5 <= ev["mean_return"] <= 100
    shown = _run(["dvc", "metrics", "show", "--json"], repo)
    assert "evaluate-dream.json" in shown and "tv_mean" in shown
    for png in ("images.png", "vae_recon.png", "dreams.png"):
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
    assert ran == {"train-mdn", "train-controller@dream", "evaluate@dream", "dream"}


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
