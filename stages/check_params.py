"""`wmhri check-params`: validate params.yaml before `dvc repro` runs any stage."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from wmhri.console import err
from wmhri.errors import WmhriError
from wmhri.params import load_params
from wmhri.sources import READS_M

PIPELINE_M = "data/mdn.h5"  # where dvc.yaml's train-mdn writes M (train-mdn's default --out)


def command(
    path: Annotated[Path, typer.Argument(help="Parameter file.")] = Path("params.yaml"),
) -> None:
    """Check every key of a params file: present, of the right type, in range; and, with
    mdn.arch rnn, that the sources reading M's h depend on it."""
    p = load_params(path)
    if p["mdn"]["arch"] == "rnn":
        for source in READS_M:
            needs = p["controller"]["sources"][source]["needs"]
            if Path(needs) != Path(PIPELINE_M):
                raise WmhriError(
                    f"{path}: with mdn.arch rnn the {source} source reads M's h, but "
                    f"controller.sources.{source}.needs is {needs}; set it to {PIPELINE_M} "
                    f"so DVC trains M first (dvc exp run -S "
                    f"controller.sources.{source}.needs={PIPELINE_M})"
                )
    err.print(f"{path}: ok")
