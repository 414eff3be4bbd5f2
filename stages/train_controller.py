"""`wmhri train-controller --source real|dream|mixed|baseline`: train C by DQN."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated

import typer

from stages._mdn import known_pairs, load_mdn_for, recorded_transitions
from stages._options import DeviceOption, TaskOption, choice, on_command_line
from stages._shared import check_task, latent_landmarks, load_vae_and_bank
from wmhri import artefacts, checkpoints
from wmhri.console import err, progress
from wmhri.dyna import BAND_NAMES, EXPLORE
from wmhri.errors import UsageError, WmhriError
from wmhri.imagination import REWARD_KINDS
from wmhri.known import KNOWN_RADIUS, OPTIMISM_WHERE
from wmhri.learn import (
    ONLINE_EPOCHS_REAL,
    Settings,
    check_matched_baseline,
    check_needs,
    check_recurrent_mixed,
    check_restarts_apart,
    from_params,
    learn,
    learn_best,
)
from wmhri.model import UNCERTAINTIES
from wmhri.params import load_params
from wmhri.plots import save_csv, save_json
from wmhri.rnn import ARCHS
from wmhri.runtime import resolve_device, seed_everything, set_threads
from wmhri.sources import INPUT_NOISE_DEFAULT, READS_M, SOURCE_DEFAULTS, SOURCES

# --explore's default, each source's own (params controller.sources.<source>.explore)
EXPLORE_DEFAULTS = ", ".join(f"{k} {SOURCE_DEFAULTS[k].explore}" for k in SOURCES if k != "dream")

S = Settings()  # the defaults, in one place
AUDIT_COLUMNS = ["episode", *BAND_NAMES]
SETTING_NAMES = {f.name for f in dataclasses.fields(Settings)}


def _per_source(name: str) -> str:
    """'[default: 1000 real, ...]', written from the defaults themselves."""
    values = ", ".join(f"{getattr(d, name):g} {k}" for k, d in SOURCE_DEFAULTS.items())
    return f"[default: {values}]"


def command(
    ctx: typer.Context,
    source: Annotated[choice(SOURCES), typer.Option(help="Experience to learn from.")] = "real",
    episodes: Annotated[
        int | None,
        typer.Option(help=f"Training episodes {_per_source('episodes')}."),
    ] = None,
    epsilon_decay: Annotated[
        int | None,
        typer.Option(
            help=f"Episodes over which epsilon decays to its floor {_per_source('epsilon_decay')}."
        ),
    ] = None,
    hidden: Annotated[int, typer.Option(help="Hidden units of the Q-network.")] = S.hidden,
    gamma: Annotated[float, typer.Option(help="Discount.")] = S.gamma,
    lr: Annotated[float, typer.Option(help="Adam learning rate.")] = S.lr,
    batch_size: Annotated[int, typer.Option(help="DQN minibatch.")] = S.batch_size,
    epsilon_end: Annotated[
        float | None,
        typer.Option(help=f"Exploration left after the decay {_per_source('epsilon_end')}."),
    ] = None,
    replay_ratio: Annotated[
        float | None,
        typer.Option(help=f"Gradient updates per stored transition {_per_source('replay_ratio')}."),
    ] = None,
    target_every: Annotated[
        int, typer.Option(help="Updates between target-network syncs.")
    ] = S.target_every,
    temperature: Annotated[float, typer.Option(help="M's sampling temperature.")] = S.temperature,
    parallel: Annotated[
        int, typer.Option(help="Dream: imagined episodes stepped in one batch.")
    ] = S.parallel,
    imagined_per_real: Annotated[
        int, typer.Option(help="Mixed: imagined DQN updates after each real step.")
    ] = S.imagined_per_real,
    imagine_until: Annotated[
        float | None,
        typer.Option(
            help="Mixed: fraction of the episodes after which C learns from real only "
            "[default: 0.6]."
        ),
    ] = None,
    model_epochs: Annotated[
        int, typer.Option(help="Mixed: epochs of M on all real data after each real episode.")
    ] = S.model_epochs,
    model_refit_steps: Annotated[
        int,
        typer.Option(
            help="Mixed, and real with --train-model: at most this many minibatches of M "
            "after each real episode, drawn from all real data (0: --model-epochs full "
            "passes, a cost that grows with the data)."
        ),
    ] = S.model_refit_steps,
    model_batch_size: Annotated[
        int, typer.Option(help="Mixed, and real with --train-model: M's online minibatch.")
    ] = S.model_batch_size,
    model_lr: Annotated[
        float, typer.Option(help="Mixed, and real with --train-model: M's online Adam rate.")
    ] = S.model_lr,
    model_ensemble: Annotated[
        int, typer.Option(help="Mixed: members of the online M (2+ to gate imagination).")
    ] = S.model_ensemble,
    model_uncertainty: Annotated[
        choice(UNCERTAINTIES),
        typer.Option(
            help="Mixed, with --model-ensemble 2+: the members are bootstrap models "
            "(ensemble) or MC-dropout masks of one M (dropout: one M to refit)."
        ),
    ] = S.model_uncertainty,
    gate_quantile: Annotated[
        float,
        typer.Option(
            help="Mixed: learn from an imagined transition only while the members' "
            "disagreement is within this quantile of theirs on M's training data (0: no gate)."
        ),
    ] = S.gate_quantile,
    imagine_epsilon: Annotated[
        float,
        typer.Option(help="Mixed: epsilon of imagined actions (1: random; below, C's own)."),
    ] = S.imagine_epsilon,
    act_plan: Annotated[
        int,
        typer.Option(
            help="Mixed: choose each greedy real action by an expectimax of this depth in the "
            "online M, C's values at the leaves (epsilon-greedy around it; 0: C's own)."
        ),
    ] = S.act_plan,
    act_plan_samples: Annotated[
        int, typer.Option(help="Mixed, --act-plan: next latents drawn from M per branch.")
    ] = S.act_plan_samples,
    optimism: Annotated[
        float | None,
        typer.Option(
            help="Mixed and dream: R-MAX optimism: an imagined action that no real input of "
            f"C's within distance {KNOWN_RADIUS:g} took pays this reward and ends the "
            "rollout (dream: the episode), so C tries it for real (0: M's guess; dream, and "
            "mixed with --arch rnn, read the tried pairs from --transitions). Below 0 "
            "(above -5): pessimism, an untried action read as a "
            f"failure [default: {SOURCE_DEFAULTS['mixed'].optimism:g} mixed and dream]."
        ),
    ] = None,
    optimism_where: Annotated[
        choice(OPTIMISM_WHERE) | None,
        typer.Option(
            help="With --optimism: pair counts every imagined (input, action) no nearby real "
            "input took; state only those whose input itself lies near a real one (an "
            "input M dreamt away from every recorded one keeps M's guess) [default: "
            f"{SOURCE_DEFAULTS['mixed'].optimism_where} mixed and dream]."
        ),
    ] = None,
    transitions: Annotated[
        Path | None,
        typer.Option(
            help="Dream, or mixed with --arch rnn, with --optimism: the real transitions "
            "--mdn learnt from, whose "
            "(input, action) pairs are the tried ones [default: the file --mdn records "
            "as its transitions]."
        ),
    ] = None,
    model_out: Annotated[
        Path, typer.Option(help="Real with --train-model: where M is written.")
    ] = Path("data/mdn-online.h5"),
    train_model: Annotated[
        bool,
        typer.Option(help="Real: also train M online, 4 epochs per episode, as the paper did."),
    ] = False,
    seed: Annotated[int, typer.Option(help="Random seed (C, its exploration, the env).")] = 0,
    task: TaskOption = "pickplace",
    arch: Annotated[
        choice(ARCHS),
        typer.Option(
            help="rnn: C reads [z, h], h the state of --mdn's recurrent M (stepped in the "
            "dream, run over the real latents in the env); mixed then imagines in that M "
            "from the real [z, h] (no online M). baseline reads z alone either way."
        ),
    ] = "mlp",
    params: Annotated[
        Path | None,
        typer.Option(
            help="Take every setting not given on the command line from this params file: "
            "its `controller` section and `controller.sources.<source>`, `task` and `mdn.arch` "
            "(dvc.yaml runs the stage so: a DVC matrix cannot pick a dict entry by a matrix "
            "value)."
        ),
    ] = None,
    restarts: Annotated[
        int,
        typer.Option(
            help="Dream: train this many C's (seeds --seed, --seed + 1, ...) and keep the one "
            "whose greedy success inside M is highest (label-free; ties to the lower seed)."
        ),
    ] = S.restarts,
    explore: Annotated[
        choice(EXPLORE) | None,
        typer.Option(
            help="Real, mixed and baseline: how a real step explores, with C's epsilon: "
            "untried (among the actions no real step of C's within distance "
            f"{KNOWN_RADIUS:g} of this input took; greedy where all were), avoid (untried, "
            "and a greedy step takes no action that failed within that distance while "
            "another did not), settle (avoid, and where an action paid within that "
            "distance and never failed there, C's best such action, no exploring), "
            "unsolved (avoid, exploring only where no action paid that way) or "
            "uniform (DQN's epsilon-greedy) "
            f"[default: {EXPLORE_DEFAULTS}; dream: uniform]."
        ),
    ] = None,
    input_noise: Annotated[
        float | None,
        typer.Option(
            help="Real, mixed and baseline: C learns from each stored real input drawn "
            "afresh from V's posterior, mu + this x sigma x N(0, 1) per minibatch (mixed's "
            "imagined rollouts start from such draws too; 0: V's mean latent alone) "
            f"[default: {INPUT_NOISE_DEFAULT:g}; dream: 0]."
        ),
    ] = None,
    imagined_reward: Annotated[
        choice(REWARD_KINDS),
        typer.Option(
            help="Dream and mixed: what an imagined step pays C: class (the value of M's "
            "likeliest reward class, as the paper's M) or expected (the classes' values "
            "weighted by M's reward head, so a near-even guess is learnt as odds). Successes "
            "in M count the class either way."
        ),
    ] = S.imagined_reward,
    probe_every: Annotated[
        int,
        typer.Option(
            help="Episodes between checks of the greedy action on every bank image against "
            "the optimal one (a diagnostic: only the check reads the labels)."
        ),
    ] = S.probe_every,
    images: Annotated[Path, typer.Option(help="Image bank.")] = Path("data/images.h5"),
    vae: Annotated[Path, typer.Option(help="Trained V.")] = Path("data/vae.h5"),
    mdn: Annotated[
        Path, typer.Option(help="Trained M (dream; with --arch rnn also real and mixed).")
    ] = Path("data/mdn.h5"),
    out: Annotated[
        Path | None,
        typer.Option(help="Output controller [default: data/controllers/<source>-<seed>.h5]."),
    ] = None,
    metrics: Annotated[
        Path | None,
        typer.Option(help="Metrics JSON [default: data/metrics/controllers/<source>-<seed>.json]."),
    ] = None,
    plots: Annotated[
        Path, typer.Option(help="Folder for the learning curve <source>-<seed>.csv.")
    ] = Path("data/plots/controllers"),
    device: DeviceOption = "auto",
) -> None:
    """Train the Q-network controller (C) on real, imagined, mixed or baseline experience."""
    given = {k: v for k, v in locals().items() if k in SETTING_NAMES}
    s, task, arch = _settings(ctx, params, given, task, arch, mdn)
    _check_known(s, arch, transitions)
    out = out or Path(f"data/controllers/{s.source}-{s.seed}.h5")
    metrics = metrics or Path(f"data/metrics/controllers/{s.source}-{s.seed}.json")
    curve_csv = plots / f"{s.source}-{s.seed}.csv"
    dev = resolve_device(device)
    artefacts.prepare_outputs(out, metrics, curve_csv, *([model_out] * s.train_model))
    v, bank = load_vae_and_bank(vae, images, device=dev, task=task)
    inputs = {"images": images, "vae": vae}
    model = initial = known = None
    if s.source == "dream" or (arch == "rnn" and s.source in READS_M):
        model, art = _load_mdn(mdn, vae, v, arch, task)
        initial, inputs["mdn"] = art["initial_latents"], mdn
    if s.optimism and (s.source == "dream" or (arch == "rnn" and s.source == "mixed")):
        transitions = transitions or recorded_transitions(art, mdn)
        known = known_pairs(transitions, art, mdn, model, vae, v)
        inputs["transitions"] = transitions
    set_threads()
    run = _learn(s, v, bank, dev, model, initial, known)
    if s.train_model:
        _save_online_model(run.online, v, bank, model_out, inputs, s.seed)
    summary = run.summary(s)
    memory = model.memory if model is not None and arch == "rnn" else 0  # C reads [z, h]
    attrs = {"source": s.source, "summary": summary, "task": task, "memory": memory}
    params = dataclasses.asdict(s) | {"task": task, "arch": arch}
    checkpoints.save(
        out, "controller", run.agent.q, run.arrays(), params=params, inputs=inputs, attrs=attrs
    )
    save_json(metrics, summary)
    columns = ["episode", "return", "success", "success_rate20", "real_steps"]
    save_csv(curve_csv, columns, run.curve_rows())
    if run.audit is not None:  # the uncertainty audit, per episode (a DVC plot)
        save_csv(curve_csv.with_name(f"{curve_csv.stem}-gate.csv"), AUDIT_COLUMNS, run.audit)
    err.print(
        f"wrote {out}: {s.source} {_seeds(s, summary)}, final success "
        f"{summary['final_success_rate']:.0%}, solved at episode {summary['episodes_to_solve']}, "
        f"{summary['real_steps']} real steps, {run.imagined} imagined transitions"
        + _in_model_note(summary)
    )


def _learn(s: Settings, v, bank, dev, model, initial, known):
    """One C (torch seeded with its seed, as every stage seeds), or with restarts the best
    of several in M (`learn_best`, which seeds each)."""

    def bar(k: int):
        what = f"train-controller ({s.source}" + (
            f", C {k + 1}/{s.restarts})" if s.restarts > 1 else ")"
        )
        return lambda it, n: progress(it, n, what)

    if s.restarts > 1:
        return learn_best(s, v, bank, dev, model, initial, bar, known)
    return learn(s, v, bank, seed_everything(s.seed), dev, model, initial, bar(0), known)


def _seeds(s: Settings, summary: dict) -> str:
    """'seed 4', or with restarts 'seeds 4-6, kept seed 5' (what the figures after it are)."""
    if "restarts" not in summary:
        return f"seed {s.seed}"
    return f"seeds {s.seed}-{s.seed + s.restarts - 1}, kept seed {summary['kept_seed']}"


def _in_model_note(summary: dict) -> str:
    """', greedy success in M 97.0%' for a dream C (for the one kept, with restarts)."""
    if "imagined_success" not in summary:
        return ""
    return f", greedy success in M {summary['imagined_success']:.1%}"


def _settings(ctx, params: Path | None, given: dict, task: str, arch: str, mdn: Path):
    """The run's settings, task and M's arch: those given on the command line, the rest
    from the params file when there is one (else the defaults). With the rnn arch the real
    and mixed sources read M, so DVC must know it: the params file must name M as their
    `needs`."""
    if params is not None:
        p, source = load_params(params), given["source"]
        from_file = from_params(p, source) if source in SOURCES else {}
        given |= {k: v for k, v in from_file.items() if not on_command_line(ctx, k)}
        task = task if on_command_line(ctx, "task") else p["task"]
        arch = arch if on_command_line(ctx, "arch") else p["mdn"]["arch"]
        check_needs(params, p, source, arch, mdn)
        if source == "baseline":  # the pipeline's baseline must match its mixed run
            check_matched_baseline(params, p)
        if source == "dream":  # the pipeline's seeds must not share restarts' C's
            check_restarts_apart(params, p)
    s = Settings(**given)
    if arch == "rnn" and s.source == "mixed":  # before resolving: its errors would mislead
        check_recurrent_mixed(s)
    return s.resolved(), task, arch


def _load_mdn(mdn: Path, vae: Path, v, arch: str, task: str):
    """M for this V and task, of the arch asked for (a one-line error otherwise)."""
    model, art = load_mdn_for(mdn, vae, v)
    check_task(art, mdn, task, f"train M on transitions of task {task}")
    made = art.attrs.get("arch", "mlp")
    if made != arch:
        raise WmhriError(
            f"{mdn}: is an {made} M but --arch is {arch}; give --arch {made} "
            f"(or train-mdn --arch {arch})"
        )
    return model, art


def _check_known(s, arch: str, transitions: Path | None) -> None:
    """--transitions goes with the sources that imagine in --mdn's M, dream and (--arch
    rnn) mixed: their optimism reads it; with --optimism 0 it is not read, so the pipeline
    can always pass it."""
    if transitions is not None and not (
        s.source == "dream" or (s.source == "mixed" and arch == "rnn")
    ):
        raise UsageError(
            "--transitions applies to --source dream, and mixed with --arch rnn (the pairs "
            "M's data tried, for --optimism); leave it out"
        )


def _save_online_model(online, v, bank, path: Path, inputs: dict, seed: int) -> None:
    """The M that real training grew online, as an `mdn` artefact like train-mdn's."""
    centroids, initial = latent_landmarks(bank, v)
    checkpoints.save(
        path,
        "mdn",
        online.model,
        {
            "centroids": centroids,
            "initial_latents": initial,
            "loss_curve": online.loss_curve,
        },
        params={
            "online": True,
            "epochs_per_episode": ONLINE_EPOCHS_REAL,
            "refit_steps": online.fit_cfg.max_steps,  # 0: no cap
            "seed": seed,
        },
        inputs=inputs,
        attrs={"task": bank.task, "arch": "mlp"},
    )
    err.print(f"wrote {path} (M trained online on the real transitions)")
