"""`wmhri train-mdn`: fit M (MDN + reward + termination) on recorded transitions."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from stages._mdn import load_transitions_for
from stages._options import DeviceOption
from stages._shared import latent_landmarks, load_vae_and_bank
from wmhri import artefacts, checkpoints
from wmhri.console import err
from wmhri.learn_model import learn_world_model
from wmhri.model import MDNConfig
from wmhri.params import check_options
from wmhri.plots import save_csv, save_json
from wmhri.runtime import resolve_device, seed_everything, set_threads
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
        float, typer.Option(help="Fraction of episodes held out for the metrics.")
    ] = 0.2,
    ensemble: Annotated[
        int,
        typer.Option(
            help="Members: 1 trains one M; more train an ensemble, each on its own bootstrap "
            "resample, whose disagreement `step` returns (held-out calibration in the metrics)."
        ),
    ] = D.ensemble,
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
    check_options("", seed=seed)
    dev = resolve_device(device)
    artefacts.prepare_outputs(out, metrics, plots / "mdn_loss.csv")
    v, bank = load_vae_and_bank(vae, images, device=dev)
    tr = load_transitions_for(transitions, vae, v)
    set_threads()
    gen, rng = seed_everything(seed), np.random.default_rng(seed)
    cfg = MDNConfig(latent=v.cfg.latent, components=components, hidden=hidden, ensemble=ensemble)
    centroids = latent_landmarks(v, bank.images, bank.states)[0]  # for the diagnostic only
    m = learn_world_model(
        tr.data, cfg, FitConfig(epochs, batch_size, lr), val_fraction, centroids, gen, rng, dev
    )
    params = {
        "components": components,
        "hidden": hidden,
        "epochs": epochs,
        "batch_size": batch_size,
        "lr": lr,
        "val_fraction": val_fraction,
        "ensemble": ensemble,
        "seed": seed,
    }
    data = {"centroids": centroids, "initial_latents": m.initial, "loss_curve": m.curve}
    inputs = {"transitions": transitions, "vae": vae, "images": images}
    f = m.report["fidelity"]
    checkpoints.save(out, "mdn", m.model, data, params=params, inputs=inputs, attrs={"fidelity": f})
    per_pair = f.pop("tv_per_pair")  # kept in mdn.h5, too long for a table
    save_json(metrics, m.report)
    save_json(plots / "mdn_fidelity.json", [{"pair": k, "tv": v} for k, v in per_pair.items()])
    save_csv(plots / "mdn_loss.csv", ["epoch", "train_loss", "val_loss"], m.curve)
    err.print(
        f"wrote {out}: held-out NLL/dim {m.report['nll_per_dim']:.3f}, reward acc "
        f"{m.report['reward_accuracy']:.1%}, transition TV mean {f['tv_mean']:.3f} "
        f"(worst {f['tv_worst']:.3f} at {f['worst_pair']})"
    )
