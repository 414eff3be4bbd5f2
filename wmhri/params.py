"""Validation of `params.yaml` before any stage runs: every key, its type and its range."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from wmhri.errors import WmhriError

# (type, low, high); None: unbounded. Strings list their allowed values instead.
Rule = tuple[type, float | None, float | None] | tuple[type, tuple[str, ...]]
_SOURCE: dict[str, Rule] = {
    "episodes": (int, 1, None),
    "epsilon_decay": (int, 0, None),
    "replay_ratio": (float, 1e-12, None),
    "epsilon_end": (float, 0.0, 1.0),
    "needs": (str, ()),
}
SEEDS = "seeds"  # a non-empty list of distinct seeds, each an int >= 0: checked below
TARGETS = "targets"  # a list of {source, metric, min | max}: checked below
SCHEMA: dict[str, Any] = {
    "seed": (int, 0, None),
    "seeds": SEEDS,
    "tuning_seeds": SEEDS,
    "images": {
        "test_seed": (int, 0, 2**32 - 1),
        "per_state": (int, 1, None),
        "size": (int, 16, 512),  # and a multiple of 16, for V: checked below
        "val_fraction": (float, 1e-9, 0.9),  # V needs validation images
    },
    "vae": {
        "latent": (int, 1, 64),
        "beta": (float, 0.0, None),
        "epochs": (int, 1, None),
        "batch_size": (int, 1, None),
        "lr": (float, 1e-12, None),
    },
    "collect": {
        "episodes": (int, 1, None),
        "policy": (str, ("random", "epsilon-greedy", "oracle-epsilon")),
        "epsilon": (float, 0.0, 1.0),
    },
    "mdn": {
        "components": (int, 1, None),
        "hidden": (int, 1, None),
        "epochs": (int, 1, None),
        "batch_size": (int, 1, None),
        "lr": (float, 1e-12, None),
        "val_fraction": (float, 1e-9, 0.9),
    },
    "controller": {
        "hidden": (int, 1, None),
        "gamma": (float, 0.0, 1.0),
        "lr": (float, 1e-12, None),
        "batch_size": (int, 1, None),
        "target_every": (int, 1, None),
        "temperature": (float, 1e-12, None),
        "parallel": (int, 1, None),
        "imagined_per_real": (int, 0, None),
        "imagine_until": (float, 0.0, 1.0),
        "model_epochs": (int, 1, None),
        "probe_every": (int, 1, None),
        "sources": {"real": _SOURCE, "dream": _SOURCE, "mixed": _SOURCE, "baseline": _SOURCE},
    },
    "dream": {
        "rollouts": (int, 1, None),
        "steps": (int, 1, None),
        "temperature": (float, 1e-12, None),
    },
    "evaluate": {
        "runs": (int, 1, None),
        "episodes": (int, 1, None),
        "split": (str, ("all", "train", "val")),
        "seed": (int, 0, None),
    },
    "report": {"targets": TARGETS},
}


def load_params(path: str | Path) -> dict[str, Any]:
    """Read and validate a params file; raise `WmhriError` naming the first bad key."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise WmhriError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise WmhriError(f"{path}: cannot be read as text ({exc.__class__.__name__})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise WmhriError(f"{path}: not valid YAML{where}; fix the syntax") from None
    _check(path, data, SCHEMA, "")
    if data["images"]["size"] % 16:
        raise WmhriError(
            f"{path}: 'images.size' must be a multiple of 16 (V halves it four "
            f"times), got {data['images']['size']}"
        )
    return data


def _check(path: Path, data: Any, schema: dict[str, Any], prefix: str) -> None:
    if not isinstance(data, dict):
        raise WmhriError(f"{path}: '{prefix.rstrip('.') or 'top level'}' must be a mapping")
    for key, rule in schema.items():
        name = prefix + key
        if key not in data:
            raise WmhriError(f"{path}: key '{name}' is missing; add it (see params.yaml)")
        if isinstance(rule, dict):
            _check(path, data[key], rule, name + ".")
        elif rule == SEEDS:
            _check_seeds(path, name, data[key])
        elif rule == TARGETS:
            _check_targets(path, name, data[key])
        else:
            _check_value(path, name, data[key], rule)
    unknown = sorted(set(data) - set(schema))
    if unknown:
        raise WmhriError(f"{path}: unknown key '{prefix}{unknown[0]}'; remove or rename it")


def _check_value(path: Path, name: str, value: Any, rule: Rule) -> None:
    kind = rule[0]
    ok = isinstance(value, kind) and not (kind is int and isinstance(value, bool))
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        ok = True
    if not ok:
        raise WmhriError(f"{path}: '{name}' must be {kind.__name__}, got {value!r}")
    if kind is str:
        allowed = rule[1]
        if allowed and value not in allowed:
            raise WmhriError(f"{path}: '{name}' must be one of {', '.join(allowed)}, got {value!r}")
        return
    low, high = rule[1], rule[2]
    if (low is not None and value < low) or (high is not None and value > high):
        bounds = [f">= {low}"] * (low is not None) + [f"<= {high}"] * (high is not None)
        raise WmhriError(f"{path}: '{name}' must be {' and '.join(bounds)}, got {value!r}")


def _check_seeds(path: Path, name: str, value: Any) -> None:
    ok = isinstance(value, list) and value and len(set(map(str, value))) == len(value)
    if not ok or not all(type(v) is int and v >= 0 for v in value):
        raise WmhriError(
            f"{path}: '{name}' must be a non-empty list of distinct ints >= 0, got {value!r}"
        )


def _check_targets(path: Path, name: str, value: Any) -> None:
    if not isinstance(value, list):
        raise WmhriError(f"{path}: '{name}' must be a list of targets, got {value!r}")
    for i, t in enumerate(value):
        bounds = [k for k in ("min", "max") if isinstance(t, dict) and k in t]
        ok = (
            isinstance(t, dict)
            and isinstance(t.get("source"), str)
            and isinstance(t.get("metric"), str)
            and len(bounds) == 1
            and set(t) == {"source", "metric", *bounds}
            and isinstance(t[bounds[0]], int | float)
        )
        if not ok:
            raise WmhriError(
                f"{path}: '{name}[{i}]' must be {{source, metric, min or max: number}}, got {t!r}"
            )
