"""`wmhri recollect`: collect again with a trained C, adding to earlier transitions.

World Models' iterative procedure: where the first collector (no memory, no model) cannot
reach what M must learn, the C that M taught acts in the real env (greedy, with `--epsilon`
random actions; through its M's h when it has memory), and its transitions are appended to
the earlier ones, so train-mdn learns from all of them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from stages._mdn import load_transitions_for, memory_model_for
from stages._options import DeviceOption
from stages._shared import check_task, load_controller_for, load_vae_and_bank
from wmhri import artefacts
from wmhri.console import err, progress
from wmhri.controller import greedy_policy
from wmhri.env import HRIEnv
from wmhri.errors import UsageError
from wmhri.params import check_options
from wmhri.plots import save_json
from wmhri.rollout import Observer, RecurrentObserver, run_episodes
from wmhri.runtime import resolve_device, seed_everything, set_threads
from wmhri.task import N_ACTIONS
from wmhri.tasks import get_task


def command(
    controller: Annotated[Path, typer.Option(help="The C that acts (train-controller).")],
    transitions: Annotated[
        Path, typer.Option(help="Earlier transitions (collect, or an earlier recollect).")
    ] = Path("data/transitions.h5"),
    out_path: Annotated[
        Path, typer.Option("--out", help="All transitions, the earlier ones first.")
    ] = Path("data/transitions-2.h5"),
    episodes: Annotated[int, typer.Option(help="New real episodes.")] = 1000,
    epsilon: Annotated[float, typer.Option(help="Random-action probability.")] = 0.1,
    images: Annotated[Path, typer.Option(help="Image bank.")] = Path("data/images.h5"),
    vae: Annotated[Path, typer.Option(help="Trained V.")] = Path("data/vae.h5"),
    mdn: Annotated[Path, typer.Option(help="C's rnn M, when C reads h.")] = Path("data/mdn.h5"),
    seed: Annotated[int, typer.Option(help="Random seed.")] = 1,
    device: DeviceOption = "auto",
) -> None:
    """Act with a trained C in the real env and append what it saw to earlier transitions."""
    check_options("collect", episodes=episodes, epsilon=epsilon)
    check_options("", seed=seed)
    if out_path == transitions:
        raise UsageError("--out must differ from --transitions (which it extends)")
    dev = resolve_device(device)
    artefacts.prepare_outputs(out_path, out_path.with_suffix(".json"))
    v, bank = load_vae_and_bank(vae, images, device=dev)
    old = load_transitions_for(transitions, vae, v)
    check_task(old, transitions, bank.task, f"recollect with a bank of task {bank.task}")
    q, observer = _actor(controller, mdn, vae, v, bank)
    set_threads()
    seed_everything(seed)
    rng, act = np.random.default_rng([seed, 1]), greedy_policy(q)

    def choose(x: np.ndarray, state: int, episode: int) -> int:
        return int(rng.integers(N_ACTIONS)) if rng.random() < epsilon else act(x)

    env, task = HRIEnv(task=bank.task, image_bank=bank), get_task(bank.task)
    bar = lambda it, n: progress(it, n, "recollect")  # noqa: E731
    rec = run_episodes(env, observer, choose, episodes, seed, bar=bar)
    new = {k: a[:, : v.cfg.latent] if a.ndim == 2 else a for k, a in rec.arrays().items()}
    data = _appended(old.data, new | {"coverage": rec.coverage(task.n_states)})  # z, not h
    params = {"episodes": episodes, "epsilon": epsilon, "seed": seed, "task": bank.task}
    roles = {"images": images, "vae": vae, "controller": controller, "appended": transitions}
    attrs = {"success_rate": float(np.mean(rec.successes)), "task": bank.task}
    inputs = artefacts.provenance(roles)
    artefacts.write(out_path, "transitions", data, params=params, inputs=inputs, attrs=attrs)
    total = {"episodes": int(data["episode"].max()) + 1, "real_steps": len(data["action"])}
    save_json(out_path.with_suffix(".json"), {**total, "new_episodes": episodes, **attrs})
    err.print(
        f"wrote {out_path}: {len(old['action'])} earlier + {len(rec.columns['action'])} new "
        f"transitions; C succeeded in {attrs['success_rate']:.1%} of its episodes"
    )


def _actor(controller: Path, mdn: Path, vae: Path, v, bank):
    """C and what it reads: V's latents, and with memory the h of its rnn M."""
    q, art = load_controller_for(controller, vae, v)
    check_task(art, controller, bank.task, "give a C trained on this task")
    observer, m = Observer(v, bank.images), memory_model_for(art, controller, mdn, vae, v, {})
    return q, observer if m is None else RecurrentObserver(observer, m)


def _appended(old: dict, new: dict) -> dict:
    """`new` after `old`, its episodes numbered on from the last of `old`."""
    out = {k: np.concatenate([old[k], new[k]]) for k in new if k != "coverage"}
    out["episode"][len(old["episode"]) :] += int(old["episode"].max()) + 1
    return out | {"coverage": old["coverage"] + new["coverage"]}
