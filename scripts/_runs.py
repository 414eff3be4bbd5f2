"""What the tuning scripts share: each appends its run as one row of a JSON file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from wmhri.report import t_interval
from wmhri.vision import probe_confusions


def append_run(path: Path, row: dict) -> None:
    """Add `row` to the {"runs": [...]} file at `path` (created when absent) and print it."""
    rows = json.loads(path.read_text())["runs"] if path.exists() else []
    path.write_text(json.dumps({"runs": [*rows, row]}, indent=2) + "\n")
    print(json.dumps(row))


def probe_fields(predicted: np.ndarray, states: np.ndarray, names: tuple[str, ...]) -> dict:
    """A row's probe figures: the nearest-centroid probe's accuracy on the validation states
    and its three worst confusions as [true, read as, fraction of the true state's images]."""
    pairs = probe_confusions(predicted, states, n_states=len(names))
    return {
        "val_probe": float((predicted == states).mean()),
        "confusions": [[names[t], names[p], round(f, 3)] for t, p, f in pairs],
    }


def success_spread(success: np.ndarray) -> dict:
    """Seeds' test success in a record: mean, std, t 95% interval, worst, all at 100%."""
    return {
        "success_mean": float(success.mean()),
        "success_std": float(success.std(ddof=1)),
        "success_t95": t_interval(success),
        "success_worst": float(success.min()),
        "all_100": bool((success >= 1.0).all()),
    }
