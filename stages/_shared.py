"""Loading checks that several stages share: V with its bank, C made for that V (M's are
in `_mdn`, so a stage that loads no M does not depend on the model code)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from wmhri import checkpoints
from wmhri.controller import load_controller
from wmhri.env import ImageBank
from wmhri.errors import WmhriError
from wmhri.runtime import device_of
from wmhri.scenes import refuse_test_bank
from wmhri.task import INITIAL_STATES
from wmhri.vision import VAE, encode, load_vae, state_centroids


def load_vae_and_bank(
    vae: Path,
    images: Path,
    split: int | None = None,
    device: torch.device | str = "cpu",
    test_bank_ok: bool = False,
) -> tuple[VAE, ImageBank]:
    """V (on `device`) and the image bank (optionally one split), refusing a bank of another
    image size, and a test bank unless `test_bank_ok` (only evaluation may show it). M and
    C loaded for this V go on V's device."""
    model, _ = load_vae(vae)
    model.to(device)
    bank = ImageBank.load(images, split)
    if not test_bank_ok:
        refuse_test_bank(bank.role, images)
    if bank.size != model.cfg.size:
        raise WmhriError(
            f"{images}: images are {bank.size}x{bank.size} but {vae} was trained "
            f"on {model.cfg.size}x{model.cfg.size}; retrain V on this bank"
        )
    return model, bank


def made_for(v: VAE, vae: Path, path: Path, loaded, dim: int, mismatch: str, hint: str):
    """A model loaded for V (M or C): moved to V's device, refused when its input size
    (`dim`) or its provenance disagrees with V. `mismatch` says what its size is."""
    model, art = loaded
    model.to(device_of(v))
    if dim != v.cfg.latent:
        raise WmhriError(f"{path}: {mismatch} but {vae} has {v.cfg.latent}; {hint}")
    return model, art


def load_controller_for(controller: Path, vae: Path, v: VAE):
    """C and its artefact, refusing a C whose input size or provenance disagrees with V."""
    hint = "train the controller on this V"
    q, art = load_controller(controller)
    made_for(
        v,
        vae,
        controller,
        (q, art),
        q.cfg.obs_dim,
        f"C takes {q.cfg.obs_dim}-dimensional inputs",
        hint,
    )
    checkpoints.check_made_from(art, "vae", vae, hint)
    return q, art


def latent_landmarks(v: VAE, images: np.ndarray, states: np.ndarray):
    """The 12 state centroids of V's latents of the bank, and the initial-state latents."""
    mu = encode(v, images)[0]
    return state_centroids(mu, states), mu[np.isin(states, INITIAL_STATES)]
