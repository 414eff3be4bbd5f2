"""M's own greedy policy (`wmhri.model_policy`): what an M teaches a dream-trained C, checked
on exact and deliberately wrong models of pickplace, and the exact success it reports
against Monte Carlo episodes of the real task."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from wmhri.floor import policy_success
from wmhri.model import Step
from wmhri.model_policy import model_policy
from wmhri.task import sample_next
from wmhri.tasks import get_task, pickplace_task

TASK = pickplace_task()
N = TASK.n_states
CENTROIDS = np.eye(N, dtype=np.float32) * 3.0  # one well-separated point per state


class TableModel:
    """A stand-in M that reads the state from its latent and steps the true task, except
    at the (state, action) pairs of `lies`, where it returns the given outcome."""

    def __init__(self, lies: dict | None = None) -> None:
        self.lies = lies or {}

    def step(self, z, a, temperature, generator) -> Step:
        rng = np.random.default_rng(int(torch.randint(2**31, (1,), generator=generator)))
        state = ((z[:, None, :].numpy() - CENTROIDS[None]) ** 2).sum(-1).argmin(1)
        nxt, reward, done = [], [], []
        for s, act in zip(state, a.tolist(), strict=True):
            out = TASK.outcome(int(s), act)
            r, d, dist = self.lies.get((int(s), act), (out.reward, out.terminated, None))
            dist = dist or out.next_distribution or {int(s): 1.0}
            nxt.append(sample_next(dist, rng))
            reward.append(r)
            done.append(d)
        return Step(torch.from_numpy(CENTROIDS[nxt]), torch.tensor(reward), torch.tensor(done))


def _latents(rng: np.random.Generator, per_state: int = 20):
    state = np.repeat(np.arange(N), per_state)
    mu = CENTROIDS[state] + rng.normal(0, 0.1, (len(state), N)).astype(np.float32)
    return mu, state


def test_an_exact_model_teaches_the_optimal_policy_with_wide_margins():
    mu, state = _latents(np.random.default_rng(0))
    r = model_policy(TableModel(), mu, state, CENTROIDS, TASK, torch.Generator().manual_seed(0))
    assert r["success"] == pytest.approx(1.0) and r["wrong"] == {} and r["unseen"] == []
    # a wrong action ends at -5, the right one earns at least 0 now and +5 later
    assert r["margin"] > 5 and set(r["margins"]) == set(TASK.state_names)


def test_an_exact_models_margins_are_the_tasks_own_at_gamma():
    """Against value iteration on the task's exact outcomes (a wrong action ends at -5, so
    a state's margin is its right action's value + 5; a handover's is exactly 10)."""
    mu, state = _latents(np.random.default_rng(0))
    gen = torch.Generator().manual_seed(0)
    r = model_policy(TableModel(), mu, state, CENTROIDS, TASK, gen, gamma=0.9, samples=2000)
    value = np.zeros(N)
    for _ in range(TASK.max_steps):
        q = np.array([[_backup(s, a, value, 0.9) for a in range(4)] for s in range(N)])
        value = q.max(1)
    for s, name in enumerate(TASK.state_names):
        best_wrong = np.delete(q[s], TASK.optimal_action(s)).max()
        assert best_wrong == -5.0
        assert r["margins"][name] == pytest.approx(q[s].max() + 5.0, abs=0.2), name
    assert r["margins"]["handover-holding1"] == pytest.approx(10.0)


def _backup(s: int, a: int, value: np.ndarray, gamma: float) -> float:
    out = TASK.outcome(s, a)
    ahead = 0.0 if out.terminated else sum(p * value[n] for n, p in out.next_distribution.items())
    return out.reward + gamma * ahead


