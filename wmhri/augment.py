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


@dataclass(frozen=True)
class Jitter:
    """One draw of augment's random changes for n images (each field's first axis is n)."""

    scale: torch.Tensor  # (n,) zoom
    shift: torch.Tensor  # (n, 2) translation in normalised coordinates
    gain: torch.Tensor  # (n, 3, 1, 1) brightness times each channel's colour
    contrast: torch.Tensor  # (n, 1, 1, 1)

    def take(self, index: torch.Tensor) -> Jitter:
        """The changes of rows `index` (so one view can be repeated over a batch)."""
        return Jitter(self.scale[index], self.shift[index], self.gain[index], self.contrast[index])


def draw_jitter(n: int, gen: torch.Generator, cfg: AugmentConfig = AugmentConfig()) -> Jitter:
    """n draws of the changes, from `gen` (on the CPU, so a seed gives the same on any device)."""

    def uniform(*shape: int) -> torch.Tensor:  # in [-1, 1]
        return torch.rand(*shape, generator=gen) * 2 - 1

    scale = 1 + cfg.zoom * uniform(n)
    shift = 2 * cfg.shift * uniform(n, 2)  # normalised coordinates span 2
    gain = (1 + cfg.brightness * uniform(n, 1, 1, 1)) * (1 + cfg.colour * uniform(n, 3, 1, 1))
    return Jitter(scale, shift, gain, 1 + cfg.contrast * uniform(n, 1, 1, 1))


def apply_jitter(x: torch.Tensor, jitter: Jitter) -> torch.Tensor:
    """x (B, 3, H, W) in [0, 1] changed by `jitter` (B rows): same shape, dtype and device.
    Borders are filled by replicating the edge."""
    b = len(x)
    theta = torch.zeros(b, 2, 3, device=x.device, dtype=x.dtype)
    theta[:, 0, 0] = theta[:, 1, 1] = 1 / jitter.scale.to(x.device, x.dtype)  # zoom in by scale
    theta[:, :, 2] = jitter.shift.to(x.device, x.dtype)
    grid = F.affine_grid(theta, list(x.shape), align_corners=False)
    moved = F.grid_sample(x, grid, mode="bilinear", padding_mode="border", align_corners=False)
    mean = moved.mean(dim=(1, 2, 3), keepdim=True)  # (B, 1, 1, 1)
    contrast = jitter.contrast.to(x.device, x.dtype)
    return ((moved - mean) * contrast + mean).mul(jitter.gain.to(x.device, x.dtype)).clamp(0, 1)


def augment(
    x: torch.Tensor, gen: torch.Generator, cfg: AugmentConfig = AugmentConfig()
) -> torch.Tensor:
    """Randomly shifted, zoomed and colour-jittered copies of x (B, 3, H, W) in [0, 1].

    Same shape, dtype and device as `x`; the random numbers come from `gen` (on the CPU, so
    a seed gives the same copies on any device). Borders are filled by replicating the edge.
    """
    return apply_jitter(x, draw_jitter(len(x), gen, cfg))


VIEW_SEED = 0  # the generator of every V's fixed views (fixed_views)


def fixed_views(k: int, cfg: AugmentConfig = AugmentConfig()) -> Jitter:
    """The k changes a V with `copies: k` reads every image through: drawn once from
    VIEW_SEED, the same for every image, batch and V, so an image's latent never depends on
    which batch it came in or on a generator's state. Drawn one view at a time, so the first
    k of a longer list are these k."""
    gen = torch.Generator().manual_seed(VIEW_SEED)
    rows = [draw_jitter(1, gen, cfg) for _ in range(k)]
    fields = ("scale", "shift", "gain", "contrast")
    empty = draw_jitter(0, gen, cfg)
    return Jitter(
        *(torch.cat([getattr(r, f) for r in rows] or [getattr(empty, f)]) for f in fields)
    )
