"""Where and how the networks run: the device, the seeds, the threads."""

from __future__ import annotations

import os

import torch
from torch import nn

from wmhri.errors import UsageError

DEVICES = ("auto", "cpu", "cuda")


def device_of(module: nn.Module) -> torch.device:
    """Where a module's parameters live; library functions move their inputs there."""
    return next(module.parameters()).device


def resolve_device(name: str) -> torch.device:
    """The `--device` option: `auto` picks CUDA when present; tests and CI run on the CPU."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name not in DEVICES:
        raise UsageError(f"--device must be auto, cpu or cuda, got {name!r}")
    if name == "cuda" and not torch.cuda.is_available():
        raise UsageError("--device cuda: no CUDA device is available; use --device cpu")
    return torch.device(name)


def seed_everything(seed: int) -> torch.Generator:
    """Seed torch once, visibly; returns a generator for data order and sampling."""
    if not 0 <= seed < 2**32:
        raise UsageError(f"--seed must be in 0..{2**32 - 1}, got {seed}")
    torch.manual_seed(seed)
    return torch.Generator().manual_seed(seed)


def set_threads() -> None:
    """Use every core for intra-op work (2 on the CI machine) unless the user says otherwise."""
    if "OMP_NUM_THREADS" not in os.environ:
        torch.set_num_threads(max(1, os.cpu_count() or 1))
