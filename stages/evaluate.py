"""`wmhri evaluate`: success rate of a controller in the real env (10 runs x 100 episodes)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import torch
import typer
from rich.table import Table

from stages._mdn import load_mdn_for, memory_model_for
from stages._options import DeviceOption, choice, on_command_line
from stages._shared import check_task, load_controller_for, load_vae_and_bank
from wmhri import artefacts
from wmhri.console import err, out, progress
from wmhri.controller import greedy_policy
from wmhri.errors import GateFailure, UsageError, check_range
from wmhri.evaluation import evaluate_on_bank
from wmhri.imagination import REWARD_KINDS
from wmhri.params import check_options, load_params
from wmhri.planning import PlanConfig, planning_policy
from wmhri.plots import save_json
from wmhri.rnn import WithState
from wmhri.rollout import Observer, RecurrentObserver
from wmhri.runtime import resolve_device
from wmhri.sources import SOURCES

SPLITS = {"all": None, "train": 0, "val": 1}
PLAN_SOURCES = ("all", *SOURCES)
MAX_PLAN_ROWS = 2**20  # model rows at the deepest planning level, per decision


def command(
    ctx: typer.Context,
    source: Annotated[
        choice(SOURCES), typer.Option(help="Which controller, for the default paths.")
    ] = "real",
    train_seed: Annotated[
        int, typer.Option(help="The controller's training seed, for the default paths.")
    ] = 0,
    runs: Annotated[int, typer.Option(help="Independent runs.")] = 10,
    episodes: Annotated[int, typer.Option(help="Episodes per run.")] = 100,
    split: Annotated[choice(SPLITS), typer.Option(help="Images of --images to show.")] = "all",
    seed: Annotated[int, typer.Option(help="Seed of the first run.")] = 5000,
    params: Annotated[
        Path | None,
        typer.Option(
            help="Evaluate every source in this params file's `controller.sources` for every "
            "seed in its `seeds`, at the default paths, in one process (as dvc.yaml does); "
            "options not given on the command line come from its `evaluate` section."
        ),
    ] = None,
    json_out: Annotated[
        bool, typer.Option("--json", help="Print the results as JSON on stdout instead of a table.")
    ] = False,
    min_success: Annotated[
        float | None, typer.Option(help="Exit non-zero when a success rate is below this.")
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
    plan: Annotated[
        int,
        typer.Option(
            help="Plan each decision by an expectimax lookahead of this depth in --mdn, with "
            "C's Q-values at the leaves (0: act greedily on C alone); in an rnn M the tree "
            "carries M's h, for a C that reads it."
        ),
    ] = 0,
    plan_samples: Annotated[
        int, typer.Option(help="Planning: next latents drawn from M per branch.")
    ] = 8,
    plan_reward: Annotated[
        choice(REWARD_KINDS),
        typer.Option(
            help="Planning: a branch's reward as M's likeliest reward class, or its expected "
            "reward under M's reward head (tells apart branches of one class but other odds)."
        ),
    ] = "class",
    plan_temperature: Annotated[
        float,
        typer.Option(help="Planning: M's sampling temperature (near 0: each likeliest mean)."),
    ] = 1.0,
    plan_source: Annotated[
        choice(PLAN_SOURCES),
        typer.Option(
            help="Planning: plan for the controllers of this source only, the others act on "
            "C alone (all: every one; e.g. dream, where the baseline reads z alone and "
            "cannot plan in an rnn M)."
        ),
    ] = "all",
    mdn: Annotated[Path, typer.Option(help="Planning: the M to plan in.")] = Path("data/mdn.h5"),
    device: DeviceOption = "auto",
) -> None:
    """Run controllers greedily in the real env, as the paper did: success per run on the
    test bank (and on the training bank beside it), and the exact policy accuracy."""
    opts = {"runs": runs, "episodes": episodes, "split": split, "seed": seed}
    opts |= {"plan": plan, "plan_samples": plan_samples, "plan_reward": plan_reward}
    opts |= {"plan_temperature": plan_temperature, "plan_source": plan_source}
    jobs, opts = _jobs(ctx, params, (source, train_seed), (controller, out_path), opts)
    # plan_cfg: the planner's depth (0: C alone), samples, reward, temperature and source
    runs, episodes, split, seed, *plan_cfg = _checked(jobs, min_success, **opts)
    paths = [
        (
            controller or Path(f"data/controllers/{src}-{s}.h5"),
            out_path or Path(f"data/metrics/evaluate/{src}-{s}.json"),
        )
        for src, s in jobs
    ]
    dev = resolve_device(device)
    artefacts.prepare_outputs(*(o for _, o in paths))
    v, bank = load_vae_and_bank(vae, images, SPLITS[split], dev, test_bank_ok=True)
    banks = [(bank, Observer(v, bank.images), images)]
    if own_images is not None:
        _, own = load_vae_and_bank(vae, own_images, None, dev, test_bank_ok=True)
        banks.append((own, Observer(v, own.images), own_images))
    loaded, plans_of, model = _planned_jobs(paths, vae, v, mdn, plan_cfg)
    results, below, rnn = [], [], {}
    todo = progress(paths, len(paths), "evaluate") if params else paths
    for (ctrl, out_file), (q, art), plans in zip(todo, loaded, plans_of, strict=True):
        shown = _shown(art, ctrl, banks, (mdn, vae, v), rnn)
        bar = None if params else (lambda it, n: progress(it, n, "evaluate"))
        policy = _policy(q, model, plans, seed)
        result = _evaluate(policy, shown, runs, episodes, seed, bar, deterministic=not plans)
        result |= {"split": split, "source": art.attrs.get("source")}
        result |= {"train_seed": art.params.get("seed"), "controller": str(ctrl)}
        result |= _planned(plans, mdn)
        save_json(out_file, result)
        results.append(result)
        if min_success is not None and result["success_rate"] < min_success:
            below.append(f"{ctrl}: success rate {result['success_rate']:.1%}")
    _show(results, paths, json_out, single=params is None)
    if below:
        err.print(f"wrote {', '.join(str(o) for _, o in paths)}")
        raise GateFailure(f"{'; '.join(below)}: below --min-success {min_success:.1%}")


def _jobs(ctx, params: Path | None, one: tuple, paths: tuple, opts: dict):
    """The (source, seed) pairs to evaluate, and the options with the params file's
    `evaluate` section under those given on the command line."""
    if params is None:
        return [one], opts
    if any(p is not None for p in paths):
        raise UsageError("--params evaluates at the default paths; drop --controller/--out")
    p = load_params(params)
    opts |= {k: v for k, v in p["evaluate"].items() if not on_command_line(ctx, k)}
    return [(src, s) for src in p["controller"]["sources"] for s in p["seeds"]], opts


def _planned_jobs(paths: list, vae: Path, v, mdn: Path, plan_cfg: tuple):
    """Every C, its planner's settings (or None) and M to plan in (None when no C plans),
    all before any C is evaluated, so a C that cannot plan is refused with nothing written
    and M is loaded only when some C plans in it."""
    loaded = [load_controller_for(ctrl, vae, v) for ctrl, _ in paths]
    plans_of = [_plans_for(art, *plan_cfg) for _, art in loaded]
    model = _planning_model(mdn, vae, v) if any(plans_of) else None
    for (ctrl, _), (_, art), plans in zip(paths, loaded, plans_of, strict=True):
        if plans:
            _check_plan(model, art, ctrl, mdn)
    return loaded, plans_of, model


def _planning_model(mdn: Path, vae: Path, v):
    """M to plan in: the MLP M over z, or an rnn M as dynamics over [z, h] (`WithState`),
    for a C that reads that M's h."""
    model = load_mdn_for(mdn, vae, v)[0]
    return WithState(model) if hasattr(model, "advance") else model


