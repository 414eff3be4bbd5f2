"""`wmhri report`: every seed's evaluation and learning curve -> results.json, .md and .png."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from wmhri import artefacts
from wmhri.console import err, out
from wmhri.errors import GateFailure, WmhriError
from wmhri.params import load_params
from wmhri.plots import line_chart, save_json, save_png, save_text
from wmhri.report import SeedRun, build, curve_bands, markdown

REPORT_SEED = 0  # the bootstrap's resampling; fixed, so a rerun writes the same bytes


def command(
    params: Annotated[
        Path, typer.Option(help="Params file: seeds, sources, collect policy and targets.")
    ] = Path("params.yaml"),
    evaluations: Annotated[
        Path, typer.Option(help="Folder of evaluate's <source>-<seed>.json.")
    ] = Path("data/metrics/evaluate"),
    controllers: Annotated[
        Path, typer.Option(help="Folder of train-controller's <source>-<seed>.json.")
    ] = Path("data/metrics/controllers"),
    collect_metrics: Annotated[
        Path, typer.Option(help="collect's metrics: the real data M learnt from.")
    ] = Path("data/metrics/collect.json"),
    curves: Annotated[
        Path, typer.Option(help="Folder of the learning curves <source>-<seed>.csv.")
    ] = Path("data/plots/controllers"),
    out_path: Annotated[Path, typer.Option("--out", help="Results JSON.")] = Path(
        "data/metrics/results.json"
    ),
    table: Annotated[Path, typer.Option(help="Results table (Markdown).")] = Path(
        "data/results.md"
    ),
    plot: Annotated[Path, typer.Option(help="Learning curves PNG.")] = Path(
        "data/plots/results.png"
    ),
    check: Annotated[
        bool,
        typer.Option(
            "--check", help="Exit 1, one line per target missed, when a target is missed."
        ),
    ] = False,
) -> None:
    """Sum up the controllers over their seeds: mean, std, 95% interval, targets."""
    p = load_params(params)
    artefacts.prepare_outputs(out_path, table, plot)
    rng = np.random.default_rng(REPORT_SEED)
    runs = {
        source: [_seed_run(source, s, evaluations, controllers, curves) for s in p["seeds"]]
        for source in p["controller"]["sources"]
    }
    collect = _json(collect_metrics)
    results = build(p, runs, rng, collect, _model_data(Path(p["mdn"]["transitions"])))
    failures = results["missed"]
    save_json(out_path, results)
    text = markdown(results)
    save_text(table, text)
    bands = {name: curve_bands([r.curve for r in rs], rng) for name, rs in runs.items()}
    save_png(
        plot,
        line_chart(
            bands,
            f"success over the last 20 episodes: mean and 95% band over {len(p['seeds'])} seeds",
            "training episode (imagined ones for dream)",
            "success",
        ),
    )
    out.print(text)
    err.print(f"wrote {out_path}, {table} and {plot}")
    if check and failures:
        for line in failures:
            err.print(line)
        raise GateFailure(f"{len(failures)} target(s) missed (see above); results written")


def _model_data(transitions: Path) -> dict | None:
    """The real data M learnt from when it is not collect's alone: recollect (iterate's last
    round) writes its totals beside its transitions; collect writes its own elsewhere."""
    beside = transitions.with_suffix(".json")
    if not beside.is_file():
        return None
    totals = _json(beside)
    if not {"episodes", "real_steps"} <= set(totals):
        raise WmhriError(f"{beside}: has no episodes and real_steps; rerun iterate (or recollect)")
    return totals


def _json(path: Path) -> dict:
    if not path.is_file():
        raise WmhriError(f"{path}: missing; run collect first (dvc repro)")
    try:
        return json.loads(path.read_text())
    except ValueError:
        raise WmhriError(f"{path}: not valid JSON; rerun collect") from None


def _seed_run(source: str, seed: int, evaluations: Path, controllers: Path, curves: Path):
    name = f"{source}-{seed}"
    paths = (controllers / f"{name}.json", evaluations / f"{name}.json", curves / f"{name}.csv")
    for path in paths:
        if not path.is_file():
            raise WmhriError(
                f"{path}: missing; train and evaluate {source} with seed {seed} first "
                f"(dvc repro, or train-controller and evaluate --source {source})"
            )
    try:
        train, evaluation = (json.loads(path.read_text()) for path in paths[:2])
        curve = np.loadtxt(paths[2], delimiter=",", skiprows=1, ndmin=2)
    except (ValueError, OSError) as exc:
        raise WmhriError(
            f"{name}: a metrics file cannot be read ({exc}); rerun its stage"
        ) from None
    if evaluation.get("train_seed") != seed or train.get("seed") != seed:
        raise WmhriError(
            f"{paths[1]}: was made from a controller of another seed; rerun evaluate for {name}"
        )
    return SeedRun(seed, train, evaluation, curve)
