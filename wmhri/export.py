"""Recorded transitions as a Minari dataset, for offline-RL users and their baselines.

One Minari episode per recorded episode: `observations` are the bank images the env showed
(steps + 1 of them), with `actions`, `rewards`, `terminations` and `truncations`; `infos`
carry V's latent of each observation and its index in the image bank. Minari is an optional
extra (`pip install 'wmhri[minari]'`).
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np

from wmhri.errors import WmhriError
from wmhri.task import N_ACTIONS


def episode_buffers(tr: dict[str, np.ndarray], images: np.ndarray) -> list[dict]:
    """Episodes as Minari's buffers hold them (plain dicts, so this needs no minari) from a
    transitions artefact's arrays and the bank it showed."""
    buffers = []
    for e in np.unique(tr["episode"]):
        rows = np.flatnonzero(tr["episode"] == e)
        rows = rows[np.argsort(tr["step"][rows])]
        shown = np.append(tr["image_index"][rows], tr["next_image_index"][rows[-1]])
        latents = np.concatenate([tr["mu"][rows], tr["next_mu"][rows[-1:]]])
        buffers.append(
            {
                "observations": images[shown],  # (steps + 1, H, W, 3)
                "actions": tr["action"][rows],
                "rewards": tr["reward"][rows].astype(np.float64),
                "terminations": tr["terminated"][rows],
                "truncations": tr["truncated"][rows],
                "infos": {"latent": latents, "image_index": shown},
            }
        )
    return buffers


def export_minari(
    tr: dict[str, np.ndarray], images: np.ndarray, folder: Path, dataset_id: str, **metadata
):
    """Write the dataset `dataset_id` under `folder` (Minari's datasets root); returns it.
    Load it back with `MINARI_DATASETS_PATH=folder` and `minari.load_dataset(dataset_id)`."""
    try:
        import minari
        from gymnasium import spaces
        from minari.data_collector import EpisodeBuffer
    except ImportError:
        raise WmhriError(
            "--format minari needs the minari package; pip install 'wmhri[minari]'"
        ) from None
    if (tr["image_index"] < 0).any() or (tr["next_image_index"] < 0).any():
        raise WmhriError(
            "the transitions hold observations that were not bank images (no image index); "
            "collect them from an image bank"
        )
    metadata = {
        "author": "wmhri",
        "description": "wmhri's recorded transitions: bank images, actions, rewards, "
        "terminations, truncations; infos hold V's latent and the image index",
        **metadata,
    }
    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(folder)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # Minari's notes on optional metadata
            return minari.create_dataset_from_buffers(
                dataset_id,
                [EpisodeBuffer(**b) for b in episode_buffers(tr, images)],
                observation_space=spaces.Box(0, 255, images.shape[1:], np.uint8),
                action_space=spaces.Discrete(N_ACTIONS),
                jpeg_encoding=False,  # Minari's default is lossy JPEG; the images stay exact
                **metadata,
            )
    finally:
        if previous is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous
