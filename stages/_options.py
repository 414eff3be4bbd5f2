"""Options several stages share, kept apart from `_shared` so importing one loads no models."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Annotated, Any, Literal

import typer

from wmhri.runtime import DEVICES
from wmhri.tasks import TASKS


def choice(values: Iterable[str]) -> Any:
    """An option type that takes one of `values`: `--help` lists them, and any other
    value is a usage error naming them (typer turns a `Literal` into a click choice)."""
    return Literal[tuple(values)]


DeviceOption = Annotated[
    choice(DEVICES),
    typer.Option(help="Where the networks run: auto (CUDA when present), cpu or cuda."),
]


TaskOption = Annotated[
    choice(TASKS),
    typer.Option(
        help="The task (wmhri/tasks): pickplace, the paper's; memory, whose request is gone "
        "from the frame on which the robot acts; sequence, an order shown, then asked for."
    ),
]


def on_command_line(ctx: typer.Context, name: str) -> bool:
    """Whether option `name` was given on the command line (not left at its default)."""
    source = ctx.get_parameter_source(name)
    return source is not None and source.name == "COMMANDLINE"
