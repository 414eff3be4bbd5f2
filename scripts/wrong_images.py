"""Which images controllers get wrong, and whether V or C is to blame.

For controllers that read V's latent alone (an observable task's C, not one on a recurrent
M's h), every image of a bank is one decision: C's greedy action on its latent, against the
optimal action of its state. The states are read here as a diagnostic only. For each image
some C gets wrong it prints how many of the controllers get it wrong, V's nearest-centroid
probe (centroids of the training bank's latents, as train-vae's probe) and the image's probe
margin: its distance to the nearest other state's centroid over that to its own (below 1 the
probe errs too), with its rank among the bank's images (0: the least separated).

    .venv/bin/python scripts/wrong_images.py [--images B] [--train data/images.h5] \
        [--out F.json] data/controllers/real-1*.h5

An image most controllers get wrong at a wide margin is one C's boundaries share a gap at; an
image at rank 0 is one V itself places among another state's images.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from stages._shared import load_controller_for, load_vae_and_bank
from wmhri.env import ImageBank
from wmhri.rollout import Observer
from wmhri.task import optimal_action
from wmhri.vision import nearest, state_centroids

VAE = Path("data/vae.h5")


def margins(latents: np.ndarray, states: np.ndarray, centroids: np.ndarray) -> np.ndarray:
    """Each latent's distance to the nearest centroid of another state over its distance to
    its own state's centroid (N,): below 1 exactly where the nearest-centroid probe errs."""
    d = np.sqrt(((latents[:, None, :] - centroids[None]) ** 2).sum(-1))  # (N, S)
    rows = np.arange(len(latents))
    own = d[rows, states]
    d[rows, states] = np.inf
    return d.min(1) / np.maximum(own, 1e-12)


def wrong_table(
    actions: np.ndarray, states: np.ndarray, optimal: np.ndarray, margin: np.ndarray
) -> list[dict]:
    """Every image some controller gets wrong: `actions` (C, N) greedy actions of C
    controllers, `optimal` (S,) each state's right action. Most-often-wrong first."""
    wrong = actions != optimal[states][None]  # (C, N)
    rank = np.empty(len(margin), np.int64)
    rank[np.argsort(margin, kind="stable")] = np.arange(len(margin))
    rows = [
        {
            "image": int(i),
            "state": int(states[i]),
            "wrong_in": int(wrong[:, i].sum()),
            "margin": float(margin[i]),
            "margin_rank": int(rank[i]),
        }
        for i in np.flatnonzero(wrong.any(0))
    ]
    return sorted(rows, key=lambda r: (-r["wrong_in"], r["margin"]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("controllers", nargs="+", type=Path)
    parser.add_argument("--images", type=Path, default=Path("data/test-images.h5"))
    parser.add_argument("--train", type=Path, default=Path("data/images.h5"))
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    v, bank = load_vae_and_bank(VAE, args.images, None, "cpu", test_bank_ok=True)
    train = ImageBank.load(args.train)
    latents = Observer(v, bank.images).latents
    centroids = state_centroids(Observer(v, train.images).latents, train.states, len(bank.names))
    margin = margins(latents, bank.states, centroids)
    optimal = np.array([optimal_action(s) for s in range(len(bank.names))])
    actions = []
    for path in args.controllers:
        q, _ = load_controller_for(path, VAE, v)
        if q.cfg.obs_dim != latents.shape[1]:
            raise SystemExit(f"{path}: reads more than V's latent (a recurrent M's h?)")
        with torch.inference_mode():
            actions.append(q(torch.from_numpy(latents.astype(np.float32))).argmax(1).numpy())
    actions = np.stack(actions)
    rows = wrong_table(actions, bank.states, optimal, margin)
    probe = nearest(latents, centroids)
    for r in rows:  # the state V's probe reads the image as
        r["probe_state"] = int(probe[r["image"]])
    per_c = (actions != optimal[bank.states][None]).sum(1)
    n = len(bank.states)
    for path, k in zip(args.controllers, per_c, strict=True):
        print(f"{path}: wrong on {k} of {n} images ({k / n:.4%})")
    print(f"probe errors (margin < 1): {int((margin < 1).sum())} of {n}")
    for r in rows:
        print(
            f"  image {r['image']} ({bank.names[r['state']]}): wrong in {r['wrong_in']} of "
            f"{len(actions)} controllers, margin {r['margin']:.2f} (rank {r['margin_rank']}), "
            f"probe reads {bank.names[r['probe_state']]}"
        )
    if args.out:
        record = {
            "images": str(args.images),
            "n_images": n,
            "controllers": [str(p) for p in args.controllers],
            "wrong_per_controller": per_c.tolist(),
            "wrong_ids_per_controller": [
                np.flatnonzero(a != optimal[bank.states]).tolist() for a in actions
            ],
            "probe_errors": int((margin < 1).sum()),
            "wrong_images": [
                r
                | {"state_name": bank.names[r["state"]], "probe_name": bank.names[r["probe_state"]]}  # noqa: E501
                for r in rows
            ],
        }
        args.out.write_text(json.dumps(record, indent=1) + "\n")


if __name__ == "__main__":
    main()
