"""`wmhri train-controller --source real|dream|mixed`: train C by DQN."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from stages._options import DeviceOption
from stages._shared import latent_landmarks, load_mdn_for, load_vae_and_bank
from wmhri import artefacts, checkpoints
from wmhri.console import err, progress
from wmhri.controller import DQN, ControllerConfig
from wmhri.env import HRIPickPlaceEnv
from wmhri.errors import UsageError, check_range
from wmhri.imagination import (
    SOURCE_DEFAULTS,
    SOURCES,
    DreamConfig,
    DynaConfig,
    OnlineModel,
    episodes_to_solve,
    train_in_dream,
    train_real,
)
from wmhri.model import MDNConfig
from wmhri.modelio import resolve_device, seed_everything, set_threads
from wmhri.plots import save_csv, save_json
from wmhri.rollout import Observer
from wmhri.training import FitConfig

C, DR, DY = ControllerConfig(), DreamConfig(), DynaConfig()
AGENT_STREAM = 1  # the agent's random stream is seeded apart from the env's (seed alone)


def command(
    source: Annotated[
        str, typer.Option(help=f"Experience to learn from: {', '.join(SOURCES)}.")
    ] = "real",
    episodes: Annotated[
        int | None,
        typer.Option(help="Training episodes [default: 1000 real, 1000 dream, 150 mixed]."),
    ] = None,
    epsilon_decay: Annotated[
        int | None,
        typer.Option(
            help="Episodes over which epsilon decays to 0 [default: 200 real, 300 dream, 30 mixed]."
        ),
    ] = None,
    hidden: Annotated[int, typer.Option(help="Hidden units of the Q-network.")] = C.hidden,
    gamma: Annotated[float, typer.Option(help="Discount.")] = C.gamma,
    lr: Annotated[float, typer.Option(help="Adam learning rate.")] = C.lr,
    batch_size: Annotated[int, typer.Option(help="DQN minibatch.")] = C.batch_size,
    epsilon_end: Annotated[
        float | None,
        typer.Option(
            help="Exploration left after the decay [default: 0 real, 0.05 dream, 0 mixed]."
        ),
    ] = None,
    replay_ratio: Annotated[
        float | None,
        typer.Option(
            help="Gradient updates per stored transition [default: 1 real, 0.5 dream, 1 mixed]."
        ),
    ] = None,
    target_every: Annotated[
        int, typer.Option(help="Updates between target-network syncs.")
    ] = C.target_every,
    temperature: Annotated[float, typer.Option(help="M's sampling temperature.")] = DR.temperature,
    parallel: Annotated[
        int, typer.Option(help="Dream: imagined episodes stepped in one batch.")
    ] = DR.parallel,
    imagined_per_real: Annotated[
        int, typer.Option(help="Mixed: imagined DQN updates after each real step.")
    ] = DY.imagined_per_real,
    imagine_until: Annotated[
        float,
        typer.Option(help="Mixed: fraction of the episodes after which C learns from real only."),
    ] = DY.imagine_until,
    model_epochs: Annotated[
        int, typer.Option(help="Mixed: epochs of M on all real data after each real episode.")
    ] = DY.model_epochs,
    model_out: Annotated[
        Path, typer.Option(help="Real with --train-model: where M is written.")
    ] = Path("data/mdn-online.h5"),
    train_model: Annotated[
        bool,
        typer.Option(help="Real: also train M online, 4 epochs per episode, as the paper did."),
    ] = False,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
    images: Annotated[Path, typer.Option(help="Image bank.")] = Path("data/images.h5"),
    vae: Annotated[Path, typer.Option(help="Trained V.")] = Path("data/vae.h5"),
    mdn: Annotated[Path, typer.Option(help="Trained M (dream source).")] = Path("data/mdn.h5"),
    out: Annotated[
        Path | None, typer.Option(help="Output controller [default: data/controller-<source>.h5].")
    ] = None,
    metrics: Annotated[
        Path | None,
        typer.Option(help="Metrics JSON [default: data/metrics/controller-<source>.json]."),
    ] = None,
    plots: Annotated[Path, typer.Option(help="Folder for the learning curve.")] = Path(
        "data/plots"
    ),
    device: DeviceOption = "auto",
) -> None:
    """Train the Q-network controller (C) on real, imagined, or mixed experience."""
    if source not in SOURCES:
        raise UsageError(f"--source must be one of {', '.join(SOURCES)}, got {source!r}")
    if train_model and source != "real":
        raise UsageError(
            "--train-model applies to --source real only (mixed always trains "
            "its own M; dream uses --mdn)"
        )
    d = SOURCE_DEFAULTS[source]
    episodes = d.episodes if episodes is None else episodes
    epsilon_decay = d.epsilon_decay if epsilon_decay is None else epsilon_decay
    replay_ratio = d.replay_ratio if replay_ratio is None else replay_ratio
    epsilon_end = d.epsilon_end if epsilon_end is None else epsilon_end
    for name, value, low in [
        ("--episodes", episodes, 1),
        ("--epsilon-decay", epsilon_decay, 0),
        ("--hidden", hidden, 1),
        ("--batch-size", batch_size, 1),
        ("--target-every", target_every, 1),
        ("--parallel", parallel, 1),
        ("--imagined-per-real", imagined_per_real, 0),
        ("--model-epochs", model_epochs, 1),
    ]:
        check_range(name, value, low)
    check_range("--gamma", gamma, 0.0, 1.0)
    check_range("--imagine-until", imagine_until, 0.0, 1.0)
    check_range("--epsilon-end", epsilon_end, 0.0, 1.0)
    check_range("--lr", lr, 0.0, low_open=True)
    check_range("--replay-ratio", replay_ratio, 0.0, low_open=True)
    check_range("--temperature", temperature, 0.0, low_open=True)
    out = out or Path(f"data/controller-{source}.h5")
    metrics = metrics or Path(f"data/metrics/controller-{source}.json")

    dev = resolve_device(device)
    artefacts.prepare_outputs(out, metrics, plots / f"controller-{source}.csv", model_out)
    v, bank = load_vae_and_bank(vae, images, device=dev)
    inputs = {"images": images, "vae": vae}
    set_threads()
    gen = seed_everything(seed)
    cfg = dataclasses.replace(
        C,
        obs_dim=v.cfg.latent,
        hidden=hidden,
        gamma=gamma,
        lr=lr,
        batch_size=batch_size,
        replay_ratio=replay_ratio,
        target_every=target_every,
        epsilon_decay=epsilon_decay,
        epsilon_end=epsilon_end,
    )
    agent = DQN(cfg, np.random.default_rng([seed, AGENT_STREAM]), device=dev)
    bar = lambda it, n: progress(it, n, f"train-controller ({source})")  # noqa: E731
    if source == "dream":
        model, art = load_mdn_for(mdn, vae, v)
        inputs["mdn"] = mdn
        dream = DreamConfig(parallel=parallel, temperature=temperature)
        curve, imagined = train_in_dream(
            agent, model, art["initial_latents"], episodes, dream, gen, bar
        )
    else:
        env = HRIPickPlaceEnv(image_bank=bank)
        online = None
        if source == "mixed" or train_model:
            epochs = model_epochs if source == "mixed" else 4  # the paper's 4 per episode
            online = OnlineModel(
                MDNConfig(latent=v.cfg.latent), FitConfig(epochs, 64, 2e-3), gen, dev
            )
        dyna = DynaConfig(
            imagined_per_real=imagined_per_real,
            imagine_until=imagine_until,
            temperature=temperature,
        )
        curve, imagined = train_real(
            agent,
            env,
            Observer(v, bank.images),
            episodes,
            seed,
            online,
            dyna if source == "mixed" else None,
            bar,
        )

    if source == "real" and train_model:
        _save_online_model(online, v, bank, model_out, {"images": images, "vae": vae}, seed)
    solved = episodes_to_solve(curve.successes)
    summary = {
        "episodes": episodes,
        "final_success_rate": float(np.mean(curve.successes[-100:])),
        "episodes_to_solve": solved,
        "real_steps_to_solve": curve.real_steps[solved - 1] if solved else None,
        "real_steps": curve.real_steps[-1],
        "imagined_transitions": imagined,
    }
    params = {
        "source": source,
        "episodes": episodes,
        "epsilon_decay": epsilon_decay,
        "replay_ratio": replay_ratio,
        "epsilon_end": epsilon_end,
        "temperature": temperature,
        "imagined_per_real": imagined_per_real,
        "imagine_until": imagine_until,
        "parallel": parallel,
        "train_model": train_model,
        "model_epochs": model_epochs,
        "seed": seed,
    }
    checkpoints.save(
        out,
        "controller",
        agent.q,
        {
            "curve_return": np.array(curve.returns, np.float32),
            "curve_success": np.array(curve.successes),
            "curve_real_steps": np.array(curve.real_steps, np.int64),
        },
        params=params,
        inputs=inputs,
        attrs={"source": source, "summary": summary},
    )
    save_json(metrics, summary)
    save_csv(
        plots / f"controller-{source}.csv",
        ["episode", "return", "success", "success_rate20", "real_steps"],
        _curve_rows(curve),
    )
    err.print(
        f"wrote {out}: {source}, final success {summary['final_success_rate']:.0%}, "
        f"solved at episode {solved}, {summary['real_steps']} real steps, "
        f"{imagined} imagined transitions"
    )


def _curve_rows(curve) -> np.ndarray:
    s = np.array(curve.successes, np.float64)
    rate = np.convolve(s, np.ones(20), "full")[: len(s)] / np.minimum(np.arange(1, len(s) + 1), 20)
    return np.column_stack([np.arange(1, len(s) + 1), curve.returns, s, rate, curve.real_steps])


def _save_online_model(online, v, bank, path: Path, inputs: dict, seed: int) -> None:
    """The M that real training grew online, as an `mdn` artefact like train-mdn's."""
    centroids, initial = latent_landmarks(v, bank.images, bank.states)
    checkpoints.save(
        path,
        "mdn",
        online.model,
        {
            "centroids": centroids,
            "initial_latents": initial,
            "loss_curve": np.zeros((0, 3), np.float32),
        },
        params={"online": True, "epochs_per_episode": 4, "seed": seed},
        inputs=inputs,
    )
    err.print(f"wrote {path} (M trained online on the real transitions)")
