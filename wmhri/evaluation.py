"""The paper's protocol: runs x episodes in the real env with greedy actions."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from wmhri.env import HRIPickPlaceEnv
from wmhri.rollout import Observer, run_episodes

Policy = Callable[[np.ndarray], int]  # latent -> action


def evaluate_policy(
    policy: Policy,
    env: HRIPickPlaceEnv,
    observer: Observer,
    runs: int,
    episodes: int,
    seed: int,
    bar: Callable | None = None,
) -> dict[str, object]:
    """Success = the episode ends in a correct handover. Run r is seeded `seed + r`."""
    rates, returns, lengths = [], [], []
    for r in bar(range(runs), runs) if bar else range(runs):
        rec = run_episodes(env, observer, lambda x, s, ep: policy(x), episodes, seed + r)
        rates.append(float(np.mean(rec.successes)))
        returns += rec.returns
        lengths += list(np.diff([0, *rec.real_steps]))
    return {
        "success_rate": float(np.mean(rates)),
        "success_std": float(np.std(rates)),
        "per_run": rates,
        "mean_return": float(np.mean(returns)),
        "mean_length": float(np.mean(lengths)),
        "runs": runs,
        "episodes": episodes,
    }
