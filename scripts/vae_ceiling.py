"""What V's encoder could reach on a bank if it were told the states: a diagnostic ceiling.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/vae_ceiling.py BANK [EPOCHS] [JITTER] [CHANNELS]

V's encoder (the same convolutions and 4-d mean as train-vae's V) is trained with the state
labels themselves: a linear layer on the latent mean, cross-entropy against the 12 states,
on the bank's training split, with augment.py's jitter when JITTER is 1 (default). Then the
nearest-centroid probe train-vae reports, on the validation split, and the linear layer's
accuracy there. No label-free V can be expected to beat this: the labels are exactly what
the probe scores. It is never a method (no stage reads state labels to train); it tells
whether a probe target is within reach of the encoder and the number of images at all.
The row is appended to data/metrics/vae_ceiling.json. No test bank is read.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import torch
from _runs import append_run, probe_fields
from torch import nn
from torch.nn import functional as F

from wmhri.augment import augment
from wmhri.env import ImageBank
from wmhri.runtime import seed_everything, set_threads
from wmhri.vision import VAE, VAEConfig, probe_predictions, to_tensor

OUT = Path("data/metrics/vae_ceiling.json")


def fit_labels(logits, params, x, states, epochs: int, gen, jitter: bool = True) -> None:
    """Train `params` so that `logits(images)` predict the state labels: cross-entropy, Adam
    at 1e-3, minibatches of 32 in a fresh order each epoch from `gen`, each minibatch
    jittered by augment.py (from `gen` too) when `jitter`. x: float images (N, 3, H, W)."""
    opt = torch.optim.Adam(params, 1e-3)
    y = torch.from_numpy(states)
    for _ in range(epochs):
        order = torch.randperm(len(x), generator=gen)
        for start in range(0, len(x), 32):
            i = order[start : start + 32]
            loss = F.cross_entropy(logits(augment(x[i], gen) if jitter else x[i]), y[i])
            opt.zero_grad()
            loss.backward()
            opt.step()


def main() -> None:
    bank_path = sys.argv[1]
    epochs = int(sys.argv[2]) if len(sys.argv) > 2 else 60
    jitter = bool(int(sys.argv[3])) if len(sys.argv) > 3 else True
    channels = tuple(int(c) for c in sys.argv[4].split(",")) if len(sys.argv) > 4 else None
    set_threads()
    train, val = ImageBank.load(bank_path, split=0), ImageBank.load(bank_path, split=1)
    gen = seed_everything(0)
    cfg = VAEConfig(4, train.size, **({} if channels is None else {"channels": channels}))
    vae, read = VAE(cfg), nn.Linear(cfg.latent, len(train.names))
    params = [*vae.encoder.parameters(), *vae.to_stats.parameters(), *read.parameters()]
    x = to_tensor(train.images)
    t0 = time.perf_counter()
    fit_labels(lambda b: read(vae.encode(b)[0]), params, x, train.states, epochs, gen, jitter)
    vae.eval()
    predicted = probe_predictions(vae, val.images, train.images, train.states)
    with torch.no_grad():
        linear = read(vae.encode(to_tensor(val.images))[0]).argmax(1).numpy()
    row = {
        "bank": Path(bank_path).name, "images_per_state_train": int(len(x) // len(train.names)),
        "seed": 0, "epochs": epochs, "jitter": jitter, "channels": list(cfg.channels),
        **probe_fields(predicted, val.states, train.names),
        "val_linear": float((linear == val.states).mean()), "val_images": len(val.states),
        "seconds": round(time.perf_counter() - t0),
    }  # fmt: skip
    append_run(OUT, row)


if __name__ == "__main__":
    main()
