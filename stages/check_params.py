"""`wmhri check-params`: validate params.yaml before `dvc repro` runs any stage."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from wmhri.console import err
from wmhri.errors import UsageError, WmhriError
from wmhri.params import load_params

PIPELINE_M = "data/mdn.h5"  # where dvc.yaml's train-mdn writes M (train-mdn's default --out)


def command(
    path: Annotated[Path, typer.Argument(help="Parameter file.")] = Path("params.yaml"),
) -> None:
    """Check every key of a params file: present, of the right type, in range; and every
    controller source's settings as train-controller checks them (a mixed run that would
    never imagine; with mdn.arch rnn, the sources reading M's h depending on it)."""
    from wmhri.learn import check_source_params  # torch: only once the keys are valid

    p = load_params(path)
    try:
        check_source_params(path, p, PIPELINE_M)
    except UsageError as exc:  # a params file's fault here, not the command line's
        raise WmhriError(str(exc)) from None
    err.print(f"{path}: ok")
