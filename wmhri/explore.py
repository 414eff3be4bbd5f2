"""Random-action play in the real env, for a V that learns what predicts rewards.

No V is needed to act at random, so these transitions can be recorded before V exists; they
are real interaction and are counted as such (`train-vae` reports them).
"""

from __future__ import annotations

import numpy as np

from wmhri.env import HRIEnv, ImageBank
from wmhri.task import N_ACTIONS, REWARD_VALUES


def random_transitions(bank: ImageBank, episodes: int, seed: int) -> dict[str, np.ndarray]:
    """`episodes` episodes of uniformly random actions on `bank`'s images.

    Returns per step: `image_index` and `next_image_index` (into `bank`), `action`,
    `reward_class` (index into `task.REWARD_VALUES`) and `done` (the episode ended). The
    env alone knows the states; nothing here returns them.
    """
    env = HRIEnv(task=bank.task, image_bank=bank)
    rng = np.random.default_rng([seed, 2])  # apart from the env's own stream
    rows: list[tuple[int, int, int, int, bool]] = []
    _, info = env.reset(seed=seed)
    for _ in range(episodes):
        done = False
        while not done:
            action = int(rng.integers(N_ACTIONS))
            _, reward, terminated, truncated, info2 = env.step(action)
            done = terminated or truncated
            rows.append((info["image_index"], action, REWARD_VALUES.index(reward),
                         info2["image_index"], terminated))  # fmt: skip
            info = info2
        _, info = env.reset()
    cols = list(zip(*rows, strict=True))
    return {
        "image_index": np.array(cols[0], np.int64),
        "action": np.array(cols[1], np.int64),
        "reward_class": np.array(cols[2], np.int64),
        "next_image_index": np.array(cols[3], np.int64),
        "done": np.array(cols[4], np.float32),
    }
