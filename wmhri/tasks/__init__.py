"""The task registry: each task a pure transition function, its state names, what the
camera shows in each state, and its optimal policy.

A task's hidden state need not be visible: `view_of[s]` is the index of the *view* (the
scene the camera shows) in state `s`, and image banks are labelled by view. In `pickplace`
(the paper's task, `wmhri/task.py`, unchanged) every state is its own view; in `memory` and
`sequence` several states look alike, so a policy must remember what it saw.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from wmhri import task as pickplace
from wmhri.task import Outcome, State

TASKS = ("pickplace", "memory", "sequence")  # as params.py's `task`: the default first


@dataclass(frozen=True)
class Task:
    """One task: its dynamics as a pure function plus the names a user sees."""

    name: str
    env_id: str  # its Gymnasium id
    state_names: tuple[str, ...]  # hidden states
    action_names: tuple[str, ...]  # 4 actions in every task
    views: tuple[State, ...]  # the scenes the camera can show, drawn by every image style
    view_of: tuple[int, ...]  # state -> index into `views`
    initial: tuple[int, ...]  # start states, drawn uniformly
    outcome: Callable[[int, int], Outcome]  # (state, action) -> its exact outcome
    optimal_action: Callable[[int], int]
    max_steps: int = 100  # episodes truncated after this many steps

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def view_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.views)

    @property
    def observable(self) -> bool:
        """True when each view belongs to one state: a memoryless policy can be optimal."""
        return len(set(self.view_of)) == len(self.view_of)


def pickplace_task(cfg: pickplace.TaskConfig | None = None) -> Task:
    """The paper's task (`wmhri/task.py`), with its parameters `cfg`."""
    cfg = cfg or pickplace.TaskConfig()
    return Task(
        name="pickplace",
        env_id="wmhri/HRIPickPlace-v0",
        state_names=pickplace.STATE_NAMES,
        action_names=pickplace.ACTION_NAMES,
        views=pickplace.STATES,
        view_of=tuple(range(pickplace.N_STATES)),
        initial=pickplace.INITIAL_STATES,
        outcome=lambda s, a: pickplace.outcome(s, a, cfg),
        optimal_action=pickplace.optimal_action,
        max_steps=cfg.max_steps,
    )


def get_task(name: str) -> Task:
    """The registered task called `name` (a ValueError naming the choices otherwise)."""
    if name == "pickplace":
        return pickplace_task()
    if name == "memory":
        from wmhri.tasks.memory import TASK

        return TASK
    if name == "sequence":
        from wmhri.tasks.sequence import TASK

        return TASK
    raise ValueError(f"unknown task {name!r}; one of {', '.join(TASKS)}")
