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
    assert r.stderr.strip() == (
        "error: Invalid value for '--device': 'tpu' is not one of 'auto', 'cpu', 'cuda'. "
        "(see --help)"
    )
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
def test_every_network_stage_runs_on_cuda(cli, chain, tiny_mdn_args, tmp_path):
    """Runs where a GPU is present (not in CI): each network stage once, on CUDA."""
    d, cuda = tmp_path, ("--device", "cuda")
    bank = ("--images", chain["images"])
    with_v = (*bank, "--vae", d / "vae.h5")
    runs = [
        ("train-vae", *bank, "--epochs", "1", "--out", d / "vae.h5", "--metrics", d / "v.json"),
        ("collect", *with_v, "--episodes", "5", "--out", d / "transitions.h5"),
        *[
            (
                "train-controller",
                "--source",
                source,
                "--episodes",
                "6",
                *with_v,
                "--mdn",
                d / "mdn.h5",
                "--imagine-until",
                "1.0",
                "--model-epochs",
                "1",
                "--out",
                d / f"c-{source}.h5",
                "--metrics",
                d / f"c-{source}.json",
            )
            for source in ("real", "dream", "mixed")
        ],
        (
            "evaluate",
            *with_v,
            "--controller",
            d / "c-dream.h5",
            "--runs",
            "1",
            "--episodes",
            "3",
            "--out",
            d / "e.json",
        ),
        (
            "dream",
            *with_v,
            "--controller",
            d / "c-dream.h5",
            "--mdn",
            d / "mdn.h5",
            "--rollouts",
            "2",
            "--steps",
            "3",
            "--out",
            d / "dreams.h5",
            "--plot",
            d / "dreams.png",
        ),
    ]
    for i, args in enumerate(runs):
        if i == 2:  # M on the CUDA-trained V and its transitions
            mdn = tiny_mdn_args(d / "mdn.h5", *cuda)
            mdn[mdn.index("--vae") + 1] = d / "vae.h5"
            mdn[mdn.index("--transitions") + 1] = d / "transitions.h5"
            assert cli(*mdn).exit_code == 0
        r = cli(*args, *cuda, *(("--plots", d / "plots") if "--metrics" in args else ()))
        assert r.exit_code == 0, (args[0], r.output)
