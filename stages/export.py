"""`wmhri export --format minari DIR`: the recorded transitions as a Minari dataset."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from stages._options import choice
from wmhri import artefacts
from wmhri.console import err
from wmhri.env import ImageBank
from wmhri.errors import WmhriError
from wmhri.export import export_minari

FORMATS = ("minari",)


def command(
    folder: Annotated[Path, typer.Argument(help="Datasets root folder to write into.")],
    format: Annotated[choice(FORMATS), typer.Option(help="Dataset format.")] = "minari",
    dataset_id: Annotated[
        str, typer.Option(help="Minari dataset id, namespace/name-vN.")
    ] = "wmhri/pickplace-v0",
    transitions: Annotated[Path, typer.Option(help="Recorded transitions (collect).")] = Path(
        "data/transitions.h5"
    ),
    images: Annotated[Path, typer.Option(help="The image bank collect showed.")] = Path(
        "data/images.h5"
    ),
) -> None:
    """Export recorded transitions (images, actions, rewards, terminations, truncations;
    V's latents and the bank's image indices as infos) for offline-RL tools."""
    target = folder / dataset_id
    if target.exists():
        raise WmhriError(f"{target}: exists already; remove it or give another --dataset-id")
    tr = artefacts.read(transitions, "transitions")
    bank = ImageBank.load(images)
    recorded = [i for i in tr.inputs if i.get("role") == "images"]
    if recorded and recorded[0].get("sha256") != artefacts.sha256(images):
        raise WmhriError(f"{transitions} was not collected on {images}; give the bank it showed")
    dataset = export_minari(
        tr.data, bank.images, folder, dataset_id, algorithm_name=tr.params.get("policy")
    )
    err.print(
        f"wrote {target}: {dataset.total_episodes} episodes, {dataset.total_steps} steps "
        f"(load with MINARI_DATASETS_PATH={folder} and minari.load_dataset('{dataset_id}'))"
    )
