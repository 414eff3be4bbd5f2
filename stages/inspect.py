"""`wmhri inspect FILE`: an artefact's kind, provenance and datasets."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from wmhri import artefacts
from wmhri.console import out


def command(file: Annotated[Path, typer.Argument(help="A wmhri HDF5 artefact.")]) -> None:
    """Print an artefact's kind, provenance and datasets (and V's health check, or what M
    would teach a dream-trained C)."""
    attrs, rows = artefacts.describe(file)
    meta = Table(title=str(file), show_header=False)
    for key in ("kind", "schema_version", "wmhri_version"):
        meta.add_row(key, str(attrs.get(key)))
    for key in ("task", "arch", "memory"):  # what it was made for (absent: pickplace, mlp)
        if key in attrs:
            meta.add_row(key, str(attrs[key]))
    meta.add_row("params", json.dumps(attrs.get("params", {})))
    for item in attrs.get("inputs", []):
        meta.add_row(
            f"input {item.get('role', '')}",
            f"{item.get('path')}  sha256 {str(item.get('sha256'))[:12]}",
        )
    copies = (attrs.get("config") or {}).get("copies") if attrs.get("kind") == "vae" else None
    if copies:  # V reads images through test-time copies (vae.copies)
        meta.add_row("reads", f"each image and {copies} fixed jittered copies, averaged")
    health = attrs.get("health")
    if isinstance(health, dict):  # V's health check (train-vae)
        meta.add_row("state probe", f"{health.get('probe_accuracy', float('nan')):.1%}")
        for true, pred, frac in health.get("confusions", []):
            meta.add_row("confused", f"{true} read as {pred} ({frac:.0%})")
        if health.get("warning"):
            meta.add_row("warning", str(health["warning"]))
    policy = attrs.get("model_policy")
    if isinstance(policy, dict) and policy.get("margin_state"):  # M's (train-mdn)
        meta.add_row(
            "M's own policy",
            f"success {policy['success']:.1%}, smallest margin {policy['margin']:.2f} at "
            f"{policy['margin_state']} (against {policy['margin_action']})",
        )
    table = Table("dataset", "shape", "dtype")
    for row in rows:
        table.add_row(*row)
    out.print(meta)
    out.print(table)
