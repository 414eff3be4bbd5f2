"""Label-free: how well an rnn M's reward head reproduces the rewards recorded in its own
data (the training episodes and the held-out ones alike), the +5s above all: a rare
order's rewarded end that M misreads here is one it may misread where a dream C asks.
No state label is read.

    .venv/bin/python scripts/recorded_rewards.py M.h5 TRANSITIONS.h5
"""

from __future__ import annotations

import sys

import h5py
import numpy as np
import torch

from wmhri.learn_model import episode_states
from wmhri.model import REWARDS, load_mdn


@torch.no_grad()
def recorded_reward_probs(model, tr: dict[str, np.ndarray]):
    """(T, 4) M's reward-class probabilities at every recorded step, h from M's own run over
    the episode so far, and the order (T,) of their rows in `tr` (by episode and step)."""
    h, order = episode_states(model, tr, np.ones(len(tr["reward"]), bool))
    z, a = torch.from_numpy(tr["mu"][order]), torch.from_numpy(tr["action"][order])
    rows = range(0, len(z), 8192)
    return torch.cat(
        [model.reward_probs(z[i : i + 8192], a[i : i + 8192], h[i : i + 8192]) for i in rows]
    ), order


if __name__ == "__main__":
    model = load_mdn(sys.argv[1])[0].eval()
    if not hasattr(model, "states"):
        raise SystemExit(f"error: {sys.argv[1]} is an mlp M; this script reads an rnn M's h")
    with h5py.File(sys.argv[2], "r") as f:
        tr = {k: f[k][()] for k in ("mu", "action", "reward", "episode", "step")}
    probs, order = recorded_reward_probs(model, tr)
    reward = tr["reward"][order]
    said, five = REWARDS[probs.argmax(-1)].numpy(), np.isclose(reward, 5.0)
    p5 = probs[:, int(np.flatnonzero(np.isclose(REWARDS.numpy(), 5.0))[0])].numpy()[five]
    print(
        f"{sys.argv[1]}: {five.sum()} recorded +5 steps, {(p5 < 0.5).sum()} with P(+5) < 0.5 "
        f"(lowest {p5.min():.3f}, mean {p5.mean():.3f}); every recorded reward named right on "
        f"{np.isclose(said, reward).mean():.2%} of {len(reward)} steps"
    )