def test_a_wrong_pair_that_pays_like_a_put_back_shrinks_that_states_margin():
    """Session 33's V 10 failure: M takes object 3 in point2-holding1 for a put-back."""
    s, a = TASK.state_names.index("point2-holding1"), 2
    empty = TASK.state_names.index("point2-empty")
    lies = {(s, a): (0.0, False, {empty: 1.0})}
    mu, state = _latents(np.random.default_rng(0))
    gen = torch.Generator().manual_seed(0)
    r = model_policy(TableModel(lies), mu, state, CENTROIDS, TASK, gen)
    truth = model_policy(TableModel(), mu, state, CENTROIDS, TASK, torch.Generator())
    # the lie is as good as the right move (put back, then pick): a tie, margin ~0
    assert r["margin_state"] == "point2-holding1" and r["margin_action"] == "object3"
    assert abs(r["margin"]) < 1e-6 < truth["margins"]["point2-holding1"] - 5


def test_a_wrong_pair_that_pays_more_is_the_policy_and_its_exact_success_matches_episodes():
    s = TASK.state_names.index("point2-holding1")
    lies = {(s, 2): (1.0, False, None)}  # object 3 there looks like a pick that pays
    mu, state = _latents(np.random.default_rng(1))
    r = model_policy(TableModel(lies), mu, state, CENTROIDS, TASK, torch.Generator())
    assert r["wrong"] == {"point2-holding1": {"m_action": "object3", "right_action": "object1"}}
    assert r["margins"]["point2-holding1"] < 0 and r["margin_state"] == "point2-holding1"
    policy = [TASK.optimal_action(i) for i in range(N)]
    policy[s] = 2
    rng, wins = np.random.default_rng(2), 0
    for _ in range(20_000):
        wins += _episode(policy, rng)
    assert r["success"] == pytest.approx(wins / 20_000, abs=0.015) and r["success"] < 0.95


def _episode(policy, rng: np.random.Generator) -> bool:
    """One real pickplace episode under a state policy: True on success."""
    s = TASK.initial[rng.integers(len(TASK.initial))]
    for _ in range(TASK.max_steps):
        out = TASK.outcome(s, policy[s])
        if out.terminated:
            return out.success
        s = sample_next(out.next_distribution, rng)
    return False


class TableRNN(TableModel):
    """A stand-in recurrent M that reads the state from h alone (its z is noise)."""

    def step(self, z, a, h, temperature, generator) -> Step:
        return super().step(h, a, temperature, generator)


def test_a_recurrent_m_is_asked_at_the_h_of_each_recorded_step():
    rng = np.random.default_rng(0)
    mu, state = _latents(rng)
    order = rng.permutation(len(state))  # steps in any order: h must stay with its row
    mu, state, h = mu[order], state[order], torch.from_numpy(CENTROIDS[state[order]])
    noise = rng.normal(0, 1, mu.shape).astype(np.float32)
    gen = torch.Generator().manual_seed(0)
    r = model_policy(TableRNN(), noise, state, CENTROIDS, TASK, gen, h=h)
    assert r["success"] == pytest.approx(1.0) and r["wrong"] == {} and r["margin"] > 5


def test_policy_success_counts_an_unknown_state_as_failing():
    optimal = np.array([TASK.optimal_action(s) for s in range(N)])
    assert policy_success(TASK, optimal) == pytest.approx(1.0)
    assert policy_success(TASK, np.full(N, -1)) == 0.0
    starts_unknown = optimal.copy()
    starts_unknown[list(TASK.initial)] = -1
    assert policy_success(TASK, starts_unknown) == 0.0


def test_a_state_m_was_never_shown_is_reported_and_fails():
    mu, state = _latents(np.random.default_rng(0))
    keep = state != TASK.state_names.index("point3-holding1")
    r = model_policy(TableModel(), mu[keep], state[keep], CENTROIDS, TASK, torch.Generator())
    assert r["unseen"] == ["point3-holding1"] and "point3-holding1" not in r["margins"]
    assert 0 < r["success"] < 1


def test_no_policy_where_the_frame_hides_the_state():
    mu, state = _latents(np.random.default_rng(0))
    task = get_task("memory")
    assert model_policy(TableModel(), mu, state, CENTROIDS, task, torch.Generator()) is None
