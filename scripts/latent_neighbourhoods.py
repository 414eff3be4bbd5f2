"""How well "near in V's latent" tells a state's images apart, the test every explorer and
pessimism's tried-pair check makes (`KNOWN_RADIUS`): for each radius, the share of an
image's own state's other images within it (recall) and the share of the images within it
that show its state (purity), and each state's spread against its nearest other state.
The labels only score V. Run after `dvc repro train-vae`.

    .venv/bin/python scripts/latent_neighbourhoods.py [VAE] [IMAGES]
"""

from __future__ import annotations

import json
import sys

import numpy as np
import torch

from stages._shared import load_vae_and_bank
from wmhri.known import KNOWN_RADIUS
from wmhri.runtime import set_threads
from wmhri.vision import encode, state_centroids

RADII = (0.25, 0.5, 0.75, KNOWN_RADIUS, 1.25, 1.5)


def neighbourhoods(mu: np.ndarray, states: np.ndarray, radii=RADII) -> dict:
    """Per radius, recall (mean over images) and purity (over all near pairs), the states'
    spread (mean distance to their centroid) and nearest other centroid, and the share of
    images whose nearest other image shows their state."""
    d = torch.cdist(torch.from_numpy(mu), torch.from_numpy(mu)).numpy()
    np.fill_diagonal(d, np.inf)
    same = states[:, None] == states[None]
    rows = []
    for r in radii:
        near = d <= r
        recall = (near & same).sum(1) / np.maximum(same.sum(1) - 1, 1)
        rows.append(
            {
                "radius": r,
                "own_state_within": float(recall.mean()),
                "purity": float((near & same).sum() / max(near.sum(), 1)),
            }
        )
    n = int(states.max()) + 1
    centroids = state_centroids(mu, states, n)
    spread = [
        float(np.linalg.norm(mu[states == s] - c, axis=1).mean()) for s, c in enumerate(centroids)
    ]
    gaps = np.linalg.norm(centroids[:, None] - centroids[None], axis=2)
    np.fill_diagonal(gaps, np.inf)
    return {
        "radii": rows,
        "spread": spread,
        "nearest_other_centroid": gaps.min(1).tolist(),
        "nearest_image_same_state": float((states[d.argmin(1)] == states).mean()),
    }


def main(vae: str = "data/vae.h5", images: str = "data/images.h5") -> None:
    set_threads()
    v, bank = load_vae_and_bank(vae, images)
    out = neighbourhoods(encode(v, bank.images)[0], bank.states)
    for row in out["radii"]:
        print(f"radius {row['radius']:.2f}: own state's images within it "
              f"{row['own_state_within']:.3f}, images within it of the same state "
              f"{row['purity']:.4f}")  # fmt: skip
    print(json.dumps({k: v for k, v in out.items() if k != "radii"}))


if __name__ == "__main__":
    main(*sys.argv[1:])
