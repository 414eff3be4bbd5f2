"""`wmhri collect`: run the real env, encode what it shows with V, record transitions."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from stages._options import DeviceOption, TaskOption, choice
from stages._shared import load_vae_and_bank
from wmhri import artefacts
from wmhri.console import err, out, progress
from wmhri.controller import behaviour
from wmhri.env import HRIEnv
from wmhri.params import check_options, rule_of
from wmhri.plots import save_json
from wmhri.rollout import Observer, run_episodes
from wmhri.runtime import resolve_device, seed_everything, set_threads
from wmhri.tasks import Task, get_task

POLICIES = rule_of("collect", "policy")[1]  # one list, params.py's


def command(
    images: Annotated[Path, typer.Option(help="Image bank (generate-images).")] = Path(
        "data/images.h5"
    ),
    vae: Annotated[Path, typer.Option(help="Trained V (train-vae).")] = Path("data/vae.h5"),
    episodes: Annotated[int, typer.Option(help="Episodes to run.")] = 1000,
    policy: Annotated[
        choice(POLICIES),
        typer.Option(
            help="epsilon-greedy is a DQN learning as it "
            "collects (the paper's recipe, label-free); random acts uniformly; oracle-epsilon "
            "acts optimally from the TRUE STATE, a labelled reference only."
        ),
    ] = "epsilon-greedy",
    epsilon: Annotated[
        float, typer.Option(help="Random-action probability of oracle-epsilon.")
    ] = 0.25,
    epsilon_floor: Annotated[
        float,
        typer.Option(
            help="Exploration epsilon-greedy keeps after its decay (0: the paper's recipe). "
            "A task that hides its state needs some: a collector without memory settles on "
            "one guess where the frame is ambiguous, and M never sees the others."
        ),
    ] = 0.0,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
    task: TaskOption = "pickplace",
    out_path: Annotated[Path, typer.Option("--out", help="Output transitions.")] = Path(
        "data/transitions.h5"
    ),
    metrics: Annotated[
        Path | None,
        typer.Option(
            help="Metrics JSON: the real episodes and steps M's data cost [default: "
            "data/metrics/collect.json, or beside --out as <out>.json when --out is given]."
        ),
    ] = None,
    device: DeviceOption = "auto",
) -> None:
    """Record real transitions, each observation encoded by V, for M to learn from."""
    check_options("collect", episodes=episodes, epsilon=epsilon, policy=policy)
    check_options("collect", epsilon_floor=epsilon_floor)
    check_options("", seed=seed)
    dev = resolve_device(device)
    default_out = out_path == Path("data/transitions.h5")
    metrics = metrics or (
        Path("data/metrics/collect.json") if default_out else out_path.with_suffix(".json")
    )
    artefacts.prepare_outputs(out_path, metrics)
    model, bank = load_vae_and_bank(vae, images, device=dev, task=task)
    set_threads()
    seed_everything(seed)
    rng = np.random.default_rng([seed, 1])  # apart from the env's stream (seeded by seed)
    the_task = get_task(task)
    env, observer = HRIEnv(task=the_task, image_bank=bank), Observer(model, bank.images)
    optimal = the_task.optimal_action
    choose, on_step = behaviour(policy, rng, epsilon, observer.dim, dev, optimal, epsilon_floor)
    bar = lambda it, n: progress(it, n, "collect")  # noqa: E731
    rec = run_episodes(env, observer, choose, episodes, seed, on_step, bar=bar)
    data = {**rec.arrays(), "coverage": rec.coverage(the_task.n_states)}
    params = {"episodes": episodes, "policy": policy, "epsilon": epsilon, "seed": seed}
    params |= {"task": task, "epsilon_floor": epsilon_floor}
    inputs = artefacts.provenance({"images": images, "vae": vae})
    attrs = {"success_rate": float(np.mean(rec.successes)), "task": task}
    artefacts.write(out_path, "transitions", data, params=params, inputs=inputs, attrs=attrs)
    seen = int((data["coverage"] > 0).sum())
    summary = {"episodes": episodes, "real_steps": len(data["action"]), "pairs_seen": seen}
    save_json(metrics, {**summary, "policy": policy, **attrs})
    _print_coverage(data["coverage"], the_task)
    err.print(
        f"wrote {out_path}: {len(data['action'])} transitions, "
        f"{seen}/{data['coverage'].size} (state, action) pairs seen"
    )


def _print_coverage(coverage: np.ndarray, task: Task) -> None:
    from rich.table import Table

    table = Table("state", *task.action_names, title="(state, action) pairs seen")
    for name, row in zip(task.state_names, coverage, strict=True):
        table.add_row(name, *[str(v) if v else "[red]0" for v in row])
    out.print(table)
