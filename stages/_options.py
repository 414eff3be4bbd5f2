"""Options several stages share, kept apart from `_shared` so importing one loads no models."""

from __future__ import annotations

from typing import Annotated

import typer

DeviceOption = Annotated[
    str, typer.Option(help="Where the networks run: auto (CUDA when present), cpu or cuda.")
]
