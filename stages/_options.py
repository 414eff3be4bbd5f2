"""Options several stages share, kept apart from `_shared` so importing one loads no models."""

from __future__ import annotations

from typing import Annotated

import typer

DeviceOption = Annotated[
    str, typer.Option(help="Where the networks run: auto (CUDA when present), cpu or cuda.")
]


def on_command_line(ctx: typer.Context, name: str) -> bool:
    """Whether option `name` was given on the command line (not left at its default)."""
    source = ctx.get_parameter_source(name)
    return source is not None and source.name == "COMMANDLINE"
