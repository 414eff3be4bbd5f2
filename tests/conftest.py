"""Shared fixtures: a tiny image bank and a CLI runner that captures stderr separately."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from wmhri.cli import app


class Cli:
    """Invoke `wmhri` in-process; returns the click Result (stdout, stderr, exit_code)."""

    def __init__(self) -> None:
        self.runner = CliRunner()

    def __call__(self, *args: str | Path):
        return self.runner.invoke(app, [str(a) for a in args])


def weights_differ(a: torch.nn.Module, b: torch.nn.Module) -> bool:
    """Whether two networks of one shape differ in any weight."""
    pairs = zip(a.state_dict().values(), b.state_dict().values(), strict=True)
    return any(not torch.equal(x, y) for x, y in pairs)


@pytest.fixture
def cli() -> Cli:
    return Cli()


@pytest.fixture(scope="session")
def tiny_bank(tmp_path_factory) -> Path:
    """An images.h5 with 6 images per state, made through the CLI."""
    out = tmp_path_factory.mktemp("bank") / "images.h5"
    result = Cli()(
        "generate-images",
        "--per-state",
        "6",
        "--seed",
        "3",
        "--out",
        out,
        "--plot",
        out.with_suffix(".png"),
    )
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


@pytest.fixture(scope="session")
def chain(tmp_path_factory, tiny_bank) -> dict[str, Path]:
    """A tiny generate-images -> train-vae -> collect -> train-mdn chain, through the CLI."""
    d = tmp_path_factory.mktemp("chain")
    paths = {
        "images": tiny_bank,
        "vae": d / "vae.h5",
        "transitions": d / "transitions.h5",
        "mdn": d / "mdn.h5",
        "dir": d,
    }
    run = Cli()
    steps = [
        (
            "train-vae",
            "--images",
            tiny_bank,
            "--epochs",
            "3",
            "--out",
            paths["vae"],
            "--metrics",
            d / "vae.json",
            "--plots",
            d / "plots",
        ),
        (
            "collect",
            "--images",
            tiny_bank,
            "--vae",
            paths["vae"],
            "--episodes",
            "40",
            "--out",
            paths["transitions"],
        ),
        (
            "train-mdn",
            "--transitions",
            paths["transitions"],
            "--vae",
            paths["vae"],
            "--images",
            tiny_bank,
            "--components",
            "4",
            "--hidden",
            "16",
            "--epochs",
            "3",
            "--out",
            paths["mdn"],
            "--metrics",
            d / "mdn.json",
            "--plots",
            d / "plots",
        ),
    ]
    for args in steps:
        result = run(*args)
        assert result.exit_code == 0, (args[0], result.output)
    return paths


@pytest.fixture
def tiny_mdn_args(chain):
    """The arguments of a 2-epoch `train-mdn` on the tiny chain, writing beside `out`."""

    def args(out: Path, *extra: str | Path) -> list[str | Path]:
        return [
            "train-mdn",
            "--transitions",
            chain["transitions"],
            "--vae",
            chain["vae"],
            "--images",
            chain["images"],
            "--components",
            "4",
            "--hidden",
            "16",
            "--epochs",
            "2",
            "--out",
            out,
            "--metrics",
            out.with_suffix(".json"),
            "--plots",
            out.parent / "plots",
            *extra,
        ]

    return args


@pytest.fixture(scope="session")
def controllers(chain) -> dict[str, Path]:
    """Tiny controllers of every source, trained through the CLI on the tiny chain."""
    d, run = chain["dir"], Cli()
    paths = dict(chain)
    for source, episodes in (("real", "30"), ("dream", "40"), ("mixed", "8"), ("baseline", "8")):
        out = d / f"controller-{source}.h5"
        result = run(
            "train-controller",
            "--source",
            source,
            "--episodes",
            episodes,
            "--images",
            chain["images"],
            "--vae",
            chain["vae"],
            "--mdn",
            chain["mdn"],
            "--out",
            out,
            "--metrics",
            d / f"controller-{source}.json",
            "--plots",
            d / "plots",
            "--imagined-per-real",
            "2",
            "--model-epochs",
            "1",
            "--imagine-until",
            "1.0",  # 8 mixed episodes: imagine in all of them after the warm-up
        )
        assert result.exit_code == 0, (source, result.output)
        paths[source] = out
    return paths


@pytest.fixture(scope="session", autouse=True)
def no_test_writes_into_the_repo():
    """A CLI call that forgets an --out or --metrics writes into the repo's own data/; fail
    the session, naming the files, instead of leaving them there unseen."""
    data = Path(__file__).resolve().parents[1] / "data"
    before = {p for p in data.rglob("*") if p.is_file()}
    yield
    made = sorted(str(p) for p in data.rglob("*") if p.is_file() and p not in before)
    assert not made, f"tests wrote into the repo's data/: {made}; give them tmp_path outputs"
