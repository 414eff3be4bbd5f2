"""`--device auto|cpu|cuda` on every stage that runs a network; the suite itself runs on CPU."""

from __future__ import annotations

import pytest
import torch

from wmhri import artefacts

NETWORK_STAGES = ("train-vae", "collect", "train-mdn", "train-controller", "dream", "evaluate")


@pytest.mark.parametrize("stage", NETWORK_STAGES)
def test_every_network_stage_takes_device(cli, stage):
    r = cli(stage, "--help")
    assert r.exit_code == 0 and "--device" in r.stdout and "auto" in r.stdout


def test_unknown_device_is_a_usage_error_and_writes_nothing(cli, chain, tmp_path):
    out = tmp_path / "m.h5"
    r = cli("train-mdn", "--transitions", chain["transitions"], "--device", "tpu", "--out", out)
    assert r.exit_code == 2
    assert r.stderr.strip() == "error: --device must be auto, cpu or cuda, got 'tpu'"
    assert not out.exists()


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_cuda_without_a_gpu_says_to_use_cpu(cli, chain, tmp_path):
    r = cli("evaluate", "--vae", chain["vae"], "--device", "cuda", "--out", tmp_path / "e.json")
    assert r.exit_code == 2
    assert "no CUDA device is available; use --device cpu" in r.stderr
    assert not (tmp_path / "e.json").exists()


def test_auto_on_a_cpu_machine_is_the_cpu(cli, tiny_mdn_args, tmp_path):
    if torch.cuda.is_available():
        pytest.skip("auto means CUDA here")
    a, b = tmp_path / "a" / "m.h5", tmp_path / "b" / "m.h5"
    assert cli(*tiny_mdn_args(a, "--device", "cpu")).exit_code == 0
    assert cli(*tiny_mdn_args(b, "--device", "auto")).exit_code == 0
    wa, wb = artefacts.read(a).weights, artefacts.read(b).weights
    assert wa.keys() == wb.keys() and all((wa[k] == wb[k]).all() for k in wa)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_the_chain_runs_on_cuda(cli, chain, tiny_mdn_args, tmp_path):
    """Runs where a GPU is present (not in CI): M, C and evaluation, on CUDA."""
    assert cli(*tiny_mdn_args(tmp_path / "m.h5", "--device", "cuda")).exit_code == 0
    common = ["--vae", chain["vae"], "--images", chain["images"], "--device", "cuda"]
    r = cli(
        "train-controller",
        "--source",
        "dream",
        "--episodes",
        "30",
        "--mdn",
        tmp_path / "m.h5",
        *common,
        "--out",
        tmp_path / "c.h5",
        "--metrics",
        tmp_path / "c.json",
        "--plots",
        tmp_path,
    )
    assert r.exit_code == 0, r.output
    r = cli(
        "evaluate",
        "--controller",
        tmp_path / "c.h5",
        "--runs",
        "1",
        "--episodes",
        "5",
        *common,
        "--out",
        tmp_path / "e.json",
    )
    assert r.exit_code == 0, r.output
