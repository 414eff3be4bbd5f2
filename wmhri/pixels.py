"""A model-free reference on pixels: DQN whose CNN learns from the TD loss alone (no V, no M).

The issue's yardstick for the real-trained controller on a hard image style is how many
real episodes a pixel DQN needs on the same images. This is that DQN, the project's own
machinery (`controller.DQN`: Double DQN, target network, Huber loss, epsilon schedule)
with a Q-network that reads images instead of latents. The replay buffer stores each
observation as its index into the bank (one float), so 50,000 transitions cost 400 kB, not
600 MB; the network looks the images up. As DrQ does, every image a gradient step sees is
randomly shifted, zoomed and colour-jittered (`augment.augment`); acting and the target
network (always under no_grad) see the images as they are.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import nn

from wmhri.augment import augment
from wmhri.controller import DQN, ControllerConfig
from wmhri.dyna import train_in_env
from wmhri.env import HRIEnv, ImageBank
from wmhri.evaluation import evaluate_on_bank, policy_accuracy
from wmhri.imagination import Curve, episodes_to_solve, first_perfect
from wmhri.task import N_ACTIONS
from wmhri.vision import to_tensor

CHANNELS = (16, 32, 64, 128)  # V's encoder: each stride-2 layer halves the side


class PixelQNet(nn.Module):
    """Q(image, .) from a bank index: the image looked up, a CNN like V's encoder, a head."""

    def __init__(self, images: np.ndarray, hidden: int, gen: torch.Generator | None) -> None:
        super().__init__()
        self.gen = gen  # augmentation's stream; None: never augment
        self.register_buffer("images", to_tensor(images), persistent=False)
        ch = (3, *CHANNELS)
        layers: list[nn.Module] = []
        for a, b in zip(ch[:-1], ch[1:], strict=True):
            layers += [nn.Conv2d(a, b, 4, 2, 1), nn.ReLU()]
        side = images.shape[1] // 2 ** len(CHANNELS)
        self.net = nn.Sequential(
            *layers,
            nn.Flatten(),
            nn.Linear(CHANNELS[-1] * side**2, hidden),
            nn.ReLU(),
            nn.Linear(hidden, N_ACTIONS),
        )

    def show(self, images: np.ndarray) -> None:
        """Look indices up in another bank (the test bank, for evaluation)."""
        self.images = to_tensor(images).to(self.images.device)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = self.images[obs[:, 0].long()]
        if self.gen is not None and torch.is_grad_enabled():  # a gradient step: jitter
            x = augment(x, self.gen)
        return self.net(x)


class IndexObserver:
    """The env's observation as its bank index: what the replay buffer stores."""

    recurrent = False

    def __init__(self, n_images: int) -> None:
        self.dim = 1
        self.latents = np.arange(n_images, dtype=np.float32)[:, None]

    def __call__(self, obs: Any, info: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        x = np.array([info["image_index"]], np.float32)
        return x, np.zeros_like(x)

    def input_sd(self, logvar: np.ndarray) -> np.ndarray:
        """An index is no draw of V's: no posterior to draw C's inputs from."""
        return np.zeros_like(logvar)


def train_pixel_dqn(
    bank: ImageBank,
    episodes: int,
    cfg: ControllerConfig,
    seed: int,
    jitter: bool = True,
    probe_every: int = 25,
    bar=None,
) -> tuple[DQN, Curve]:
    """DQN on `bank`'s pixels in the real env, `episodes` episodes; the greedy policy's
    accuracy on the bank's images is probed every `probe_every` episodes (a diagnostic,
    never learnt from)."""
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    q = PixelQNet(bank.images, cfg.hidden, gen if jitter else None)
    agent = DQN(cfg, np.random.default_rng([seed, 1]), q=q)  # its target runs under no_grad
    observer = IndexObserver(len(bank.images))

    def probe(a: DQN) -> float:
        return policy_accuracy(a.greedy, observer.latents, bank.states)

    env = HRIEnv(task=bank.task, image_bank=bank)
    curve, _, _ = train_in_env(
        agent, env, observer, episodes, seed, probe=probe, probe_every=probe_every, bar=bar
    )
    return agent, curve


def summary(curve: Curve) -> dict[str, Any]:
    """Episodes to solve (20 successes in a row), to a perfect probe, and real steps."""
    solved = episodes_to_solve(curve.successes)
    return {
        "episodes": len(curve.successes),
        "episodes_to_solve": solved,
        "real_steps_to_solve": None if solved is None else curve.real_steps[solved - 1],
        "episodes_to_accurate": first_perfect(curve),
        "final_probe": curve.probe_values[-1] if curve.probe_values else None,
        "real_steps": curve.real_steps[-1] if curve.real_steps else 0,
    }


def evaluate_pixels(
    agent: DQN, bank: ImageBank, runs: int, episodes: int, seed: int
) -> dict[str, object]:
    """The 10 x 100 protocol on `bank` (e.g. the test bank) with the greedy pixel policy."""
    agent.q.show(bank.images)
    observer = IndexObserver(len(bank.images))
    return evaluate_on_bank(lambda x: int(agent.greedy(x)[0]), observer, bank, runs, episodes, seed)
