"""How many images of a bank a controller acts on wrongly: its greedy action on V's mean
latent of every image against the optimal action of the image's true state (a diagnostic:
the labels are read here only). One episode visits several images, so a C that misacts on
a few images of a bank fails a few episodes in a thousand there.

    .venv/bin/python scripts/misacted_images.py BANK.h5 CONTROLLER.h5 ... [--vae data/vae.h5]

Prints one JSON line per controller: the count, the bank's size and the count by state.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import torch

from stages._shared import load_controller_for, load_vae_and_bank
from wmhri.rollout import Observer
from wmhri.task import optimal_action


def misacted(bank_path: Path, controllers: list[Path], vae: Path) -> list[dict]:
    v, bank = load_vae_and_bank(vae, bank_path, None, "cpu", test_bank_ok=True)
    mu = torch.from_numpy(Observer(v, bank.images).latents)
    best = np.array([optimal_action(s) for s in bank.states])
    rows = []
    for c in controllers:
        q, _ = load_controller_for(c, vae, v)
        with torch.inference_mode():
            wrong = q(mu).argmax(1).numpy() != best
        by_state = {bank.names[s]: int(n) for s in range(len(bank.names))
                    if (n := (wrong & (bank.states == s)).sum())}  # fmt: skip
        rows.append({"controller": str(c), "misacted": int(wrong.sum()), "images": len(wrong),
                     "by_state": by_state})  # fmt: skip
    return rows


def main(args: list[str]) -> None:
    vae = Path("data/vae.h5")
    if "--vae" in args:
        i = args.index("--vae")
        vae, args = Path(args[i + 1]), args[:i] + args[i + 2 :]
    for row in misacted(Path(args[0]), [Path(a) for a in args[1:]], vae):
        print(json.dumps(row))


if __name__ == "__main__":
    main(sys.argv[1:])
