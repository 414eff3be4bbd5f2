"""The exploration floor: how few real episodes any learner that learns each state's action
from its own tries can need to solve `pickplace`.

An oracle learner reads the true state (a diagnostic: no stage's learner may) and knows the
task's one structural fact, that in every state exactly one action does not fail. In a
state whose right action it has found it takes that action; elsewhere it tries an action it
has not tried there, so no wrong action is ever taken twice in a state. With no prior over
which action is right, no learner that has to find each state's action by trying it does
better on average, so its episodes to solve (the 20-in-a-row mark of `episodes_to_solve`)
bound what a label-free learner can reach, wherever M and C come from.
"""

from __future__ import annotations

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

    def episode(self, rng: np.random.Generator) -> bool:
        """One real episode, learning as it goes; True on success."""
        task = self.task
        s = task.initial[rng.integers(len(task.initial))]
        for _ in range(task.max_steps):
            a = self.right.get(s)
            if a is None:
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

    def success(self) -> float:
        """The exact success probability of an episode played from here on with what it
        knows (untried actions drawn uniformly where it knows none), learning nothing more:
        the best a learner with this knowledge can score in evaluation."""
        task, p = self.task, np.zeros(self.task.n_states)
        for _ in range(task.max_steps):  # p[s]: success within the steps left, from s
            p = np.array([self._success_from(s, p) for s in range(task.n_states)])
        return float(np.mean([p[s] for s in task.initial]))

    def _success_from(self, s: int, p: np.ndarray) -> float:
        a = self.right.get(s)
        actions = [a] if a is not None else np.flatnonzero(~self.tried[s])
        total = 0.0
        for a in actions:
            out = self.task.outcome(s, int(a))
            if out.success:
                total += 1.0
            elif not out.terminated:
                total += sum(q * p[n] for n, q in out.next_distribution.items())
        return total / len(actions)


def oracle_run(rng: np.random.Generator, task: Task | None = None, budget: int = 1000):
    """One oracle learner's run: (episodes to solve or None within `budget`, its
    successes per episode, the wrong actions it took per state)."""
    oracle, successes, streak = Oracle(task), [], 0
    for _ in range(budget):
        successes.append(oracle.episode(rng))
        streak = streak + 1 if successes[-1] else 0
        if streak == WINDOW:
            return len(successes), successes, oracle.wrong
    return None, successes, oracle.wrong


def success_after(episodes: int, rng: np.random.Generator, task: Task | None = None) -> float:
    """The oracle's evaluation success (`Oracle.success`) after `episodes` real episodes."""
    oracle = Oracle(task)
    for _ in range(episodes):
        oracle.episode(rng)
    return oracle.success()


def floor(runs: int, seed: int, task: Task | None = None) -> np.ndarray:
    """(runs,) episodes to solve of independent oracle runs, seeded from `seed`."""
    rng = np.random.default_rng(seed)
    solved = [oracle_run(rng, task)[0] for _ in range(runs)]
    if any(s is None for s in solved):
        raise RuntimeError("an oracle run did not solve within its budget")
    return np.array(solved)
