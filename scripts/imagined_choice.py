"""Choosing a dream C without labels: each C's greedy success inside its own M
(`wmhri.imagination.imagined_success`) beside its real test-bank success, per M, and
which C each signal keeps (README: "Restarts against one longer C"). The greedy success
is `train-controller`'s own check (the same imagined episodes and draws, M's default
temperature 1); a C whose metrics record it must agree, else this stops.

    .venv/bin/python scripts/imagined_choice.py OUT.json DIR:SEEDS [DIR:SEEDS ...]

DIR holds M (`mdn.h5`) and, for each C seed S in SEEDS (e.g. 10-14), `dream-S.h5`, its
training metrics `dream-S.json` (final_success_rate, the in-M training success with
exploration) and its evaluation `eval-dream-S.json` (success on the test bank). Writes
per M and C the signals and the real success, and per M the C each signal keeps (ties to
the lower seed).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import torch

from wmhri.controller import load_controller
from wmhri.imagination import DreamConfig, imagined_success
from wmhri.learn import CHECK_SEED, IMAGINED_CHECK
from wmhri.model import load_mdn
from wmhri.rnn import RECURRENT, WithState


def in_model(c_path: Path, model, initial: np.ndarray) -> float:
    q, _ = load_controller(c_path)

    @torch.inference_mode()
    def greedy(x: np.ndarray) -> np.ndarray:
        return q(torch.from_numpy(x.astype(np.float32))).argmax(-1).numpy()

    gen, rng = torch.Generator().manual_seed(CHECK_SEED), np.random.default_rng(CHECK_SEED)
    return imagined_success(greedy, model, initial, IMAGINED_CHECK, DreamConfig(), gen, rng)


def keep(rows: list[dict], key: str) -> dict:
    return max(rows, key=lambda r: (r[key], -r["seed"]))


def choose(specs: list[str]) -> dict:
    """Per M (DIR:SEEDS), every C's signals and real success, and the C each signal keeps."""
    torch.set_num_threads(1)
    per_m = {}
    for spec in specs:
        d, seeds = spec.split(":")
        lo, hi = map(int, seeds.split("-"))
        d = Path(d)
        model, art = load_mdn(d / "mdn.h5")
        recurrent = isinstance(model, RECURRENT)
        dyn = WithState(model) if recurrent else model
        initial = art["initial_latents"]
        initial = dyn.start(initial) if recurrent else initial
        rows = []
        for s in range(lo, hi + 1):
            train = json.loads((d / f"dream-{s}.json").read_text())
            real = json.loads((d / f"eval-dream-{s}.json").read_text())["success_rate"]
            figure = in_model(d / f"dream-{s}.h5", dyn, initial)
            if "imagined_success" in train and train["imagined_success"] != figure:
                raise SystemExit(f"{d}/dream-{s}.json: the stage's figure differs from this")
            rows.append(
                {
                    "seed": s,
                    "imagined_success": figure,
                    "final_success_rate": train["final_success_rate"],
                    "real": real,
                }
            )
        name = f"{d.parent.name}/{d.name}:{seeds}"
        per_m[name] = {
            "rows": rows,
            "kept_imagined": keep(rows, "imagined_success"),
            "kept_final": keep(rows, "final_success_rate"),
            "mean_real": float(np.mean([r["real"] for r in rows])),
        }
        print(
            name,
            [(r["seed"], r["imagined_success"], r["final_success_rate"], r["real"]) for r in rows],
            flush=True,
        )
    return per_m


def main(out: Path, specs: list[str]) -> None:
    out.write_text(json.dumps(choose(specs), indent=1))


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2:])
