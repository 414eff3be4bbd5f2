"""`wmhri train-mdn`: fit M (MDN + reward + termination) on recorded transitions."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from stages._mdn import load_transitions_for
from stages._options import DeviceOption, choice
from stages._shared import check_task, latent_landmarks, load_vae_and_bank
from wmhri import artefacts, checkpoints
from wmhri.console import err
from wmhri.errors import UsageError
from wmhri.learn_model import FITS_ON, learn_world_model
from wmhri.model import RESAMPLES, UNCERTAINTIES, MDNConfig
from wmhri.params import check_options
from wmhri.plots import save_csv, save_json
from wmhri.rnn import ARCHS, RNNConfig
from wmhri.runtime import resolve_device, seed_everything, set_threads
from wmhri.tasks import get_task
from wmhri.training import FitConfig

D = MDNConfig()


def command(
    transitions: Annotated[Path, typer.Option(help="Recorded transitions (collect).")] = Path(
        "data/transitions.h5"
    ),
    vae: Annotated[Path, typer.Option(help="The V that encoded them (train-vae).")] = Path(
        "data/vae.h5"
    ),
    images: Annotated[
        Path, typer.Option(help="Image bank, for the state centroids of the fidelity diagnostic.")
    ] = Path("data/images.h5"),
    components: Annotated[int, typer.Option(help="Gaussian mixture components.")] = D.components,
    hidden: Annotated[int, typer.Option(help="Hidden units of each MLP.")] = D.hidden,
    epochs: Annotated[
        int, typer.Option(help="Training epochs (the best held-out epoch is kept).")
    ] = 80,
    batch_size: Annotated[int, typer.Option(help="Minibatch size.")] = 64,
    lr: Annotated[float, typer.Option(help="Adam learning rate.")] = 2e-3,
    val_fraction: Annotated[
        float,
        typer.Option(help="Fraction of episodes held out to choose the epoch and for the metrics."),
    ] = 0.2,
    fit_on: Annotated[
        choice(FITS_ON),
        typer.Option(
            help="train: write the M fitted on the training episodes at its best held-out "
            "epoch; all: then fit M again, from new weights, on every episode (held-out ones "
            "too) for that many epochs and write that one, so a rare episode is not lost to "
            "the split (about twice the training; the metrics, the stored diagnostics and the "
            "health check stay the held-out fit's)."
        ),
    ] = "train",
    balance: Annotated[
        float,
        typer.Option(
            help="Weigh the reward head's classes by frequency ** -BALANCE among the steps "
            "fitted (0: every step alike, the paper's loss; 1: each reward class alike), so "
            "the rare +5 of a finished task is not drowned by the steps that pay nothing."
        ),
    ] = 0.0,
    ensemble: Annotated[
        int,
        typer.Option(
            help="Members: 1 trains one M; more train an ensemble, each on its own bootstrap "
            "resample (see --resample), whose disagreement `step` returns (held-out "
            "calibration in the metrics). With --arch rnn: members on whole episodes, C reads "
            "every member's h, and each imagined step comes from one member drawn per row."
        ),
    ] = D.ensemble,
    uncertainty: Annotated[
        choice(UNCERTAINTIES),
        typer.Option(
            help="With --ensemble 2+: ensemble (separate members) or dropout (one M trained "
            "with dropout; its disagreement over --ensemble MC-dropout masks per step)."
        ),
    ] = D.uncertainty,
    dropout: Annotated[
        float, typer.Option(help="--uncertainty dropout: probability a hidden unit is dropped.")
    ] = D.dropout,
    resample: Annotated[
        choice(RESAMPLES),
        typer.Option(
            help="--ensemble 2+ with --uncertainty ensemble, either arch: each member fits its "
            "own bootstrap resample, or none: all of the data in one minibatch order (as deep "
            "ensembles do; members differ by their initial weights and their own draws from "
            "V's posterior). Ignored otherwise (a dropout M always fits all of the data)."
        ),
    ] = D.resample,
    arch: Annotated[
        choice(ARCHS),
        typer.Option(
            help="mlp: M on (z, a), the paper's; rnn: an MDN-RNN (a GRU over whole episodes) "
            "whose state h C reads beside z, for tasks whose frame hides what to do."
        ),
    ] = "mlp",
    rnn_state: Annotated[
        int, typer.Option(help="rnn: size of the GRU state h (what C reads beside z).")
    ] = RNNConfig.state,
    min_any_action: Annotated[
        float,
        typer.Option(
            help="Health check: warn when the reward head's accuracy over every action at "
            "the held-out steps (reward_any_action in the metrics) is below this."
        ),
    ] = 0.9,
    min_margin: Annotated[
        float,
        typer.Option(
            help="Health check: warn when, in the MDP M implies over V's state centroids "
            "(model_policy in the metrics, gamma 0.9), some state's right action is worth "
            "less than this above the best wrong one: what a C trained only in M may get "
            "wrong."
        ),
    ] = 1.5,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
    out: Annotated[Path, typer.Option(help="Output world model.")] = Path("data/mdn.h5"),
    metrics: Annotated[Path, typer.Option(help="Metrics JSON.")] = Path("data/metrics/mdn.json"),
    plots: Annotated[Path, typer.Option(help="Folder for the loss curve.")] = Path("data/plots"),
    device: DeviceOption = "auto",
) -> None:
    """Train the world model M: P(z' | z, a) as a Gaussian mixture, reward and termination."""
    sizes = {"components": components, "hidden": hidden, "batch_size": batch_size}
    check_options(
        "mdn", **sizes, epochs=epochs, lr=lr, val_fraction=val_fraction, ensemble=ensemble
    )
    _check_kind(arch, rnn_state, uncertainty, dropout, ensemble, resample)
    health = dict(min_any_action=min_any_action, min_margin=min_margin)
    check_options("mdn", **health, fit_on=fit_on, balance=balance)
    check_options("", seed=seed)
    dev = resolve_device(device)
    artefacts.prepare_outputs(out, metrics, plots / "mdn_loss.csv")
    v, bank = load_vae_and_bank(vae, images, device=dev)
    tr = load_transitions_for(transitions, vae, v)
    check_task(tr, transitions, bank.task, f"collect again with --images {images}")
    set_threads()
    gen, rng = seed_everything(seed), np.random.default_rng(seed)
    kind = dict(ensemble=ensemble, uncertainty=uncertainty, dropout=dropout, resample=resample)
    cfg = MDNConfig(v.cfg.latent, components, hidden, **kind)
    if arch == "rnn":
        cfg = RNNConfig(
            v.cfg.latent, components, hidden, rnn_state, members=ensemble, resample=resample
        )
    centroids = latent_landmarks(bank, v)[0]  # for the diagnostic only
    fit_cfg, task = FitConfig(epochs, batch_size, lr), get_task(bank.task)
    fit = dict(epochs=epochs, lr=lr, val_fraction=val_fraction, fit_on=fit_on, seed=seed)
    fit |= dict(balance=balance)
    split = (val_fraction, centroids, gen, rng, dev, task)
    m = learn_world_model(tr.data, cfg, fit_cfg, *split, fit_on=fit_on, balance=balance)
    params = sizes | fit | kind | dict(arch=arch, rnn_state=rnn_state)
    data = {"centroids": centroids, "initial_latents": m.initial, "loss_curve": m.curve}
    inputs = {"transitions": transitions, "vae": vae, "images": images}
    diagnostics = {k: m.report[k] for k in ("fidelity", "reward_any_action", "model_policy")}
    attrs = {"task": bank.task, "arch": arch, **diagnostics}  # written before reports trim
    checkpoints.save(out, "mdn", m.model, data, params=params, inputs=inputs, attrs=attrs)
    health = _health(m.report, health, task, arch, tr.params.get("epsilon_floor"))
    _write_reports(m.report, health, metrics, plots, m.curve, {"task": bank.task, "arch": arch})
    err.print(_summary(out, cfg, m.report, balance))
    for line in filter(None, (health["warning"], health["policy_warning"])):
        err.print(f"[yellow]warning: {line}", soft_wrap=True)


def _check_kind(
    arch: str, rnn_state: int, uncertainty: str, dropout: float, members: int, resample: str
) -> None:
    """The arch and the members' kind: an rnn M's members are ensemble ones only."""
    kind = dict(uncertainty=uncertainty, dropout=dropout, resample=resample)
    check_options("mdn", arch=arch, rnn_state=rnn_state, **kind)
    if arch == "rnn" and members > 1 and uncertainty == "dropout":
        raise UsageError(
            "--uncertainty dropout applies to --arch mlp only; an rnn M's --ensemble trains "
            "separate members (--uncertainty ensemble, with --resample bootstrap or none)"
        )


def _health(report: dict, health: dict, task, arch: str, floor: float | None) -> dict:
    """The thresholds in `health` with the warnings they give (empty where M passes)."""
    every, policy = report["reward_any_action"], report["model_policy"]
    warning = any_action_warning(every, health["min_any_action"], task, arch, floor)
    return health | {
        "warning": warning,
        "policy_warning": policy_warning(policy, health["min_margin"], floor),
    }


def _write_reports(report: dict, health: dict, metrics: Path, plots: Path, curve, tags: dict):
    """mdn.json (the held-out report without its per-pair tables, which mdn.h5 keeps), the
    fidelity plot and the loss curve."""
    f = report["fidelity"]
    per_pair = f.pop("tv_per_pair") if f else {}  # kept in mdn.h5, too long for a table
    report["reward_any_action"].pop("per_pair")  # kept in mdn.h5 too
    report["health"] = health
    save_json(metrics, {**report, **tags})
    save_json(plots / "mdn_fidelity.json", [{"pair": k, "tv": v} for k, v in per_pair.items()])
    save_csv(plots / "mdn_loss.csv", ["epoch", "train_loss", "val_loss"], curve)


def any_action_warning(
    every: dict, least: float, task, arch: str, floor: float | None = None
) -> str:
    """A one-line warning with a remedy when M's reward head, asked about every action at
    the held-out steps, is right less often than `least` (empty when it is not); `floor`
    is the exploration the transitions were collected with (collect's --epsilon-floor)."""
    if every["worst_pair"] is None or every["mean"] >= least:
        return ""
    if not task.observable and arch == "mlp":
        remedy = "the task hides its state from one frame: train M with --arch rnn"
    else:
        had = _had(floor)
        remedy = (
            f"its data rarely tries some actions: collect with a higher --epsilon-floor{had}; "
            "0.1 lifted the pickplace rnn M from 87.5 to 99.1% and its dream-trained C from "
            "95.6 to 99.9% in one run, memory's rnn M needed 0.3 (README)"
        )
    return (
        f"M's reward head, asked about every action at the held-out steps, is right on "
        f"{every['mean']:.1%} on average over the (state, action) pairs, below "
        f"--min-any-action {least:.0%} (worst {every['worst_pair']}: {every['worst']:.0%}); "
        f"{remedy}"
    )


def policy_warning(policy: dict | None, least: float, floor: float | None = None) -> str:
    """A one-line warning with a remedy when M's own greedy policy (`wmhri.model_policy`)
    holds some state's right action less than `least` above a wrong one (empty when it
    does not, or where no such policy is computed: an rnn M, a task that hides its state)."""
    if policy is None or policy["margin_state"] is None or policy["margin"] >= least:
        return ""
    had = _had(floor)
    state, rival, gap = policy["margin_state"], policy["margin_action"], abs(policy["margin"])
    if policy["margin"] >= 0:
        how = f"in {state} the right action is worth only {gap:.2f} more than {rival}"
    else:
        how = f"in {state} {rival}, a wrong action, is worth {gap:.2f} more than the right one"
    return (
        f"in the MDP M implies, {how} (--min-margin {least:g}; M's own greedy policy "
        f"succeeds in {policy['success']:.1%}): a C trained only in M may learn to take "
        f"{rival} there; collect with a higher --epsilon-floor{had} so M sees it tried"
    )


def _had(floor: float | None) -> str:
    """The exploration the transitions were collected with, for a remedy's wording."""
    return "" if floor is None else f" (these transitions had {floor:g})"


def _summary(out: Path, cfg, report: dict, balance: float = 0.0) -> str:
    """The line train-mdn ends with: held-out figures, and the TV where it is measured (and
    for an ensemble or MC-dropout M, how well its disagreement ranks the pairs by it)."""
    f, hidden = report["fidelity"], report.get("reward_accuracy_hidden")
    kind = "rnn" if isinstance(cfg, RNNConfig) else "mlp"
    if getattr(cfg, "ensemble", 1) > 1:
        kind += f", {cfg.uncertainty} of {cfg.ensemble}"
    if getattr(cfg, "members", 1) > 1:
        kind += f", ensemble of {cfg.members}"
    members = max(getattr(cfg, "ensemble", 1), getattr(cfg, "members", 1))
    if members > 1 and cfg.resample == "none" and getattr(cfg, "uncertainty", "") != "dropout":
        kind += ", each on all the data"
    if report.get("refit"):
        r = report["refit"]
        kind += f", refit on all {r['episodes']} episodes for {r['epochs']} epochs"
    if balance:
        kind += f", reward classes weighted by frequency ** -{balance:g}"
    line = (
        f"wrote {out} ({kind}): held-out NLL/dim {report['nll_per_dim']:.3f}, reward acc "
        f"{report['reward_accuracy']:.1%}"
    )
    if hidden is not None:
        line += f", {hidden:.1%} on views several states share"
    every = report.get("reward_any_action")
    if every and every["worst_pair"] is not None:
        line += (
            f", {every['mean']:.1%} over every action (worst {every['worst']:.0%} at "
            f"{every['worst_pair']})"
        )
    if f:
        line += (
            f", transition TV mean {f['tv_mean']:.3f} "
            f"(worst {f['tv_worst']:.3f} at {f['worst_pair']})"
        )
    if f and "spread_tv_spearman" in f:
        line += f"; disagreement vs TV by pair: Spearman {f['spread_tv_spearman']:.2f}"
    policy = report.get("model_policy")
    if policy and policy["margin_state"] is not None:  # what a dream-trained C is taught
        line += (
            f"; M's own greedy policy {policy['success']:.1%}, smallest margin "
            f"{policy['margin']:.2f} at {policy['margin_state']}"
        )
    return line
