"""Can the photos be read at all? A supervised classifier's accuracy on images it never saw.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/photo_readable.py TRAIN_BANK TEST_BANK \
        [--epochs N] [--per-state K] [--latent D] [--hidden H] [--seed S]

A diagnostic, never a method: the classifier learns from the state labels, which no stage
may read. It answers the question issue 12's ≥ 99% probe target rests on: how much of the
12 states' identity survives the `photo` style's nuisance. Two read-outs of the same CNN as
V's encoder (its convolutions, augment.py's jitter, Adam at 1e-3, batch 32):

- `--latent D` (default 4): V's 4-d latent mean, then a linear layer (vae_ceiling.py's
  reference), scored by train-vae's nearest-centroid probe on the test bank's images with
  the training images' centroids, and by its own linear layer;
- `--latent 0 --hidden H`: no bottleneck: the flattened features, a hidden layer of H
  units, 12 logits; its arg-max on the test bank.

Every image the test bank holds is scored (both of its splits), and the misread ones are
written as a PNG sheet (true state above, read-as below) beside the JSON row appended to
data/metrics/photo_readable.json. `--per-state K` keeps the first K training images of
each state, so one large bank gives the curve against the number of images.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np
import torch
from _runs import append_run
from torch import nn
from vae_ceiling import fit_labels

from wmhri.env import ImageBank
from wmhri.runtime import seed_everything, set_threads
from wmhri.vision import VAE, VAEConfig, probe_confusions, probe_predictions, to_tensor

OUT = Path("data/metrics/photo_readable.json")


def load_all(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple]:
    """A bank's training images and states, its validation images and states, its names."""
    a, b = ImageBank.load(path, split=0), ImageBank.load(path, split=1)
    if a.role == "test":  # diagnostics choose nothing on the reported images
        raise SystemExit(f"{path} is a test bank: use a tuning bank (a seed of its own)")
    return a.images, a.states, b.images, b.states, a.names


def first_per_state(states: np.ndarray, k: int) -> np.ndarray:
    """Indices of each state's first k images."""
    return np.concatenate([np.flatnonzero(states == s)[:k] for s in np.unique(states)])


def sheet(images: np.ndarray, true: np.ndarray, read: np.ndarray, names, path: Path) -> None:
    """Up to 48 misread images in a grid, each captioned 'true / read as' (state indices)."""
    tiles = []
    for img, t, r in list(zip(images, true, read, strict=True))[:48]:
        tile = cv2.resize(img, (128, 128), interpolation=cv2.INTER_NEAREST)
        tile = np.pad(tile, ((0, 28), (0, 4), (0, 0)), constant_values=255)
        for row, text in enumerate((names[t], names[r])):
            cv2.putText(tile, text, (2, 140 + 12 * row), cv2.FONT_HERSHEY_PLAIN, 0.75, 0, 1)
        tiles.append(tile)
    if not tiles:
        return
    while len(tiles) % 8:
        tiles.append(np.full_like(tiles[0], 255))
    rows = [np.concatenate(tiles[i : i + 8], 1) for i in range(0, len(tiles), 8)]
    cv2.imwrite(str(path), np.concatenate(rows, 0)[..., ::-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("train_bank")
    ap.add_argument("test_bank")
    ap.add_argument("--epochs", type=int, default=60)
    ap.add_argument("--per-state", type=int, default=0, help="0: every training image")
    ap.add_argument("--latent", type=int, default=4, help="0: no bottleneck")
    ap.add_argument("--hidden", type=int, default=256)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sheet", default="")
    args = ap.parse_args()
    set_threads()
    xs, ys, _, _, names = load_all(args.train_bank)  # the training split only
    if args.per_state:
        keep = first_per_state(ys, args.per_state)
        xs, ys = xs[keep], ys[keep]
    ta, tsa, tb, tsb, _ = load_all(args.test_bank)
    test_x, test_y = np.concatenate([ta, tb]), np.concatenate([tsa, tsb])
    gen = seed_everything(args.seed)
    cfg = VAEConfig(max(args.latent, 1), xs.shape[1])
    vae = VAE(cfg)
    flat = cfg.channels[-1] * vae.bottom**2
    if args.latent:
        read = nn.Linear(cfg.latent, len(names))
        params = [*vae.encoder.parameters(), *vae.to_stats.parameters(), *read.parameters()]

        def logits(x):
            return read(vae.encode(x)[0])
    else:
        hidden = nn.Linear(flat, args.hidden)
        read = nn.Sequential(hidden, nn.ReLU(), nn.Linear(args.hidden, len(names)))
        params = [*vae.encoder.parameters(), *read.parameters()]

        def logits(x):
            return read(vae.encoder(x))

    t0 = time.perf_counter()
    fit_labels(logits, params, to_tensor(xs), ys, args.epochs, gen)
    vae.eval()
    with torch.no_grad():
        tx = to_tensor(test_x)
        read_as = torch.cat([logits(tx[s : s + 512]).argmax(1) for s in range(0, len(tx), 512)])
        read_as = read_as.numpy()
        row = {
            "train_bank": Path(args.train_bank).name, "test_bank": Path(args.test_bank).name,
            "train_images_per_state": int(len(ys) // len(names)), "test_images": len(test_y),
            "latent": args.latent, "hidden": None if args.latent else args.hidden,
            "epochs": args.epochs, "seed": args.seed,
            "test_readout": float((read_as == test_y).mean()),
        }  # fmt: skip
    if args.latent:
        probe = probe_predictions(vae, test_x, xs, ys)
        row["test_probe"] = float((probe == test_y).mean())
    wrong = np.flatnonzero(read_as != test_y)
    pairs = probe_confusions(read_as, test_y, top=5, n_states=len(names))
    row["confusions"] = [[names[t], names[p], round(f, 4)] for t, p, f in pairs]
    row["seconds"] = round(time.perf_counter() - t0)
    if args.sheet:
        sheet(test_x[wrong], test_y[wrong], read_as[wrong], names, Path(args.sheet))
    append_run(OUT, row)


if __name__ == "__main__":
    main()
