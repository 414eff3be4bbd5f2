"""M from recorded transitions in one call: the episode split, the fit, the diagnostics.

The stage `train-mdn` reads the transitions, calls `learn_world_model`, and writes what it
returns. The true states in the transitions serve the fidelity diagnostic only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from wmhri.model import (
    MDNConfig,
    WorldModel,
    heldout_metrics,
    train_world_model,
    transition_batch,
    transition_fidelity,
)
from wmhri.task import TaskConfig, transition_table
from wmhri.training import FitConfig


def held_out_episodes(episode: np.ndarray, fraction: float, rng: np.random.Generator):
    """(T,) True for the transitions of `fraction` of the episodes (at least one, never all)."""
    episodes = np.unique(episode)
    n_held = min(len(episodes) - 1, max(1, int(round(fraction * len(episodes)))))
    return np.isin(episode, rng.permutation(episodes)[:n_held])


@dataclass
class LearntModel:
    """A trained M, its loss curve, its held-out report and its dream start latents."""

    model: WorldModel
    curve: np.ndarray  # (epochs, 3): epoch, train loss, held-out loss
    report: dict[str, Any]  # held-out NLL, reward / termination accuracy, fidelity
    initial: np.ndarray  # (episodes, D): every recorded episode's first latent


def learn_world_model(
    tr: dict[str, np.ndarray],
    cfg: MDNConfig,
    fit_cfg: FitConfig,
    val_fraction: float,
    centroids: np.ndarray,
    gen: torch.Generator,
    rng: np.random.Generator,
    device: torch.device | str = "cpu",
) -> LearntModel:
    """Fit M on the training episodes of `tr` (a transitions artefact's arrays), keeping the
    epoch best on the held-out ones, and measure it there. `centroids` (12, D), V's state
    centroids, map sampled latents to states for the fidelity diagnostic."""
    is_val = held_out_episodes(tr["episode"], val_fraction, rng)
    batch = transition_batch(
        tr["mu"], tr["action"], tr["reward"], tr["next_mu"], tr["terminated"], tr["logvar"]
    )
    train = {k: t[torch.from_numpy(~is_val)] for k, t in batch.items()}
    val = {k: t[torch.from_numpy(is_val)] for k, t in batch.items()}
    model, curve = train_world_model(cfg, fit_cfg, train, val, gen, device=device)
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
    # dreams start where recorded episodes started: no label picks the start latents
    return LearntModel(model, curve, report, tr["mu"][tr["step"] == 0])
