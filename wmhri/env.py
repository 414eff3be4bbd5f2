"""The HRI pick-and-place task as a `gymnasium.Env`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from wmhri.errors import WmhriError
from wmhri.render import RenderConfig, Renderer
from wmhri.task import (
    INITIAL_STATES,
    N_ACTIONS,
    N_STATES,
    STATE_NAMES,
    TaskConfig,
    outcome,
    sample_next,
)

ENV_ID = "wmhri/HRIPickPlace-v0"


class ImageBank:
    """A fixed set of camera images per state, as the paper used; one is drawn each step."""

    def __init__(self, images: np.ndarray, states: np.ndarray, role: str = "train") -> None:
        self.images, self.states, self.role = images, states, role
        self.by_state = [np.flatnonzero(states == s) for s in range(N_STATES)]
        missing = [STATE_NAMES[s] for s, idx in enumerate(self.by_state) if len(idx) == 0]
        if missing:
            raise WmhriError(f"image bank has no image of state(s) {', '.join(missing)}")

    @classmethod
    def load(cls, path: str | Path, split: int | None = None) -> ImageBank:
        """Read an `images.h5` artefact (optionally one split: 0 train, 1 validation)."""
        from wmhri import artefacts

        art = artefacts.read(path, "images")
        keep = slice(None) if split is None else art["split"] == split
        return cls(art["images"][keep], art["state"][keep], art.attrs.get("role", "train"))

    @property
    def size(self) -> int:
        return int(self.images.shape[1])

    def draw(self, state: int, rng: np.random.Generator) -> tuple[np.ndarray, int]:
        """A random image of `state` and its index in the bank."""
        idx = int(rng.choice(self.by_state[state]))
        return self.images[idx].copy(), idx


class HRIPickPlaceEnv(gym.Env):
    """A human points at one of three objects; the robot must pick, swap and hand over.

    | | |
    | --- | --- |
    | Action space | `Discrete(4)`: 0, 1, 2 pick/place object 1, 2, 3; 3 hand over |
    | Observation | `Box(0, 255, (64, 64, 3), uint8)` image, or `Discrete(12)` state index |
    | Rewards | +1 correct pick, 0 correct put-back, +5 correct handover, -5 wrong action |
    | Termination | correct handover (success) or any wrong action (failure) |
    | Truncation | after `max_steps` steps |
    | Start | the human points at one of the three objects, uniformly; robot empty-handed |

    `info` holds `state` (index) and `state_name`, `image_index` (into the bank) when the
    image came from a bank, and at episode end `success`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(
        self,
        *,
        task: TaskConfig | None = None,
        obs_mode: str = "image",
        image_bank: ImageBank | str | Path | None = None,
        render_cfg: RenderConfig | None = None,
        render_mode: str | None = "rgb_array",
    ) -> None:
        if obs_mode not in ("image", "state"):
            raise WmhriError(f"obs_mode must be 'image' or 'state', got {obs_mode!r}")
        self.task = task or TaskConfig()
        self.obs_mode = obs_mode
        self.bank = ImageBank.load(image_bank) if isinstance(image_bank, str | Path) else image_bank
        size = self.bank.size if self.bank else (render_cfg or RenderConfig()).size
        self.renderer = Renderer(render_cfg or RenderConfig(size=size))
        self.render_mode = render_mode
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.observation_space = (
            spaces.Box(0, 255, (size, size, 3), np.uint8)
            if obs_mode == "image"
            else spaces.Discrete(N_STATES)
        )
        self._state = INITIAL_STATES[0]
        self._steps = 0
        self._image: np.ndarray | None = None
        self._image_index = -1  # index into the bank of the last image drawn

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        self._state = int(self.np_random.choice(INITIAL_STATES))
        self._steps = 0
        return self._observe(), self._info()

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if not self.action_space.contains(action):
            raise WmhriError(f"action must be in 0..{N_ACTIONS - 1}, got {action!r}")
        out = outcome(self._state, int(action), self.task)
        self._steps += 1
        if not out.terminated:
            self._state = sample_next(out.next_distribution, self.np_random)
        truncated = not out.terminated and self._steps >= self.task.max_steps
        obs = self._observe()
        info = self._info()
        if out.terminated or truncated:
            info["success"] = out.success
        return obs, out.reward, out.terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        return self._image if self._image is not None else self._draw()

    def _draw(self) -> np.ndarray:
        if self.bank is not None:
            image, self._image_index = self.bank.draw(self._state, self.np_random)
            return image
        return self.renderer.render(self._state, self.np_random)

    def _observe(self) -> Any:
        if self.obs_mode == "state":
            self._image = None
            return self._state
        self._image = self._draw()
        return self._image

    def _info(self) -> dict[str, Any]:
        info = {"state": self._state, "state_name": STATE_NAMES[self._state]}
        if self.obs_mode == "image" and self.bank is not None:
            info["image_index"] = self._image_index
        return info


def register_env() -> None:
    """Register `wmhri/HRIPickPlace-v0` with Gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="wmhri.env:HRIPickPlaceEnv")
