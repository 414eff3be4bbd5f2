"""Models <-> artefacts: a model's config as JSON, its weights as plain float32 datasets.

No pickle anywhere: a model is rebuilt from its config dataclass, then its parameters are
copied in from arrays whose names and shapes must match exactly. This module imports no
model: each model module has its own loader (`vision.load_vae`, `model.load_mdn`,
`controller.load_controller`), so a stage depends only on the models it loads.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch
from torch import nn

from wmhri import artefacts
from wmhri.errors import WmhriError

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


def save(
    path: str | Path,
    kind: str,
    module: Any,
    data: dict[str, np.ndarray],
    *,
    params: dict[str, Any],
    inputs: dict[str, str | Path],
    attrs: dict[str, Any] | None = None,
) -> Path:
    """Write a model artefact: its config, its weights and `data`."""
    return artefacts.write(
        path,
        kind,
        data,
        params=params,
        weights=weights_of(module),
        inputs=artefacts.provenance(inputs),
        attrs={"config": config_to_json(module.cfg), **(attrs or {})},
    )


def load(
    path: str | Path, kind: str, cfg_cls: type, module_cls: Any, classes_of: Any = None
) -> tuple[Any, artefacts.Artefact]:
    """Rebuild a `module_cls` from its artefact's `cfg_cls` config and copy its weights in
    (`classes_of(config dict) -> (cfg_cls, module_cls)` picks them by the config, for a kind
    with several architectures)."""
    art = artefacts.read(path, kind)
    raw = _tuples(art.attrs.get("config"))
    if classes_of is not None and isinstance(raw, dict):
        cfg_cls, module_cls = classes_of(raw)
    cfg = config_from_json(cfg_cls, raw, path)
    try:
        module = module_cls(cfg)
    except (ValueError, RuntimeError, TypeError) as exc:
        raise WmhriError(f"{path}: config cannot build a model ({exc})") from None
    load_weights(module, art.weights, path)
    module.eval()
    return module, art


def _tuples(cfg: Any) -> Any:
    """JSON turns tuples into lists; configs are frozen dataclasses with tuple fields."""
    if isinstance(cfg, dict):
        return {k: tuple(v) if isinstance(v, list) else v for k, v in cfg.items()}
    return cfg


def check_made_from(art: artefacts.Artefact, role: str, path: str | Path, hint: str) -> None:
    """Refuse `art` unless its `role` input is the file at `path` (same SHA-256)."""
    recorded = [i for i in art.inputs if i.get("role") == role]
    if recorded and recorded[0].get("sha256") != artefacts.sha256(path):
        raise WmhriError(
            f"{art.path} was made from another {role} than {path} "
            f"(provenance hashes differ); {hint}"
        )
