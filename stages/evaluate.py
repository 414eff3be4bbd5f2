"""`wmhri evaluate`: success rate of a controller in the real env (10 runs x 100 episodes)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from stages._options import DeviceOption
from stages._shared import load_controller_for, load_vae_and_bank
from wmhri import artefacts
from wmhri.console import err, out, progress
from wmhri.controller import greedy_policy
from wmhri.env import HRIPickPlaceEnv
from wmhri.errors import GateFailure, UsageError, check_range
from wmhri.evaluation import evaluate_policy
from wmhri.imagination import SOURCES
from wmhri.modelio import resolve_device
from wmhri.plots import save_json
from wmhri.rollout import Observer

SPLITS = {"all": None, "train": 0, "val": 1}


def command(
    source: Annotated[
        str, typer.Option(help=f"Which controller, for the default paths: {', '.join(SOURCES)}.")
    ] = "real",
    runs: Annotated[int, typer.Option(help="Independent runs.")] = 10,
    episodes: Annotated[int, typer.Option(help="Episodes per run.")] = 100,
    split: Annotated[
        str, typer.Option(help="Bank images to show: all, train or val (held out from V).")
    ] = "all",
    seed: Annotated[int, typer.Option(help="Seed of the first run.")] = 1000,
    json_out: Annotated[
        bool, typer.Option("--json", help="Print the results as JSON on stdout instead of a table.")
    ] = False,
    min_success: Annotated[
        float | None, typer.Option(help="Exit non-zero when the success rate is below this.")
    ] = None,
    controller: Annotated[
        Path | None, typer.Option(help="Controller [default: data/controller-<source>.h5].")
    ] = None,
    vae: Annotated[Path, typer.Option(help="Trained V.")] = Path("data/vae.h5"),
    images: Annotated[Path, typer.Option(help="Image bank.")] = Path("data/images.h5"),
    out_path: Annotated[
        Path | None,
        typer.Option(
            "--out", help=("Results JSON [default: data/metrics/evaluate-<source>.json].")
        ),
    ] = None,
    device: DeviceOption = "auto",
) -> None:
    """Run a controller greedily in the real env, as the paper did: success per run."""
    if source not in SOURCES:
        raise UsageError(f"--source must be one of {', '.join(SOURCES)}, got {source!r}")
    if split not in SPLITS:
        raise UsageError(f"--split must be one of {', '.join(SPLITS)}, got {split!r}")
    check_range("--runs", runs, 1)
    check_range("--seed", seed, 0, 2**32 - 1 - runs)
    check_range("--episodes", episodes, 1)
    if min_success is not None:
        check_range("--min-success", min_success, 0.0, 1.0)
    controller = controller or Path(f"data/controller-{source}.h5")
    out_path = out_path or Path(f"data/metrics/evaluate-{source}.json")
    dev = resolve_device(device)
    artefacts.prepare_outputs(out_path)
    v, bank = load_vae_and_bank(vae, images, SPLITS[split], dev)
    q, art = load_controller_for(controller, vae, v)
    result = evaluate_policy(
        greedy_policy(q),
        HRIPickPlaceEnv(image_bank=bank),
        Observer(v, bank.images),
        runs,
        episodes,
        seed,
        bar=lambda it, n: progress(it, n, "evaluate"),
    )
    result |= {"source": art.attrs.get("source"), "split": split}
    save_json(out_path, result)
    if json_out:
        typer.echo(json.dumps(result))
    else:
        _table(result, controller)
    if min_success is not None and result["success_rate"] < min_success:
        err.print(f"wrote {out_path}")
        raise GateFailure(
            f"{controller}: success rate {result['success_rate']:.1%} is below "
            f"--min-success {min_success:.1%}"
        )


def _table(result: dict, controller: Path) -> None:
    table = Table(
        "run",
        "success",
        title=f"{controller}: {result['runs']} runs x "
        f"{result['episodes']} episodes ({result['split']} images)",
    )
    for i, rate in enumerate(result["per_run"]):
        table.add_row(str(i + 1), f"{rate:.0%}")
    table.add_row("mean ± std", f"{result['success_rate']:.1%} ± {result['success_std']:.1%}")
    out.print(table)
    out.print(f"mean return {result['mean_return']:.2f}, mean length {result['mean_length']:.2f}")
