"""The HRI tasks (wmhri/tasks) as one `gymnasium.Env`, registered under one id per task."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from wmhri.errors import WmhriError
from wmhri.render import RenderConfig, Renderer
from wmhri.task import N_ACTIONS, STATE_NAMES, TaskConfig, sample_next
from wmhri.tasks import TASKS, Task, get_task, pickplace_task

ENV_ID = "wmhri/HRIPickPlace-v0"


class ImageBank:
    """A fixed set of camera images per view (a task's scene; a state in `pickplace`), as the
    paper used; one is drawn each step. `states` are view labels, `names` their names."""

    def __init__(
        self,
        images: np.ndarray,
        states: np.ndarray,
        role: str = "train",
        names: tuple[str, ...] = STATE_NAMES,
        task: str = "pickplace",
    ) -> None:
        self.images, self.states, self.role = images, states, role
        self.names, self.task = tuple(names), task
        self.by_state = [np.flatnonzero(states == s) for s in range(len(self.names))]
        missing = [self.names[s] for s, idx in enumerate(self.by_state) if len(idx) == 0]
        if missing:
            raise WmhriError(f"image bank has no image of state(s) {', '.join(missing)}")

    @classmethod
    def load(cls, path: str | Path, split: int | None = None) -> ImageBank:
        """Read an `images.h5` artefact (optionally one split: 0 train, 1 validation)."""
        from wmhri import artefacts

        art = artefacts.read(path, "images")
        keep = slice(None) if split is None else art["split"] == split
        names = (
            tuple(str(n) for n in art["state_names"]) if "state_names" in art.data else STATE_NAMES
        )
        role, task = art.attrs.get("role", "train"), art.attrs.get("task", "pickplace")
        return cls(art["images"][keep], art["state"][keep], role, names, task)

    @property
    def size(self) -> int:
        return int(self.images.shape[1])

    def draw(self, state: int, rng: np.random.Generator) -> tuple[np.ndarray, int]:
        """A random image of `state` and its index in the bank."""
        idx = int(rng.choice(self.by_state[state]))
        return self.images[idx].copy(), idx


class HRIEnv(gym.Env):
    """A human gestures; the robot must pick, swap and hand over (`task`: which rules).

    | | |
    | --- | --- |
    | Action space | `Discrete(4)`: give/pick/place object 1, 2, 3; hand over (`sequence`: wait) |
    | Observation | `Box(0, 255, (64, 64, 3), uint8)` image of the state's view, or the state |
    | Rewards | +1 right pick, 0 put-back, +5 success, -5 wrong (`sequence`: 0 until the end) |
    | Termination | success (the handover, the last object given) or any wrong action |
    | Truncation | after `max_steps` steps |
    | Start | the task's initial states, uniformly |

    `task`: a registered name (`wmhri.tasks.TASKS`), a `Task`, or a `TaskConfig` (the
    `pickplace` task with those parameters). `info` holds `state` (index), `state_name`,
    `view` (what the camera shows), `image_index` (into the bank) when the image came from a
    bank, and at episode end `success`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(
        self,
        *,
        task: str | Task | TaskConfig | None = None,
        obs_mode: str = "image",
        image_bank: ImageBank | str | Path | None = None,
        render_cfg: RenderConfig | None = None,
        render_mode: str | None = "rgb_array",
    ) -> None:
        if obs_mode not in ("image", "state"):
            raise WmhriError(f"obs_mode must be 'image' or 'state', got {obs_mode!r}")
        self.task = _task_of(task)
        self.obs_mode = obs_mode
        self.bank = ImageBank.load(image_bank) if isinstance(image_bank, str | Path) else image_bank
        if self.bank is not None and self.bank.names != self.task.view_names:
            raise WmhriError(
                f"image bank of task '{self.bank.task}' does not show the views of task "
                f"'{self.task.name}'; generate-images --task {self.task.name}"
            )
        size = self.bank.size if self.bank else (render_cfg or RenderConfig()).size
        self.renderer = Renderer(render_cfg or RenderConfig(size=size))
        self.render_mode = render_mode
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.observation_space = (
            spaces.Box(0, 255, (size, size, 3), np.uint8)
            if obs_mode == "image"
            else spaces.Discrete(self.task.n_states)
        )
        self._state = self.task.initial[0]
        self._steps = 0
        self._image: np.ndarray | None = None
        self._image_index = -1  # index into the bank of the last image drawn

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        self._state = int(self.np_random.choice(self.task.initial))
        self._steps = 0
        return self._observe(), self._info()

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if not self.action_space.contains(action):
            raise WmhriError(f"action must be in 0..{N_ACTIONS - 1}, got {action!r}")
        out = self.task.outcome(self._state, int(action))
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
        view = self.task.view_of[self._state]
        if self.bank is not None:
            image, self._image_index = self.bank.draw(view, self.np_random)
            return image
        return self.renderer.render(self.task.views[view], self.np_random)

    def _observe(self) -> Any:
        if self.obs_mode == "state":
            self._image = None
            return self._state
        self._image = self._draw()
        return self._image

    def _info(self) -> dict[str, Any]:
        info = {
            "state": self._state,
            "state_name": self.task.state_names[self._state],
            "view": self.task.view_of[self._state],
        }
        if self.obs_mode == "image" and self.bank is not None:
            info["image_index"] = self._image_index
        return info


HRIPickPlaceEnv = HRIEnv  # the name of the paper's task's env, kept for its users


def _task_of(task: str | Task | TaskConfig | None) -> Task:
    if isinstance(task, Task):
        return task
    if isinstance(task, TaskConfig):
        return pickplace_task(task)
    try:
        return get_task(task or "pickplace")
    except ValueError as e:
        raise WmhriError(str(e)) from None


def register_env() -> None:
    """Register each task's id (`wmhri/HRIPickPlace-v0`, ...) with Gymnasium (idempotent)."""
    for name in TASKS:
        env_id = get_task(name).env_id
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="wmhri.env:HRIEnv", kwargs={"task": name})
