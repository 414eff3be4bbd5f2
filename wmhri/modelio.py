"""Models as plain arrays: weights to and from HDF5 datasets, configs to and from JSON.

No pickle anywhere: a model is rebuilt from its config dataclass, then its parameters are
copied in from float32 arrays whose names and shapes must match exactly.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch
from torch import nn

from wmhri.errors import UsageError, WmhriError

C = TypeVar("C")


def weights_of(module: nn.Module) -> dict[str, np.ndarray]:
    """A module's state_dict as float32 numpy arrays."""
    return {k: v.detach().cpu().numpy().astype(np.float32) for k, v in module.state_dict().items()}


def load_weights(module: nn.Module, arrays: dict[str, np.ndarray], path: str | Path) -> None:
    """Copy `arrays` into `module`; names and shapes must match its state_dict."""
    expected = module.state_dict()
    if set(arrays) != set(expected):
        missing = sorted(set(expected) - set(arrays))
        raise WmhriError(
            f"{path}: weights do not match the model "
            f"(missing {missing[:2]}); the file is from another model"
        )
    for name, tensor in expected.items():
        if tuple(arrays[name].shape) != tuple(tensor.shape):
            raise WmhriError(
                f"{path}: weight '{name}' has shape {arrays[name].shape}, "
                f"the config implies {tuple(tensor.shape)}"
            )
    module.load_state_dict({k: torch.from_numpy(np.asarray(v)) for k, v in arrays.items()})


def config_to_json(cfg: Any) -> dict[str, Any]:
    return dataclasses.asdict(cfg)


def config_from_json(cls: type[C], data: Any, path: str | Path) -> C:
    """Rebuild a config dataclass, refusing unknown or missing fields."""
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    if not isinstance(data, dict) or not set(data) <= names:
        raise WmhriError(f"{path}: attribute 'config' does not describe a {cls.__name__}")
    try:
        return cls(**data)
    except (TypeError, ValueError) as exc:
        raise WmhriError(f"{path}: bad config ({exc})") from None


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
