"""Every parameter's type and range, in one place: `load_params` checks a params file with
it before any stage runs, and `check_options` checks a stage's command-line options with
the same rules, so the two can never disagree."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from wmhri.errors import UsageError, WmhriError, check_range

# (type, low, high[, OPEN]); None: unbounded; OPEN: the low bound itself is excluded.
# Strings list their allowed values instead.
OPEN = "open"
Rule = tuple
SEED_MAX = 2**32 - 1
_SOURCE: dict[str, Rule] = {
    "episodes": (int, 1, None),
    "epsilon_decay": (int, 0, None),
    "replay_ratio": (float, 0.0, None, OPEN),
    "epsilon_end": (float, 0.0, 1.0),
    "needs": (str, ()),
}
_DREAM: dict[str, Rule] = _SOURCE | {  # what the sources that imagine set
    "optimism": (float, -5.0, 100.0, OPEN),  # above a wrong action's -5 (0: off)
    "optimism_where": (str, ("pair", "state")),  # wmhri.imagination.OPTIMISM_WHERE
}
# what the sources with real steps set: how a real step explores (a dream's is uniform)
_EXPLORE: dict[str, Rule] = {
    "explore": (str, ("uniform", "untried", "avoid", "settle", "unsolved"))
}
_REAL: dict[str, Rule] = _SOURCE | _EXPLORE  # wmhri.dyna.EXPLORE
_MIXED: dict[str, Rule] = _DREAM | _EXPLORE | {"imagine_until": (float, 0.0, 1.0)}
# Keys that moved, and where to: an old params file is told what to write instead
MOVED = {
    "controller.explore": "each source with real steps now sets its own: move it to "
    "controller.sources.real.explore, .mixed.explore and .baseline.explore (session 41)",
}
SEEDS = "seeds"  # a non-empty list of distinct seeds, each an int >= 0: checked below
TARGETS = "targets"  # a list of {source, metric, min | max}: checked below
ROUNDS = "rounds"  # a list (maybe empty) of distinct ints >= 1: checked below
SCHEMA: dict[str, Any] = {
    "task": (str, ("pickplace", "memory", "sequence")),
    "seed": (int, 0, SEED_MAX),
    "seeds": SEEDS,
    "tuning_seeds": SEEDS,
    "images": {
        "style": (str, ("render", "photo")),
        "test_seed": (int, 0, 2**32 - 1),
        "per_state": (int, 1, None),
        "size": (int, 16, 512),  # and a multiple of 16, for V: checked below
        "val_fraction": (float, 0.0, 0.9, OPEN),  # V needs validation images
    },
    "vae": {
        "latent": (int, 1, 64),
        "beta": (float, 0.0, None),
        "objective": (
            str,
            (
                "reconstruct",
                "augment",
                "predictive",
                "predictive-augment",
                "multistep",
                "multistep-free",
            ),  # fmt: skip
        ),
        "interact": (int, 0, None),
        "head_batch": (int, 1, None),
        "balance": (float, 0.0, 1.0),
        "epochs": (int, 1, None),
        "batch_size": (int, 1, None),
        "lr": (float, 0.0, None, OPEN),
        "min_probe": (float, 0.0, 1.0),
        "rounds": (int, 1, None),
        "round_episodes": (int, 1, None),
        "round_epsilon_floor": (float, 0.0, 1.0),
        "copies": (int, 0, 64),
    },
    "collect": {
        "episodes": (int, 1, None),
        "policy": (str, ("random", "epsilon-greedy", "oracle-epsilon")),
        "epsilon": (float, 0.0, 1.0),
        "epsilon_floor": (float, 0.0, 1.0),
    },
    "mdn": {
        "components": (int, 1, None),
        "hidden": (int, 1, None),
        "epochs": (int, 1, None),
        "batch_size": (int, 1, None),
        "lr": (float, 0.0, None, OPEN),
        "val_fraction": (float, 0.0, 0.9, OPEN),
        "fit_on": (str, ("train", "all")),
        "balance": (float, 0.0, 1.0),
        "ensemble": (int, 1, 64),
        "uncertainty": (str, ("ensemble", "dropout")),
        "dropout": (float, 0.0, 1.0, OPEN),
        "resample": (str, ("bootstrap", "none")),
        "arch": (str, ("mlp", "rnn")),
        "rnn_state": (int, 1, 1024),
        "min_any_action": (float, 0.0, 1.0),
        "min_margin": (float, 0.0, None),
        "transitions": (str, ()),
    },
    "iterate": {
        "rounds": ROUNDS,
        "episodes": (int, 1, None),
        "epsilon": (float, 0.0, 1.0),
        "imagined_episodes": (int, 1, None),
        "epsilon_decay": (int, 0, None),
        "first_imagined_episodes": (int, 1, None),
        "first_epsilon_decay": (int, 0, None),
        "optimism": (float, -5.0, 100.0, OPEN),  # above a wrong action's -5 (0: off)
    },
    "controller": {
        "hidden": (int, 1, None),
        "gamma": (float, 0.0, 1.0),
        "lr": (float, 0.0, None, OPEN),
        "batch_size": (int, 1, None),
        "target_every": (int, 1, None),
        "temperature": (float, 0.0, None, OPEN),
        "parallel": (int, 1, None),
        "imagined_per_real": (int, 0, None),
        "model_epochs": (int, 1, None),
        "model_refit_steps": (int, 0, None),
        "model_batch_size": (int, 1, None),
        "model_lr": (float, 0.0, None, OPEN),
        "model_ensemble": (int, 1, 64),
        "model_uncertainty": (str, ("ensemble", "dropout")),
        "gate_quantile": (float, 0.0, 1.0),
        "imagine_epsilon": (float, 0.0, 1.0),
        "act_plan": (int, 0, 4),
        "act_plan_samples": (int, 1, 64),
        "input_noise": (float, 0.0, None),  # a scale of V's posterior sd (0: V's mean)
        "restarts": (int, 1, 64),
        "imagined_reward": (str, ("class", "expected")),
        "probe_every": (int, 1, None),
        "sources": {"real": _REAL, "dream": _DREAM, "mixed": _MIXED, "baseline": _REAL},
    },
    "dream": {
        "rollouts": (int, 1, None),
        "steps": (int, 1, None),
        "temperature": (float, 0.0, None, OPEN),
    },
    "evaluate": {
        "runs": (int, 1, None),
        "episodes": (int, 1, None),
        "split": (str, ("all", "train", "val")),
        "seed": (int, 0, SEED_MAX),
        "plan": (int, 0, 4),
        "plan_samples": (int, 1, 64),
        "plan_reward": (str, ("class", "expected")),
        "plan_temperature": (float, 0.0, None, OPEN),
        "plan_source": (str, ("all", "real", "dream", "mixed", "baseline")),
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
        elif rule == ROUNDS:
            _check_rounds(path, name, data[key])
        else:
            _check_value(path, name, data[key], rule)
    unknown = sorted(set(data) - set(schema))
    if unknown:
        name = prefix + unknown[0]
        hint = MOVED.get(name, "remove or rename it")
        raise WmhriError(f"{path}: unknown key '{name}'; {hint}")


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
    try:
        _in_range(f"'{name}'", value, rule)
    except UsageError as exc:
        raise WmhriError(f"{path}: {exc}") from None


def _in_range(name: str, value: Any, rule: Rule) -> None:
    """Raise a `UsageError` naming `name` unless `value` obeys `rule` (numbers or choices)."""
    if rule[0] is str:
        if rule[1] and value not in rule[1]:
            raise UsageError(f"{name} must be one of {', '.join(rule[1])}, got {value!r}")
        return
    check_range(name, value, rule[1], rule[2], low_open=len(rule) > 3 and rule[3] == OPEN)


def rule_of(section: str, key: str) -> Rule:
    """The rule of `section.key` (`section` "" for a top-level key, "source" for a key of
    `controller.sources.<source>`)."""
    if section == "source":
        return _MIXED[key]
    return SCHEMA[key] if not section else SCHEMA[section][key]


def check_options(section: str, **values: Any) -> None:
    """Check command-line options against params.yaml's rules: `check_options("mdn",
    components=0)` raises `UsageError("--components must be >= 1, got 0")`."""
    for key, value in values.items():
        _in_range("--" + key.replace("_", "-"), value, rule_of(section, key))


def _check_seeds(path: Path, name: str, value: Any) -> None:
    ok = isinstance(value, list) and value and len(set(map(str, value))) == len(value)
    if not ok or not all(type(v) is int and v >= 0 for v in value):
        raise WmhriError(
            f"{path}: '{name}' must be a non-empty list of distinct ints >= 0, got {value!r}"
        )


def _check_rounds(path: Path, name: str, value: Any) -> None:
    ok = isinstance(value, list) and len(set(map(str, value))) == len(value)
    if not ok or not all(type(v) is int and v >= 1 for v in value):
        raise WmhriError(
            f"{path}: '{name}' must be a list of distinct ints >= 1 (or []), got {value!r}"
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
