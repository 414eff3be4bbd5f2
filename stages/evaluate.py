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
from wmhri.errors import GateFailure, UsageError, check_range
from wmhri.evaluation import evaluate_on_bank
from wmhri.imagination import SOURCES
from wmhri.modelio import resolve_device
from wmhri.plots import save_json

SPLITS = {"all": None, "train": 0, "val": 1}


def command(
    source: Annotated[
        str, typer.Option(help=f"Which controller, for the default paths: {', '.join(SOURCES)}.")
    ] = "real",
    train_seed: Annotated[
        int, typer.Option(help="The controller's training seed, for the default paths.")
    ] = 0,
    runs: Annotated[int, typer.Option(help="Independent runs.")] = 10,
    episodes: Annotated[int, typer.Option(help="Episodes per run.")] = 100,
    split: Annotated[
        str, typer.Option(help="Images of --images to show: all, train or val.")
    ] = "all",
    seed: Annotated[int, typer.Option(help="Seed of the first run.")] = 5000,
    json_out: Annotated[
        bool, typer.Option("--json", help="Print the results as JSON on stdout instead of a table.")
    ] = False,
    min_success: Annotated[
        float | None, typer.Option(help="Exit non-zero when the success rate is below this.")
    ] = None,
    controller: Annotated[
        Path | None,
        typer.Option(help="Controller [default: data/controllers/<source>-<train-seed>.h5]."),
    ] = None,
    vae: Annotated[Path, typer.Option(help="Trained V.")] = Path("data/vae.h5"),
    images: Annotated[
        Path, typer.Option(help="Bank the env shows: the test bank, which no stage trained on.")
    ] = Path("data/test-images.h5"),
    own_images: Annotated[
        Path | None,
        typer.Option(help="Also evaluate on this bank (the training bank) and report it beside."),
    ] = None,
    out_path: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Results JSON [default: data/metrics/evaluate/<source>-<train-seed>.json].",
        ),
    ] = None,
    device: DeviceOption = "auto",
) -> None:
    """Run a controller greedily in the real env, as the paper did: success per run, on the
    test bank (and on the training bank beside it), and its exact policy accuracy."""
    if source not in SOURCES:
        raise UsageError(f"--source must be one of {', '.join(SOURCES)}, got {source!r}")
    if split not in SPLITS:
        raise UsageError(f"--split must be one of {', '.join(SPLITS)}, got {split!r}")
    check_range("--runs", runs, 1)
    check_range("--seed", seed, 0, 2**32 - 1 - runs)
    check_range("--episodes", episodes, 1)
    if min_success is not None:
        check_range("--min-success", min_success, 0.0, 1.0)
    controller = controller or Path(f"data/controllers/{source}-{train_seed}.h5")
    out_path = out_path or Path(f"data/metrics/evaluate/{source}-{train_seed}.json")
    dev = resolve_device(device)
    artefacts.prepare_outputs(out_path)
    v, bank = load_vae_and_bank(vae, images, SPLITS[split], dev, test_bank_ok=True)
    q, art = load_controller_for(controller, vae, v)
    policy = greedy_policy(q)
    bar = lambda it, n: progress(it, n, "evaluate")  # noqa: E731
    result = evaluate_on_bank(policy, v, bank, runs, episodes, seed, bar)
    result |= {"bank": bank.role, "images": str(images), "split": split}
    if own_images is not None:
        _, own = load_vae_and_bank(vae, own_images, None, dev, test_bank_ok=True)
        own_result = evaluate_on_bank(policy, v, own, runs, episodes, seed)
        keep = ("success_rate", "success_std", "policy_accuracy")
        result["own_bank"] = {k: own_result[k] for k in keep} | {"images": str(own_images)}
    result |= {
        "source": art.attrs.get("source"),
        "train_seed": art.params.get("seed"),
        "controller": str(controller),
    }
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
        f"{result['episodes']} episodes ({result['bank']} bank, {result['split']} images)",
    )
    for i, rate in enumerate(result["per_run"]):
        table.add_row(str(i + 1), f"{rate:.0%}")
    table.add_row("mean ± std", f"{result['success_rate']:.1%} ± {result['success_std']:.1%}")
    out.print(table)
    out.print(
        f"mean return {result['mean_return']:.2f}, mean length {result['mean_length']:.2f}, "
        f"policy accuracy {result['policy_accuracy']:.1%} of the bank's images"
    )
    if "own_bank" in result:
        o = result["own_bank"]
        out.print(
            f"training bank: success {o['success_rate']:.1%}, policy accuracy "
            f"{o['policy_accuracy']:.1%}"
        )
