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
from wmhri.tasks import get_task
from wmhri.vision import VAE, encode, load_vae, state_centroids


def load_vae_and_bank(
    vae: Path,
    images: Path,
    split: int | None = None,
    device: torch.device | str = "cpu",
    test_bank_ok: bool = False,
    task: str | None = None,
) -> tuple[VAE, ImageBank]:
    """V (on `device`) and the image bank (optionally one split), refusing a bank of another
    image size or (given `task`) of another task, and a test bank unless `test_bank_ok`
    (only evaluation may show it). M and C loaded for this V go on V's device."""
    model, _ = load_vae(vae)
    model.to(device)
    bank = ImageBank.load(images, split)
    if not test_bank_ok:
        refuse_test_bank(bank.role, images)
    if task is not None and bank.task != task:
        raise WmhriError(
            f"{images}: is a bank of task '{bank.task}', not of --task {task}; "
            f"generate-images --task {task} (or give --task {bank.task})"
        )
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
    """C and its artefact, refusing a C whose input size or provenance disagrees with V.
    A C with memory reads [z, h] (`memory` = h's size; its M: `_mdn.memory_model_for`)."""
    hint = "train the controller on this V"
    q, art = load_controller(controller)
    latent = q.cfg.obs_dim - art.attrs.get("memory", 0)
    made_for(v, vae, controller, (q, art), latent, f"C takes {latent}-dimensional latents", hint)
    checkpoints.check_made_from(art, "vae", vae, hint)
    return q, art


def latent_landmarks(bank: ImageBank, v: VAE):
    """The centroid of V's latents of each view of the bank, and the latents of the views
    the task starts in."""
    mu, task = encode(v, bank.images)[0], get_task(bank.task)
    starts = [task.view_of[s] for s in task.initial]
    return state_centroids(mu, bank.states, len(bank.names)), mu[np.isin(bank.states, starts)]


def check_task(art, path: Path, task: str, hint: str) -> None:
    """Refuse an artefact made for another task than `task` (its `task` attribute; older
    artefacts are pickplace's)."""
    made = art.attrs.get("task", "pickplace")
    if made != task:
        raise WmhriError(f"{path}: was made for task '{made}', not '{task}'; {hint}")