def _check_plan(model, art, ctrl: Path, mdn: Path) -> None:
    """A planner in an rnn M values its leaves [z', h'] with C: C must read that h."""
    if isinstance(model, WithState) and not art.attrs.get("memory", 0):
        raise UsageError(
            f"--plan in the rnn M {mdn} needs a C that reads its h; {ctrl} reads z alone "
            "(train-controller --arch rnn, or plan in an mlp M)"
        )


def _shown(art, ctrl: Path, banks: list, m: tuple, cache: dict) -> list:
    """The banks, each with the observer C reads: with memory, V's latent and the h of
    the recurrent M it was trained with (`m` = mdn, vae, V; loaded once into `cache`)."""
    for bank, _, images in banks:
        check_task(art, ctrl, bank.task, f"evaluate it on a bank of its task, not {images}")
    rnn = memory_model_for(art, ctrl, *m, cache)
    return banks if rnn is None else [(b, RecurrentObserver(o, rnn), p) for b, o, p in banks]


def _plans_for(art, depth: int, samples: int, reward: str, temperature: float, source: str):
    """(depth, samples, reward, temperature) when this C plans, None when it acts alone: no
    --plan, or --plan-source names another source."""
    if not depth or source not in ("all", art.attrs.get("source")):
        return None
    return depth, samples, reward, temperature


