"""Episodes in the real env: observations turned into latents, transitions recorded."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from wmhri.env import HRIEnv
from wmhri.task import N_ACTIONS, N_STATES, optimal_action
from wmhri.vision import VAE, encode


class Observer:
    """Maps env observations to controller inputs: V's latent (mu, logvar), or one-hot state.

    Bank images are encoded once, in one batch, and looked up by `info["image_index"]`; any
    other image is encoded when it is seen. It keeps no memory (`RecurrentObserver` does).
    """

    recurrent = False

    def __init__(
        self,
        vae: VAE | None = None,
        bank_images: np.ndarray | None = None,
        n_states: int = N_STATES,
    ) -> None:
        self.vae = vae
        self.dim = vae.cfg.latent if vae is not None else n_states
        self._mu = self._logvar = None
        if vae is not None and bank_images is not None:
            self._mu, self._logvar = encode(vae, bank_images)

    @property
    def latents(self) -> np.ndarray | None:
        """V's mean latent of every bank image (N, D), when a bank was given."""
        return self._mu

    def __call__(self, obs: Any, info: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        if self.vae is None:
            onehot = np.zeros(self.dim, np.float32)
            onehot[int(obs)] = 1.0
            return onehot, np.zeros_like(onehot)
        idx = info.get("image_index", -1)
        if self._mu is not None and idx >= 0:
            return self._mu[idx], self._logvar[idx]
        mu, logvar = encode(self.vae, np.asarray(obs)[None])
        return mu[0], logvar[0]

    def input_sd(self, logvar: np.ndarray) -> np.ndarray:
        """V's posterior standard deviation of each input dimension (0 for a one-hot state)."""
        if self.vae is None:
            return np.zeros_like(logvar)
        return np.exp(0.5 * np.asarray(logvar, np.float32))

    def reset(self) -> None:
        """A new episode starts (nothing to forget here)."""

    def advance(self, action: int) -> None:
        """The action taken on the last observation (nothing to remember here)."""


class RecurrentObserver:
    """C's input [z, h] in the real env: V's latent and a recurrent M's state h, which M
    updates from each (z, action) as the episode goes, from h = 0 at its start."""

    recurrent = True

    def __init__(self, base: Observer, model) -> None:
        self.base, self.model = base, model
        self.dim = base.dim + model.memory
        self.latents = None  # C's input depends on the past: no lookup table per image
        self.reset()

    def reset(self) -> None:
        self._h = self.model.initial_state(1)
        self._z: np.ndarray | None = None

    def __call__(self, obs: Any, info: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        z, logvar = self.base(obs, info)
        self._z = z
        h = self._h[0].cpu().numpy()
        return np.concatenate([z, h]), np.concatenate([logvar, np.zeros_like(h)])

    def input_sd(self, logvar: np.ndarray) -> np.ndarray:
        """V's posterior sd for z's dimensions; 0 for h's (M's state is no draw of V's)."""
        z = self.base.input_sd(logvar[: self.base.dim])
        return np.concatenate([z, np.zeros(self.dim - self.base.dim, np.float32)])

    @torch.inference_mode()
    def advance(self, action: int) -> None:
        z = torch.from_numpy(self._z[None]).to(self._h.device)
        self._h = self.model.advance(z, torch.tensor([action], device=z.device), self._h)[0]


Chooser = Callable[[np.ndarray, int, int], int]  # (latent, true state, episode) -> action


@dataclass
class Record:
    """Transitions and the per-episode learning curve of a run in the real env."""

    columns: dict[str, list] = field(
        default_factory=lambda: {
            k: []
            for k in (
                "mu",
                "logvar",
                "next_mu",
                "next_logvar",
                "action",
                "reward",
                "terminated",
                "truncated",
                "episode",
                "step",
                "state",
                "next_state",
                "image_index",
                "next_image_index",
            )
        }
    )
    returns: list[float] = field(default_factory=list)
    successes: list[bool] = field(default_factory=list)
    real_steps: list[int] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        dtypes = {
            "action": np.int64,
            "reward": np.float32,
            "terminated": bool,
            "truncated": bool,
            "episode": np.int64,
            "step": np.int64,
            "state": np.int64,
            "next_state": np.int64,
            "image_index": np.int64,
            "next_image_index": np.int64,
        }
        return {k: np.asarray(v, dtypes.get(k, np.float32)) for k, v in self.columns.items()}

    def coverage(self, n_states: int = N_STATES) -> np.ndarray:
        """(n_states, 4) count of each (state, action) pair seen."""
        c = np.zeros((n_states, N_ACTIONS), np.int64)
        np.add.at(c, (self.columns["state"], self.columns["action"]), 1)
        return c


def run_episodes(
    env: HRIEnv,
    observer: Observer,
    choose: Chooser,
    episodes: int,
    seed: int,
    on_step: Callable[..., None] | None = None,
    on_episode: Callable[[int], None] | None = None,
    bar: Callable | None = None,
) -> Record:
    """Run `episodes` episodes; `on_step(x, logvar, a, r, x2, terminated)` lets a learner learn."""
    rec, total_steps = Record(), 0
    # an observer with memory hears of each episode's start and of each action taken
    reset, advance = getattr(observer, "reset", None), getattr(observer, "advance", None)
    env.reset(seed=seed)
    episode_iter = range(episodes) if bar is None else bar(range(episodes), episodes)
    for ep in episode_iter:
        obs, info = env.reset()
        if reset is not None:
            reset()
        x, lv = observer(obs, info)
        ret, t = 0.0, 0
        while True:
            a = int(choose(x, info["state"], ep))
            if advance is not None:
                advance(a)
            obs, r, term, trunc, info2 = env.step(a)
            x2, lv2 = observer(obs, info2)
            for key, v in zip(
                rec.columns,
                (
                    *(x, lv, x2, lv2, a, r, term, trunc, ep, t, info["state"], info2["state"]),
                    *(info.get("image_index", -1), info2.get("image_index", -1)),
                ),
                strict=True,
            ):
                rec.columns[key].append(v)
            if on_step is not None:
                on_step(x, lv, a, r, x2, term)
            ret, t, total_steps = ret + r, t + 1, total_steps + 1
            x, lv, info = x2, lv2, info2
            if term or trunc:
                break
        rec.returns.append(ret)
        rec.successes.append(bool(info.get("success", False)))
        rec.real_steps.append(total_steps)
        if on_episode is not None:
            on_episode(ep)
    return rec


def random_chooser(rng: np.random.Generator) -> Chooser:
    return lambda x, s, ep: int(rng.integers(N_ACTIONS))


def oracle_chooser(
    rng: np.random.Generator, epsilon: float, optimal: Callable[[int], int] = optimal_action
) -> Chooser:
    """The optimal policy (it reads the true state), with epsilon-random actions."""

    def choose(x: np.ndarray, state: int, ep: int) -> int:
        return int(rng.integers(N_ACTIONS)) if rng.random() < epsilon else optimal(state)

    return choose
