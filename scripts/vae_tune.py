"""Tune V's objective on a tuning seed's training bank: the validation probe, nothing else.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/vae_tune.py BANK OBJECTIVE EPOCHS HEAD_BATCH SEED
        [LATENT] [BALANCE] [JITTER]

BANK is a `generate-images` training bank of a tuning seed (0, 1 or 2; e.g. `wmhri
generate-images --style photo --seed 0 --out photo0.h5`). V is trained as train-vae would
(2,000 random-action play episodes for the predictive objectives) and the nearest-centroid
probe is taken on the bank's validation split, with the three worst confusions, and on the
training split itself (how far V overfits its 80 images a state). LATENT defaults to the
paper's 4, BALANCE (train-vae --balance) to 0, JITTER (a factor on augment.py's shift and
zoom, a tuning knob with no CLI option) to 1. The row is appended to
data/metrics/vae_tuning.json. No test bank is read.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from functools import partial
from pathlib import Path

from _runs import append_run, probe_fields

from wmhri import augment, vision
from wmhri.env import ImageBank
from wmhri.explore import random_transitions
from wmhri.runtime import seed_everything, set_threads
from wmhri.training import FitConfig
from wmhri.vision import PREDICTIVE, VAEConfig, probe_predictions, train_vae

OUT = Path("data/metrics/vae_tuning.json")
INTERACT = 2000


def main() -> None:
    bank_path, objective, epochs, head_batch, seed = sys.argv[1:6]
    epochs, head_batch, seed = int(epochs), int(head_batch), int(seed)
    latent = int(sys.argv[6]) if len(sys.argv) > 6 else 4
    balance = float(sys.argv[7]) if len(sys.argv) > 7 else 0.0
    jitter = float(sys.argv[8]) if len(sys.argv) > 8 else 1.0
    base = augment.AugmentConfig()
    milder = dataclasses.replace(base, shift=base.shift * jitter, zoom=base.zoom * jitter)
    vision.augment = partial(augment.augment, cfg=milder)  # what train_vae calls
    set_threads()
    train, val = ImageBank.load(bank_path, split=0), ImageBank.load(bank_path, split=1)
    gen = seed_everything(seed)
    play = random_transitions(train, INTERACT, seed) if objective in PREDICTIVE else None
    cfg = VAEConfig(latent, train.size, objective=objective, head_batch=head_batch, balance=balance)
    t0 = time.perf_counter()
    vae, _ = train_vae(cfg, FitConfig(epochs, 32, 1e-3), train.images, val.images, gen, "cpu", play)
    predicted = probe_predictions(vae, val.images, train.images, train.states)
    on_train = probe_predictions(vae, train.images, train.images, train.states)
    row = {
        "bank": Path(bank_path).name, "objective": objective, "epochs": epochs,
        "head_batch": head_batch, "seed": seed, "latent": latent, "balance": balance,
        "jitter": jitter,
        **probe_fields(predicted, val.states, train.names),
        "train_probe": float((on_train == train.states).mean()),
        "seconds": round(time.perf_counter() - t0), "threads": os.environ.get("OMP_NUM_THREADS"),
    }  # fmt: skip
    append_run(OUT, row)


if __name__ == "__main__":
    main()
