"""`wmhri generate-images`: render (or import) the image bank `images.h5`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from stages._options import TaskOption, choice
from wmhri import artefacts
from wmhri.console import err, progress
from wmhri.errors import UsageError
from wmhri.params import check_options, rule_of
from wmhri.plots import grid, save_png
from wmhri.render import RenderConfig
from wmhri.scenes import CROPS, ROLES, contact_rows, import_folder, split_per_state
from wmhri.styles import renderer
from wmhri.tasks import get_task

DEFAULTS = RenderConfig()


def command(
    per_state: Annotated[int, typer.Option(help="Images rendered per state.")] = 100,
    size: Annotated[int, typer.Option(help="Image height and width in pixels.")] = DEFAULTS.size,
    val_fraction: Annotated[
        float, typer.Option(help="Fraction of each state's images held out for validation.")
    ] = 0.2,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
    task: TaskOption = "pickplace",
    style: Annotated[
        choice(rule_of("images", "style")[1]),
        typer.Option(
            help="render: the default scenes; photo: another camera, layout and objects under "
            "strong nuisance (textures, colour shifts, blur, JPEG), a test of V."
        ),
    ] = "render",
    from_dir: Annotated[
        Path | None,
        typer.Option(
            help="Import real photos from DIR/<state-name>/*.png|*.jpg instead of rendering."
        ),
    ] = None,
    crop: Annotated[
        choice(CROPS),
        typer.Option(help="--from-dir: centre-crop photos to a square, or none (letterbox them)."),
    ] = "center",
    min_per_state: Annotated[
        int, typer.Option(help="--from-dir: fewest photos a state may have.")
    ] = 2,
    role: Annotated[
        choice(ROLES),
        typer.Option(
            help="test: a bank rendered with a seed of its own that only evaluate "
            "may read (the training stages refuse it)."
        ),
    ] = "train",
    out: Annotated[Path, typer.Option(help="Output image bank.")] = Path("data/images.h5"),
    plot: Annotated[Path, typer.Option(help="Contact sheet PNG.")] = Path("data/plots/images.png"),
) -> None:
    """Render randomised scenes of what the task's camera shows (the 12 states of pickplace)
    or import photos into an image bank."""
    check_options("images", per_state=per_state, size=size, val_fraction=val_fraction)
    check_options("", seed=seed)
    if min_per_state < 1:
        raise UsageError(f"--min-per-state must be >= 1, got {min_per_state}")
    artefacts.prepare_outputs(out, plot)
    rng, views = np.random.default_rng(seed), get_task(task).views
    names = [v.name for v in views]
    if from_dir is not None:
        images, states = import_folder(from_dir, size, crop, min_per_state, tuple(names))
    else:
        draw = renderer(style, size)
        states = np.repeat(np.arange(len(views)), per_state)
        images = np.stack(
            [draw.render(views[s], rng) for s in progress(states, len(states), "rendering")]
        )
    split = split_per_state(states, val_fraction, rng)
    params = {
        "per_state": per_state,
        "size": size,
        "val_fraction": val_fraction,
        "seed": seed,
        "style": None if from_dir else style,
        "from_dir": str(from_dir) if from_dir else None,
        "crop": crop if from_dir else None,
        "role": role,
        "task": task,
    }
    artefacts.write(
        out,
        "images",
        {"images": images, "state": states, "split": split, "state_names": np.array(names)},
        params=params,
        attrs={"role": role, "task": task},
    )
    save_png(plot, grid(contact_rows(images, states, 8), names))
    err.print(
        f"wrote {out} ({role} bank, {len(images)} images, {int(split.sum())} validation) and {plot}"
    )
