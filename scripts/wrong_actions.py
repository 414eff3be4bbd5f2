"""Where a controller goes wrong in the real env: its wrong actions by true state.

Runs the paper's protocol (10 runs x 100 episodes, greedy; seeds as `wmhri evaluate`'s) on
a controller of `pickplace` and counts, for each state, the visits and the decisions that
were not the optimal action. The true states are read here as a diagnostic only. A C that
reads a recurrent M's h gets it as `wmhri evaluate` gives it (M run over the real latents).

    .venv/bin/python scripts/wrong_actions.py data/controllers/dream-13.h5 [IMAGES] [SEED]
"""

from __future__ import annotations

import collections
import sys
from pathlib import Path

import numpy as np

from stages._mdn import memory_model_for
from stages._shared import load_controller_for, load_vae_and_bank
from wmhri.controller import greedy_policy
from wmhri.env import HRIEnv
from wmhri.rollout import Observer, RecurrentObserver, run_episodes
from wmhri.task import ACTION_NAMES, optimal_action

VAE, MDN = Path("data/vae.h5"), Path("data/mdn.h5")


def main(ctrl: Path, images: Path, seed: int, runs: int = 10, episodes: int = 100) -> None:
    v, bank = load_vae_and_bank(VAE, images, None, "cpu", test_bank_ok=True)
    q, art = load_controller_for(ctrl, VAE, v)
    observer = Observer(v, bank.images)
    rnn = memory_model_for(art, ctrl, MDN, VAE, v, {})
    if rnn is not None:
        observer = RecurrentObserver(observer, rnn)
    policy, env = greedy_policy(q), HRIEnv(task=bank.task, image_bank=bank)
    visits, wrong = collections.Counter(), collections.Counter()

    def choose(x: np.ndarray, state: int, episode: int) -> int:
        a = policy(x)
        visits[state] += 1
        if a != optimal_action(state):
            wrong[state, a] += 1
        return a

    rates = [np.mean(run_episodes(env, observer, choose, episodes, seed + r).successes)
             for r in range(runs)]  # fmt: skip
    print(f"{ctrl}: success {np.mean(rates):.1%} on {images} (seed {seed})")
    for (state, a), n in wrong.most_common():
        right = ACTION_NAMES[optimal_action(state)]
        print(f"  {bank.names[state]}: {ACTION_NAMES[a]} instead of {right} "
              f"in {n} of {visits[state]} visits")  # fmt: skip


if __name__ == "__main__":
    args = sys.argv[1:]
    main(
        Path(args[0]),
        Path(args[1]) if len(args) > 1 else Path("data/test-images.h5"),
        int(args[2]) if len(args) > 2 else 5000,
    )
