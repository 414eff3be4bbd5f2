"""Shared fixtures: a tiny image bank and a CLI runner that captures stderr separately."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from wmhri.cli import app


class Cli:
    """Invoke `wmhri` in-process; returns the click Result (stdout, stderr, exit_code)."""

    def __init__(self) -> None:
        self.runner = CliRunner()

    def __call__(self, *args: str | Path):
        return self.runner.invoke(app, [str(a) for a in args])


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