def _policy(q, model, plans: tuple | None, seed: int):
    """C's greedy policy, or with `plans` an expectimax planner in `model` over C's values."""
    if plans is None:
        return greedy_policy(q)
    depth, samples, reward, temperature = plans
    cfg = PlanConfig(depth, samples, q.cfg.gamma, temperature, reward)
    return planning_policy(model, q, cfg, torch.Generator().manual_seed(seed))


def _planned(plans: tuple | None, mdn: Path) -> dict:
    if plans is None:
        return {}
    keys = ("depth", "samples", "reward", "temperature")
    return {"plan": dict(zip(keys, plans, strict=True)) | {"mdn": str(mdn)}}


def _checked(
    jobs, min_success, runs, episodes, split, seed, plan, plan_samples, plan_reward,
    plan_temperature, plan_source,
):  # fmt: skip
    """The options' values, each checked (a `UsageError` names the first bad one)."""
    for src, _ in jobs:
        if src not in SOURCES:
            raise UsageError(f"--source must be one of {', '.join(SOURCES)}, got {src!r}")
    check_options("evaluate", split=split, runs=runs, episodes=episodes, seed=seed)
    check_options("evaluate", plan=plan, plan_samples=plan_samples, plan_reward=plan_reward)
    check_options("evaluate", plan_temperature=plan_temperature, plan_source=plan_source)
    if (4 * plan_samples) ** plan > MAX_PLAN_ROWS:
        raise UsageError(
            f"--plan {plan} --plan-samples {plan_samples} steps (4 x {plan_samples})^{plan} "
            f"rows of M per decision, over {MAX_PLAN_ROWS:,}; lower either"
        )
    check_range("--seed", seed, 0, 2**32 - 1 - runs)  # run r is seeded seed + r
    if min_success is not None:
        check_range("--min-success", min_success, 0.0, 1.0)
    return (
        runs,
        episodes,
        split,
        seed,
        plan,
        plan_samples,
        plan_reward,
        plan_temperature,
        plan_source,
    )


def _evaluate(policy, banks, runs, episodes, seed, bar=None, deterministic=True) -> dict:
    """The protocol on the first bank; on the others (the training bank) a summary beside."""
    (bank, observer, images), *others = banks
    result = evaluate_on_bank(policy, observer, bank, runs, episodes, seed, bar, deterministic)
    result |= {"bank": bank.role, "images": str(images)}
    for other, other_observer, other_images in others:
        own = evaluate_on_bank(
            policy, other_observer, other, runs, episodes, seed, None, deterministic
        )
        keep = ("success_rate", "success_std", "policy_accuracy")
        result["own_bank"] = {k: own[k] for k in keep} | {"images": str(other_images)}
    return result


def _show(results: list[dict], paths: list, json_out: bool, single: bool) -> None:
    if json_out:
        typer.echo(json.dumps(results[0] if single else results))
    elif single:
        _table(results[0], paths[0][0])
    else:
        for (ctrl, _), r in zip(paths, results, strict=True):
            out.print(
                f"{ctrl}: success {r['success_rate']:.1%}, accuracy {_pct(r['policy_accuracy'])}"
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
        f"policy accuracy {_pct(result['policy_accuracy'])} of the bank's images"
    )
    if "own_bank" in result:
        o = result["own_bank"]
        out.print(
            f"training bank: success {o['success_rate']:.1%}, policy accuracy "
            f"{_pct(o['policy_accuracy'])}"
        )


def _pct(x: float | None) -> str:
    """A fraction as a percentage; None (no image alone says the right action) as n/a."""
    return "n/a (the task hides its state)" if x is None else f"{x:.1%}"
