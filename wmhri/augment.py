"""Batched, seeded image augmentation for training V (as RAD and DrQ do for pixel RL).

A camera that moves a little, zooms, or sees other light should not move V's latent. V
trained with `augment` encodes a randomly shifted, zoomed and colour-jittered copy of each
image and reconstructs the original, so what the jitter changes cannot be read back from the
latent and V stops spending latent dimensions on it. Everything runs on whole (B, 3, H, W)
tensors: one affine resampling and one colour transform per batch, no per-image loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch.nn import functional as F


@dataclass(frozen=True)
class AugmentConfig:
    """How far each random change may go (each drawn uniformly in +/- the value)."""

    shift: float = 0.08  # translation, as a fraction of the image side, per axis
    zoom: float = 0.1  # scale 1 +/- this
    brightness: float = 0.25  # all channels scaled by 1 +/- this
    colour: float = 0.1  # each channel scaled by a further 1 +/- this
    contrast: float = 0.25  # distance from the image's mean scaled by 1 +/- this


def augment(
    x: torch.Tensor, gen: torch.Generator, cfg: AugmentConfig = AugmentConfig()
) -> torch.Tensor:
    """Randomly shifted, zoomed and colour-jittered copies of x (B, 3, H, W) in [0, 1].

    Same shape, dtype and device as `x`; the random numbers come from `gen` (on the CPU, so
    a seed gives the same copies on any device). Borders are filled by replicating the edge.
    """
    b = len(x)

    def uniform(*shape: int) -> torch.Tensor:  # in [-1, 1]
        return (torch.rand(*shape, generator=gen) * 2 - 1).to(x.device, x.dtype)

    scale = 1 + cfg.zoom * uniform(b)  # (B,)
    theta = torch.zeros(b, 2, 3, device=x.device, dtype=x.dtype)
    theta[:, 0, 0] = theta[:, 1, 1] = 1 / scale  # output -> input coordinates: zoom in by scale
    theta[:, :, 2] = 2 * cfg.shift * uniform(b, 2)  # normalised coordinates span 2
    grid = F.affine_grid(theta, list(x.shape), align_corners=False)
    moved = F.grid_sample(x, grid, mode="bilinear", padding_mode="border", align_corners=False)
    gain = (1 + cfg.brightness * uniform(b, 1, 1, 1)) * (1 + cfg.colour * uniform(b, 3, 1, 1))
    contrast = 1 + cfg.contrast * uniform(b, 1, 1, 1)
    mean = moved.mean(dim=(1, 2, 3), keepdim=True)  # (B, 1, 1, 1)
    return ((moved - mean) * contrast + mean).mul(gain).clamp(0, 1)
