"""Saving and loading model artefacts (V, M, C): config JSON plus weights as datasets."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from wmhri import artefacts
from wmhri.controller import ControllerConfig, QNet
from wmhri.errors import WmhriError
from wmhri.model import MDNConfig, WorldModel
from wmhri.modelio import config_from_json, config_to_json, load_weights, weights_of
from wmhri.vision import VAE, VAEConfig

_MODELS = {
    "vae": (VAEConfig, VAE),
    "mdn": (MDNConfig, WorldModel),
    "controller": (ControllerConfig, QNet),
}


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


def load(path: str | Path, kind: str) -> tuple[Any, artefacts.Artefact]:
    """Rebuild a model from its artefact's config and copy its weights in."""
    art = artefacts.read(path, kind)
    cfg_cls, module_cls = _MODELS[kind]
    cfg = config_from_json(cfg_cls, _tuples(art.attrs.get("config")), path)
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
