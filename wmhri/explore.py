"""Play in the real env for a V that learns what predicts rewards.

No V is needed to act at random, so `random_transitions` can be recorded before V exists;
`learned_transitions` is the next round's play, by the label-free DQN that a first V's
latents teach (World Models' iteration, applied to V). Both are real interaction and are
counted as such (`train-vae` reports them).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from wmhri.controller import behaviour
from wmhri.env import HRIEnv, ImageBank
from wmhri.rollout import Observer, run_episodes
from wmhri.task import N_ACTIONS, REWARD_VALUES
from wmhri.vision import VAE


def random_transitions(bank: ImageBank, episodes: int, seed: int) -> dict[str, np.ndarray]:
    """`episodes` episodes of uniformly random actions on `bank`'s images.

    Returns per step: `image_index` and `next_image_index` (into `bank`), `action`,
    `reward_class` (index into `task.REWARD_VALUES`) and `done` (the episode ended). The
    env alone knows the states; nothing here returns them.
    """
    return played_transitions(bank, episodes, seed, lambda info, rng: int(rng.integers(N_ACTIONS)))


def played_transitions(
    bank: ImageBank,
    episodes: int,
    seed: int,
    choose: Callable[[dict, np.random.Generator], int],
) -> dict[str, np.ndarray]:
    """`episodes` episodes on `bank`'s images, each action `choose(info, rng)`, in
    `random_transitions`' columns. `info` is the env's step info, which holds the true
    state: a chooser that reads it is a diagnostic (scripts/vae_play.py's oracle), never a
    label-free method. `rng` is one stream seeded apart from the env's."""
    env = HRIEnv(task=bank.task, image_bank=bank)
    rng = np.random.default_rng([seed, 2])  # apart from the env's own stream
    rows: list[tuple[int, int, int, int, bool]] = []
    _, info = env.reset(seed=seed)
    for _ in range(episodes):
        done = False
        while not done:
            action = choose(info, rng)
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


def learned_transitions(
    vae: VAE,
    bank: ImageBank,
    episodes: int,
    seed: int,
    epsilon_floor: float,
    device="cpu",
    bar=None,
) -> dict[str, np.ndarray]:
    """`episodes` episodes of `collect`'s epsilon-greedy DQN, learning as it acts from
    `vae`'s latents of `bank`'s images (exploration decaying to `epsilon_floor`), in
    `random_transitions`' columns. The DQN reads rewards only, never the state. Its Q-net,
    numpy and env streams are seeded as `wmhri collect --seed SEED` seeds them (torch's
    global stream is left as it was), so this is that command's play, but on `bank` (collect
    plays on the whole image file; train-vae gives the training split)."""
    env, observer = HRIEnv(task=bank.task, image_bank=bank), Observer(vae, bank.images)
    rng = np.random.default_rng([seed, 1])  # collect's stream, apart from the env's
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)  # collect's seed_everything(seed), for the Q-net
        choose, on_step = behaviour(
            "epsilon-greedy", rng, 0.0, observer.dim, device, epsilon_floor=epsilon_floor
        )
        rec = run_episodes(env, observer, choose, episodes, seed, on_step, bar=bar).arrays()
    return {
        "image_index": rec["image_index"],
        "action": rec["action"],
        "reward_class": np.array([REWARD_VALUES.index(float(r)) for r in rec["reward"]], np.int64),
        "next_image_index": rec["next_image_index"],
        "done": rec["terminated"].astype(np.float32),
    }
