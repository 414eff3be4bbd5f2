"""`wmhri train-vae`: fit V on the image bank."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from stages._options import DeviceOption
from wmhri import artefacts, checkpoints
from wmhri.console import err
from wmhri.errors import WmhriError
from wmhri.params import check_options
from wmhri.plots import grid, save_csv, save_json, save_png
from wmhri.runtime import resolve_device, seed_everything, set_threads
from wmhri.scenes import refuse_test_bank
from wmhri.task import N_STATES
from wmhri.training import FitConfig
from wmhri.vision import VAEConfig, decode, encode, train_vae, validation_metrics

D = VAEConfig()


def command(
    images: Annotated[Path, typer.Option(help="Image bank (generate-images).")] = Path(
        "data/images.h5"
    ),
    latent: Annotated[int, typer.Option(help="Latent dimensions.")] = D.latent,
    beta: Annotated[float, typer.Option(help="Weight of the KL term.")] = D.beta,
    epochs: Annotated[int, typer.Option(help="Training epochs.")] = 60,
    batch_size: Annotated[int, typer.Option(help="Minibatch size.")] = 32,
    lr: Annotated[float, typer.Option(help="Adam learning rate.")] = 1e-3,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
    out: Annotated[Path, typer.Option(help="Output VAE artefact.")] = Path("data/vae.h5"),
    metrics: Annotated[Path, typer.Option(help="Metrics JSON.")] = Path("data/metrics/vae.json"),
    plots: Annotated[Path, typer.Option(help="Folder for the loss curve and recon PNG.")] = Path(
        "data/plots"
    ),
    device: DeviceOption = "auto",
) -> None:
    """Train the convolutional VAE (V) that maps scenes to a small latent."""
    check_options("vae", latent=latent, beta=beta, epochs=epochs, batch_size=batch_size, lr=lr)
    check_options("", seed=seed)
    dev = resolve_device(device)
    artefacts.prepare_outputs(out, metrics, plots / "vae_loss.csv")
    bank = _training_bank(images)
    size = bank["images"].shape[1]
    train, val = bank["split"] == 0, bank["split"] == 1
    set_threads()
    gen = seed_everything(seed)
    cfg = VAEConfig(latent=latent, size=size, beta=beta)
    x, s = bank["images"], bank["state"]
    vae, curve = train_vae(cfg, FitConfig(epochs, batch_size, lr), x[train], x[val], gen, dev)
    report = validation_metrics(vae, x[val], s[val], x[train], s[train])
    params = {
        "latent": latent,
        "beta": beta,
        "epochs": epochs,
        "batch_size": batch_size,
        "lr": lr,
        "seed": seed,
    }
    checkpoints.save(
        out, "vae", vae, {"loss_curve": curve}, params=params, inputs={"images": images}
    )
    save_json(metrics, report)
    save_csv(plots / "vae_loss.csv", ["epoch", "train_loss", "val_loss"], curve)
    save_png(plots / "vae_recon.png", _recon_sheet(vae, x[val], s[val]))
    err.print(
        f"wrote {out}: val recon MSE {report['recon_mse']:.4f}, "
        f"state probe {report['probe_accuracy']:.1%}"
    )


def _training_bank(images: Path) -> artefacts.Artefact:
    """A training bank V can learn from: square images of a side divisible by 16, and both
    training and validation images."""
    bank = artefacts.read(images, "images")
    refuse_test_bank(bank.attrs.get("role", "train"), images)
    size = bank["images"].shape[1]
    if size % 16 or bank["images"].shape[2] != size:
        raise WmhriError(
            f"{images}: images are {bank['images'].shape[1:3]}, V needs square "
            "images with a side divisible by 16 (e.g. --size 64)"
        )
    if not (bank["split"] == 1).any() or not (bank["split"] == 0).any():
        raise WmhriError(
            f"{images}: needs both training and validation images; "
            "regenerate with --val-fraction between 0 and 1"
        )
    return bank


def _recon_sheet(vae, images: np.ndarray, states: np.ndarray) -> np.ndarray:
    """One column per state: a validation image over its reconstruction."""
    first = [np.flatnonzero(states == k)[:1] for k in range(N_STATES)]
    originals = images[np.concatenate(first)]  # states without a validation image are skipped
    recon = decode(vae, encode(vae, originals)[0])
    return grid([originals, recon], ["original", "reconstruction"], scale=2, label_width=110)
