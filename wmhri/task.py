"""The simulated HRI pick-and-place task of the paper, as a pure transition table.

A human points at one of three objects; the robot picks it. The human then either points
at another object (the robot puts the first back and picks the new one) or asks for a
handover. Any wrong action ends the episode with -5.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

N_OBJECTS = 3
HANDOVER = 3  # action index of "hand over"; actions 0..2 pick/place object 1..3
NEUTRAL = 4  # a gesture other tasks show (wmhri/tasks): the human's arm lowered, at rest
N_ACTIONS = 4
ACTION_NAMES = ("object1", "object2", "object3", "handover")

REWARD_PICK = 1.0
REWARD_PLACE = 0.0
REWARD_HANDOVER = 5.0
REWARD_WRONG = -5.0
REWARD_VALUES = (REWARD_WRONG, REWARD_PLACE, REWARD_PICK, REWARD_HANDOVER)


class State(NamedTuple):
    """A task state: what the human gestures and what the robot holds."""

    gesture: int  # 0..2: points at object gesture+1; 3: asks for a handover; 4: at rest
    held: int  # -1: nothing; 0..2: holds object held+1

    @property
    def name(self) -> str:
        first = {HANDOVER: "handover", NEUTRAL: "neutral"}.get(
            self.gesture, f"point{self.gesture + 1}"
        )
        return f"{first}-{'empty' if self.held < 0 else f'holding{self.held + 1}'}"


def _all_states() -> tuple[State, ...]:
    empty = [State(k, -1) for k in range(N_OBJECTS)]
    holding = [State(m, k) for k in range(N_OBJECTS) for m in range(N_OBJECTS) if m != k]
    handover = [State(HANDOVER, k) for k in range(N_OBJECTS)]
    return tuple(empty + holding + handover)


STATES: tuple[State, ...] = _all_states()
STATE_NAMES: tuple[str, ...] = tuple(s.name for s in STATES)
STATE_INDEX: dict[State, int] = {s: i for i, s in enumerate(STATES)}
N_STATES = len(STATES)
INITIAL_STATES = tuple(STATE_INDEX[State(k, -1)] for k in range(N_OBJECTS))


@dataclass(frozen=True)
class TaskConfig:
    """Parameters of the task's dynamics."""

    p_handover: float = 1 / 3  # probability the human asks for a handover after a pick
    max_steps: int = 100  # episode truncated after this many steps


class Outcome(NamedTuple):
    """The result of one action: where the task goes, what it pays, and whether it ended."""

    next_distribution: dict[int, float]  # next state index -> probability
    reward: float
    terminated: bool
    success: bool


def outcome(state: int, action: int, cfg: TaskConfig) -> Outcome:
    """The exact dynamics of one (state, action) pair."""
    s = STATES[state]
    if s.held < 0 and action == s.gesture:  # pick the object pointed at
        others = [m for m in range(N_OBJECTS) if m != action]
        dist = {STATE_INDEX[State(HANDOVER, action)]: cfg.p_handover}
        for m in others:
            dist[STATE_INDEX[State(m, action)]] = (1 - cfg.p_handover) / len(others)
        return Outcome({k: p for k, p in dist.items() if p > 0}, REWARD_PICK, False, False)
    if s.gesture != HANDOVER and s.held >= 0 and action == s.held:  # put the held one back
        return Outcome({STATE_INDEX[State(s.gesture, -1)]: 1.0}, REWARD_PLACE, False, False)
    if s.gesture == HANDOVER and action == HANDOVER:
        return Outcome({}, REWARD_HANDOVER, True, True)
    return Outcome({}, REWARD_WRONG, True, False)


def transition_table(cfg: TaskConfig) -> np.ndarray:
    """(S, A, S) array of next-state probabilities (rows of terminal pairs are zero)."""
    table = np.zeros((N_STATES, N_ACTIONS, N_STATES))
    for s in range(N_STATES):
        for a in range(N_ACTIONS):
            for nxt, p in outcome(s, a, cfg).next_distribution.items():
                table[s, a, nxt] = p
    return table


def optimal_action(state: int) -> int:
    """The action the optimal policy takes in `state`."""
    s = STATES[state]
    if s.gesture == HANDOVER:
        return HANDOVER
    return s.gesture if s.held < 0 else s.held


def sample_next(dist: dict[int, float], rng: np.random.Generator) -> int:
    """Draw a next state index from an outcome's distribution."""
    keys = list(dist)
    return int(keys[rng.choice(len(keys), p=np.array([dist[k] for k in keys]))])
