"""Where a mixed run's time goes: cProfile of one `train-controller --source mixed` run.

The pipeline's V and bank (`dvc repro` first), params.yaml's mixed settings, seed 3 (no
tuning or reporting seed), one of three settings: `default`, or the gated run with an
`ensemble` or `dropout` online M (`--model-ensemble 5 --gate-quantile 0.9 --imagine-until
1.0 --imagine-epsilon 0.3`). Prints the wall time and the functions by cumulative time.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/profile_mixed.py dropout
"""

from __future__ import annotations

import cProfile
import dataclasses
import pstats
import sys
import time
from pathlib import Path

import yaml

from stages._shared import load_vae_and_bank
from wmhri.learn import Settings, from_params, learn
from wmhri.runtime import resolve_device, seed_everything, set_threads

GATED = dict(model_ensemble=5, gate_quantile=0.9, imagine_until=1.0, imagine_epsilon=0.3)


def main(kind: str, seed: int = 3, rows: int = 25) -> None:
    params = yaml.safe_load(Path("params.yaml").read_text())
    s = Settings(source="mixed", **from_params(params, "mixed"))
    over = {} if kind == "default" else GATED | {"model_uncertainty": kind}
    s = dataclasses.replace(s, seed=seed, **over).resolved()
    v, bank = load_vae_and_bank(Path("data/vae.h5"), Path("data/images.h5"))
    set_threads()
    gen, profile = seed_everything(seed), cProfile.Profile()
    start = time.perf_counter()
    profile.enable()
    learn(s, v, bank, gen, resolve_device("cpu"), None, None)
    profile.disable()
    print(f"{kind}: {time.perf_counter() - start:.1f} s under the profiler")
    pstats.Stats(profile).sort_stats("cumulative").print_stats(rows)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "dropout")
