"""`wmhri check-params`: validate params.yaml before `dvc repro` runs any stage."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from wmhri.console import err
from wmhri.params import load_params


def command(
    path: Annotated[Path, typer.Argument(help="Parameter file.")] = Path("params.yaml"),
) -> None:
    """Check every key of a params file: present, of the right type, in range."""
    load_params(path)
    err.print(f"{path}: ok")
