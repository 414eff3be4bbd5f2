"""How well R-MAX's "untried pair" test (`wmhri.imagination.untried_pairs`: no real input
of M's data within a radius took the action) points at what M's data lack. The true states
are read only to score (a diagnostic; no learner sees them).

    .venv/bin/python scripts/known_pairs.py VAE.h5 BANK.h5 M.h5 TRANSITIONS.h5 [RADIUS ...]

M is an rnn M (C's input [z, h], h from M run over each episode) or an mlp M (z), and
TRANSITIONS.h5 what it learnt from. The optimal policy plays 300 episodes on BANK
(evaluation seed 5000); at each visited input, for each radius (default 0.5 0.75 1 1.25),
prints how often the test flags:
- the holes: the optimal action in a state where M's data never took it;
- the optimal action elsewhere (optimism there is wasted, or worse);
- any action elsewhere, and every (input, action) pair elsewhere.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

from stages._shared import load_vae_and_bank
from wmhri import artefacts
from wmhri.env import HRIEnv
from wmhri.known import untried_pairs
from wmhri.model import load_mdn
from wmhri.rnn import RECURRENT, inputs_along
from wmhri.rollout import Observer, RecurrentObserver, run_episodes
from wmhri.tasks import get_task


def visited_inputs(vae: Path, bank_path: Path, model) -> tuple[np.ndarray, np.ndarray, str]:
    """C's inputs and true states along 300 optimally played episodes on the bank."""
    v, bank = load_vae_and_bank(vae, bank_path, test_bank_ok=True)
    task = get_task(bank.task)
    observer = Observer(v, bank.images)
    if isinstance(model, RECURRENT):
        observer = RecurrentObserver(observer, model)
    xs, states = [], []

    def choose(x: np.ndarray, state: int, episode: int) -> int:
        xs.append(x.copy())
        states.append(state)
        return task.optimal_action(state)

    run_episodes(HRIEnv(task=bank.task, image_bank=bank), observer, choose, 300, 5000)
    return np.array(xs, np.float32), np.array(states), bank.task


def main(vae: Path, bank: Path, mdn: Path, transitions: Path, radii: list[float]) -> None:
    model, _ = load_mdn(mdn)
    tr = artefacts.read(transitions, "transitions").data
    recurrent = isinstance(model, RECURRENT)
    known = torch.from_numpy(inputs_along(model, tr) if recurrent else tr["mu"])
    took = torch.from_numpy(tr["action"].astype(np.int64))
    x, states, name = visited_inputs(vae, bank, model)
    task = get_task(name)
    best = np.array([task.optimal_action(int(s)) for s in states])
    tried = {(int(s), int(a)) for s, a in zip(tr["state"], tr["action"], strict=True)}
    hole = np.array([(int(s), int(a)) not in tried for s, a in zip(states, best, strict=True)])
    print(f"{len(x)} visits, {hole.sum()} of them at a hole "
          f"({len({int(s) for s in states[hole]})} states); {len(known)} known inputs")  # fmt: skip
    xt = torch.from_numpy(x)
    for r in radii:
        flags = np.stack(
            [untried_pairs(known, took, xt, torch.full((len(x),), a), r).numpy() for a in range(4)],
            1,
        )
        right = flags[np.arange(len(x)), best]
        rest = ~hole
        at_hole = f"{right[hole].mean():.3f}" if hole.any() else "n/a"
        print(f"radius {r:g}: holes flagged {at_hole}; elsewhere optimal action "
              f"{right[rest].mean():.3f}, any action {flags[rest].any(1).mean():.3f}, "
              f"pairs {flags[rest].mean():.3f}")  # fmt: skip


if __name__ == "__main__":
    if len(sys.argv) < 5:
        raise SystemExit(__doc__)
    paths = [Path(p) for p in sys.argv[1:5]]
    main(*paths, [float(r) for r in sys.argv[5:]] or [0.5, 0.75, 1.0, 1.25])
