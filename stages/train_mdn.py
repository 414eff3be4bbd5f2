"""`wmhri train-mdn`: fit M (MDN + reward + termination) on recorded transitions."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import torch
import typer

from stages._options import DeviceOption
from stages._shared import latent_landmarks, load_vae_and_bank
from wmhri import artefacts, checkpoints
from wmhri.console import err
from wmhri.errors import WmhriError, check_range
from wmhri.model import (
    MDNConfig,
    heldout_metrics,
    train_world_model,
    transition_batch,
    transition_fidelity,
)
from wmhri.plots import save_csv, save_json
from wmhri.runtime import resolve_device, seed_everything, set_threads
from wmhri.task import TaskConfig, transition_table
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
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
    out: Annotated[Path, typer.Option(help="Output world model.")] = Path("data/mdn.h5"),
    metrics: Annotated[Path, typer.Option(help="Metrics JSON.")] = Path("data/metrics/mdn.json"),
    plots: Annotated[Path, typer.Option(help="Folder for the loss curve.")] = Path("data/plots"),
    device: DeviceOption = "auto",
) -> None:
    """Train the world model M: P(z' | z, a) as a Gaussian mixture, reward and termination."""
    check_range("--components", components, 1)
    check_range("--hidden", hidden, 1)
    check_range("--epochs", epochs, 1)
    check_range("--batch-size", batch_size, 1)
    check_range("--lr", lr, 0.0, low_open=True)
    check_range("--val-fraction", val_fraction, 0.0, 0.9, low_open=True)
    dev = resolve_device(device)
    artefacts.prepare_outputs(out, metrics, plots / "mdn_loss.csv")
    v, bank = load_vae_and_bank(vae, images, device=dev)
    tr = artefacts.read(transitions, "transitions")
    latent = tr["mu"].shape[1]
    if latent != v.cfg.latent:
        raise WmhriError(
            f"{transitions}: latents have {latent} dimensions but {vae} has "
            f"{v.cfg.latent}; recollect with this V"
        )
    checkpoints.check_made_from(tr, "vae", vae, "rerun collect with this V")
    if tr["terminated"].all():
        raise WmhriError(
            f"{transitions}: no non-terminal transitions to learn the next state "
            "from; collect more --episodes (or with another --policy)"
        )
    set_threads()
    gen = seed_everything(seed)
    rng = np.random.default_rng(seed)
    episodes = np.unique(tr["episode"])
    if len(episodes) < 2:
        raise WmhriError(
            f"{transitions}: has {len(episodes)} episode(s); M needs at least 2 "
            "(one to train on, one held out): collect more --episodes"
        )
    n_held = min(len(episodes) - 1, max(1, int(round(val_fraction * len(episodes)))))
    held = rng.permutation(episodes)[:n_held]
    is_val = np.isin(tr["episode"], held)
    batch = transition_batch(
        tr["mu"], tr["action"], tr["reward"], tr["next_mu"], tr["terminated"], tr["logvar"]
    )
    train = {k: t[torch.from_numpy(~is_val)] for k, t in batch.items()}
    val = {k: t[torch.from_numpy(is_val)] for k, t in batch.items()}
    cfg = MDNConfig(latent=latent, components=components, hidden=hidden)
    fit_cfg = FitConfig(epochs, batch_size, lr)
    model, curve = train_world_model(cfg, fit_cfg, train, val, gen, device=dev)

    # Dreams start where recorded episodes started: no label picks the start latents. The
    # state centroids (from the bank's labels) serve the fidelity diagnostic only.
    initial = tr["mu"][tr["step"] == 0]
    centroids = latent_landmarks(v, bank.images, bank.states)[0]
    report = heldout_metrics(model, val)
    report["fidelity"] = transition_fidelity(
        model,
        tr["mu"][is_val],
        tr["state"][is_val],
        tr["action"][is_val],
        centroids,
        transition_table(TaskConfig()),
        gen,
        data_next=(tr["state"][~is_val], tr["action"][~is_val], tr["next_state"][~is_val]),
    )
    params = {
        "components": components,
        "hidden": hidden,
        "epochs": epochs,
        "batch_size": batch_size,
        "lr": lr,
        "val_fraction": val_fraction,
        "seed": seed,
    }
    checkpoints.save(
        out,
        "mdn",
        model,
        {"centroids": centroids, "initial_latents": initial, "loss_curve": curve},
        params=params,
        inputs={"transitions": transitions, "vae": vae, "images": images},
        attrs={"fidelity": report["fidelity"]},
    )
    per_pair = report["fidelity"].pop("tv_per_pair")  # kept in mdn.h5, too long for a table
    save_json(metrics, report)
    save_json(plots / "mdn_fidelity.json", [{"pair": k, "tv": v} for k, v in per_pair.items()])
    save_csv(plots / "mdn_loss.csv", ["epoch", "train_loss", "val_loss"], curve)
    f = report["fidelity"]
    err.print(
        f"wrote {out}: held-out NLL/dim {report['nll_per_dim']:.3f}, reward acc "
        f"{report['reward_accuracy']:.1%}, transition TV mean {f['tv_mean']:.3f} "
        f"(worst {f['tv_worst']:.3f} at {f['worst_pair']})"
    )
