"""The exploration floor: how few real episodes a learner that finds each state's action by
trying it can need to solve `pickplace`.

An oracle learner reads the true state (a diagnostic: no stage's learner may) and knows the
task's one structural fact, that in every state exactly one action does not fail. In a
state whose right action it has found it takes that action; elsewhere it tries an action it
has not tried there, so no wrong action is ever taken twice in a state. If, to a learner,
each state's right action is uniform and independent of every other state's (it
generalises nothing across states), none does better on average: the human's gestures are
random, so no learner can steer, and every order of trying the untried actions is alike. A
learner reading V's latent loses to this floor where it confuses states, and can beat it
only by generalising across them (the three handover states share their action).
`epsilon_decay` adds the DQN's random actions, to measure what an exploration schedule
alone costs.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from wmhri.task import N_ACTIONS, sample_next
from wmhri.tasks import Task, pickplace_task

WINDOW = 20  # successes in a row that solve, as `wmhri.imagination.episodes_to_solve`


class Oracle:
    """The oracle learner's knowledge: each state's right action once found, and the
    actions tried in each state."""

    def __init__(self, task: Task | None = None) -> None:
        self.task = task or pickplace_task()
        self.right: dict[int, int] = {}  # state -> the action found not to fail there
        self.tried = np.zeros((self.task.n_states, N_ACTIONS), bool)
        self.wrong = np.zeros(self.task.n_states, np.int64)  # wrong actions taken per state
        n = self.task.n_states
        self.wins = np.zeros((n, N_ACTIONS))  # P(the pair ends in success)
        self.move = np.zeros((n, N_ACTIONS, n))  # P(next state) where the pair does not end
        for s in range(n):
            for a in range(N_ACTIONS):
                out = self.task.outcome(s, a)
                self.wins[s, a] = float(out.success)
                for nxt, q in out.next_distribution.items():
                    self.move[s, a, nxt] = q

    def episode(self, rng: np.random.Generator, epsilon: float = 0.0) -> bool:
        """One real episode, learning as it goes; True on success. With probability
        `epsilon` a step takes a uniformly random action instead (the DQN's exploration)."""
        task = self.task
        s = task.initial[rng.integers(len(task.initial))]
        for _ in range(task.max_steps):
            a = self.right.get(s)
            if epsilon and rng.random() < epsilon:
                a = int(rng.integers(N_ACTIONS))
            elif a is None:
                a = int(rng.choice(np.flatnonzero(~self.tried[s])))
            self.tried[s, a] = True
            out = task.outcome(s, a)
            if out.terminated and not out.success:
                self.wrong[s] += 1
                return False
            self.right[s] = a
            if out.terminated:
                return True
            s = sample_next(out.next_distribution, rng)
        return False

    def success(self, rng: np.random.Generator | None = None, limit: int = 4096) -> float:
        """The exact success probability of a greedy evaluation episode with what it knows,
        learning nothing more: where it knows no right action, a guess among the untried
        ones, fixed per state as a deterministic C's is (`wmhri evaluate`), averaged over
        every assignment of guesses (over `limit` drawn from `rng` if there are more)."""
        unknown = [s for s in range(self.task.n_states) if s not in self.right]
        options = [np.flatnonzero(~self.tried[s]) for s in unknown]
        policy = np.array([self.right.get(s, -1) for s in range(self.task.n_states)])
        combos = math.prod(len(o) for o in options)
        if combos <= limit:
            guesses = np.array(list(itertools.product(*options)), np.int64)
            guesses = guesses.reshape(combos, len(unknown))
        else:
            guesses = np.stack([rng.choice(o, limit) for o in options], 1)  # (C, unknown)
        policies = np.repeat(policy[None], len(guesses), 0)  # (C, S)
        policies[:, unknown] = guesses
        return float(self._policy_success(policies).mean())

    def _policy_success(self, policies: np.ndarray) -> np.ndarray:
        """(C,) success probability of each deterministic policy (C, S), from a uniform
        start state, within the task's `max_steps`."""
        return _success(self.task, self.wins, self.move, policies)


def policy_success(task: Task, policy: np.ndarray) -> float:
    """The exact success probability of one deterministic policy (S,) in `task` from a
    uniform start state within its `max_steps`; an action of -1 (no action known) fails."""
    oracle = Oracle(task)
    known = np.asarray(policy) >= 0
    wins, move = oracle.wins.copy(), oracle.move.copy()
    wins[~known], move[~known] = 0.0, 0.0
    return float(_success(task, wins, move, np.where(known, policy, 0)[None])[0])


def _success(task: Task, wins: np.ndarray, move: np.ndarray, policies: np.ndarray):
    """(C,) success of policies (C, S) given P(success) (S, A) and P(next) (S, A, S)."""
    rows = np.arange(task.n_states)
    r, m = wins[rows, policies], move[rows, policies]  # (C, S), (C, S, S)
    p = np.zeros_like(r)  # p[c, s]: success within the steps left, from s
    for _ in range(task.max_steps):
        p = r + np.einsum("cst,ct->cs", m, p)
    return p[:, list(task.initial)].mean(1)


def oracle_run(
    rng: np.random.Generator, task: Task | None = None, budget: int = 1000, epsilon_decay: int = 0
):
    """One oracle learner's run: (episodes to solve or None within `budget`, its
    successes per episode, the wrong actions it took per state). With `epsilon_decay` it
    also explores as the DQN does, epsilon falling from 1 to 0 over that many episodes."""
    oracle, successes, streak = Oracle(task), [], 0
    for ep in range(budget):
        successes.append(oracle.episode(rng, _epsilon(ep, epsilon_decay)))
        streak = streak + 1 if successes[-1] else 0
        if streak == WINDOW:
            return len(successes), successes, oracle.wrong
    return None, successes, oracle.wrong


def success_after(
    episodes: int, rng: np.random.Generator, task: Task | None = None, epsilon_decay: int = 0
) -> float:
    """The oracle's evaluation success (`Oracle.success`) after `episodes` real episodes
    (with the DQN's exploration over `epsilon_decay` episodes, as `oracle_run`)."""
    oracle = Oracle(task)
    for ep in range(episodes):
        oracle.episode(rng, _epsilon(ep, epsilon_decay))
    return oracle.success(rng)


def _epsilon(episode: int, decay: int) -> float:
    """The DQN's schedule with its defaults: 1 falling linearly to 0 over `decay` episodes."""
    return max(0.0, 1.0 - episode / decay) if decay else 0.0


def floor(runs: int, seed: int, task: Task | None = None, epsilon_decay: int = 0) -> np.ndarray:
    """(runs,) episodes to solve of independent oracle runs, seeded from `seed`."""
    rng = np.random.default_rng(seed)
    solved = [oracle_run(rng, task, epsilon_decay=epsilon_decay)[0] for _ in range(runs)]
    if any(s is None for s in solved):
        raise RuntimeError("an oracle run did not solve within its budget")
    return np.array(solved)
