"""V's nearest-centroid probe when each image is read as the mean of V's latent means over
itself and K jittered copies (test-time augmentation with augment.py's jitter, which the
`augment`, `predictive-augment` and `multistep` objectives train V on), a tuning
diagnostic: nothing in the pipeline reads images this way yet. Centroids come from the
training bank's training split read the same way; the probe then reads the training bank's
validation split and every image of EVAL_BANK (a bank made for tuning: a test bank is
refused). The labels only score V.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probe_views.py VAE EVAL_BANK TRAIN_BANK K,K,...
"""

from __future__ import annotations

import sys
import time

import numpy as np
import torch
from _runs import probe_fields

from stages._shared import load_vae_and_bank
from wmhri.augment import augment
from wmhri.env import ImageBank
from wmhri.runtime import set_threads
from wmhri.vision import nearest, state_centroids, to_tensor


@torch.inference_mode()
def encode_views(vae, images: np.ndarray, k: int, seed: int, batch: int = 256) -> np.ndarray:
    """(N, D): the mean of V's latent means over each image and k jittered copies of it
    (k = 0: V's own encoding), the copies drawn from `seed`."""
    vae.eval()
    gen, out = torch.Generator().manual_seed(seed), []
    for start in range(0, len(images), batch):
        x = to_tensor(images[start : start + batch])
        views = [vae.encode(x)[0]] + [vae.encode(augment(x, gen))[0] for _ in range(k)]
        out.append(torch.stack(views).mean(0))
    return torch.cat(out).numpy()


def main() -> None:
    if len(sys.argv) != 5:
        raise SystemExit(__doc__)
    set_threads()
    vae, common = load_vae_and_bank(sys.argv[1], sys.argv[2])  # refuses a test bank
    train, val = ImageBank.load(sys.argv[3], split=0), ImageBank.load(sys.argv[3], split=1)
    for k in (int(x) for x in sys.argv[4].split(",")):
        start = time.perf_counter()
        centroids = state_centroids(encode_views(vae, train.images, k, seed=0), train.states)
        for name, bank in (("validation split", val), ("eval bank", common)):
            predicted = nearest(encode_views(vae, bank.images, k, seed=1), centroids)
            f = probe_fields(predicted, bank.states, bank.names)
            print(f"K={k} {name}: probe {f['val_probe']:.4f} on {len(bank.states)} images, "
                  f"most confused {f['confusions']}", flush=True)  # fmt: skip
        print(f"K={k}: {time.perf_counter() - start:.0f} s", flush=True)


if __name__ == "__main__":
    main()
