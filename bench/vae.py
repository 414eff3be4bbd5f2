"""train-vae's cost per objective, side by side on the default bank.

Run `.venv/bin/python -m bench.vae [EPOCHS] [ROUNDS]` from the project root after `dvc repro`
(it reads data/images.h5). Each round trains V once per objective for EPOCHS epochs (default
10) in this one process, in alternating order, and the table gives each objective's median
seconds and its ratio to `reconstruct` (the paper's V) from the same rounds. The predictive
objectives' time includes their random-action play (2,000 episodes, as the ablation).
"""

from __future__ import annotations

import sys
import time

import numpy as np
import torch

from bench import print_ratio_table
from wmhri.env import ImageBank
from wmhri.explore import random_transitions
from wmhri.runtime import set_threads
from wmhri.training import FitConfig
from wmhri.vision import OBJECTIVES, PREDICTIVE, VAEConfig, train_vae

INTERACT = 2000


def seconds(objective: str, x: np.ndarray, s: np.ndarray, val: np.ndarray, epochs: int) -> float:
    torch.manual_seed(0)
    start = time.perf_counter()
    play = random_transitions(ImageBank(x, s), INTERACT, 0) if objective in PREDICTIVE else None
    cfg = VAEConfig(size=x.shape[1], objective=objective)
    gen = torch.Generator().manual_seed(0)
    train_vae(cfg, FitConfig(epochs, 32, 1e-3), x, val, gen, transitions=play)
    return time.perf_counter() - start


def main() -> None:
    epochs = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    set_threads()
    bank = ImageBank.load("data/images.h5", split=0)
    val = ImageBank.load("data/images.h5", split=1).images
    times: dict[str, list[float]] = {o: [] for o in OBJECTIVES}
    for r in range(rounds):
        order = OBJECTIVES if r % 2 == 0 else OBJECTIVES[::-1]
        for objective in order:
            times[objective].append(seconds(objective, bank.images, bank.states, val, epochs))
            print(f"round {r + 1} {objective}: {times[objective][-1]:.1f} s", flush=True)
    named = {f"`{o}`": t for o, t in times.items()}
    print_ratio_table(named, f"train-vae, {epochs} epochs", "`reconstruct`", ".1f")


if __name__ == "__main__":
    main()
