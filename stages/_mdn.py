"""Loading M for a V: the check the stages that imagine share."""

from __future__ import annotations

from pathlib import Path

from wmhri import checkpoints
from wmhri.errors import WmhriError
from wmhri.model import load_mdn
from wmhri.runtime import device_of
from wmhri.vision import VAE


def load_mdn_for(mdn: Path, vae: Path, v: VAE):
    """M and its artefact, refusing an M whose latent or provenance disagrees with V."""
    model, art = load_mdn(mdn)
    model.to(device_of(v))
    if model.cfg.latent != v.cfg.latent:
        raise WmhriError(
            f"{mdn}: M works on {model.cfg.latent}-dimensional latents but {vae} "
            f"has {v.cfg.latent}; retrain M on transitions encoded by this V"
        )
    checkpoints.check_made_from(art, "vae", vae, "retrain M (collect, train-mdn) with this V")
    return model, art
