"""The task registry: `memory` and `sequence` against specs written apart from their code,
their exact best memoryless success, and one Gymnasium env per task."""

import itertools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import wmhri  # noqa: F401  (registers the envs)
from wmhri.env import HRIEnv
from wmhri.errors import WmhriError
from wmhri.task import sample_next
from wmhri.tasks import TASKS, get_task

MEMORY, SEQUENCE = get_task("memory"), get_task("sequence")


def _memory_spec(name: str, action: int):
    """(reward, terminated, {next name: p}) from the issue's rules, by state name."""
    if name.startswith(("point", "recall")) and name.endswith("-empty"):
        k = int(name[-7]) - 1  # pointK-empty / recallK-empty
        if action != k:
            return -5.0, True, {}
        others = {f"point{m + 1}-holding{k + 1}": 0.375 for m in range(3) if m != k}
        return 1.0, False, {f"handover-holding{k + 1}": 0.25, **others}
    if name.startswith("point"):  # pointM-holdingK: put K back, the arm goes down
        m, k = int(name[5]) - 1, int(name[-1]) - 1
        return (0.0, False, {f"recall{m + 1}-empty": 1.0}) if action == k else (-5.0, True, {})
    return (5.0, True, {}) if action == 3 else (-5.0, True, {})


@pytest.mark.parametrize("s", range(MEMORY.n_states))
def test_memory_every_state_action_pair(s):
    for a in range(4):
        out = MEMORY.outcome(s, a)
        nxt = {MEMORY.state_names[k]: p for k, p in out.next_distribution.items()}
        assert (out.reward, out.terminated, nxt) == _memory_spec(MEMORY.state_names[s], a)
        assert out.success == (out.reward == 5.0)


def test_memory_hides_the_request_only_after_a_put_back():
    views = [MEMORY.view_names[v] for v in MEMORY.view_of]
    assert views[-3:] == ["neutral-empty"] * 3 and "neutral-empty" not in views[:-3]
    assert views[:12] == list(MEMORY.state_names[:12])  # the rest as pickplace shows them
    assert not MEMORY.observable and get_task("pickplace").observable


def _sequence_spec(name: str, action: int):
    """The sequence rules, by state name: show<ORDER>-point<i> / -pause<i>-<left>,
    ask<ORDER>-gave<G|none>."""
    wait, order = action == 3, name[4:7] if name.startswith("show") else name[3:6]
    if name.startswith("show"):
        if not wait:
            return -5.0, True, {}
        i = int(name.split("-")[1][-1])
        if "-point" in name:
            return 0.0, False, {f"show{order}-pause{i}-1": 0.5, f"show{order}-pause{i}-2": 0.5}
        left = int(name[-1])
        if left == 2:
            return 0.0, False, {f"show{order}-pause{i}-1": 1.0}
        nxt = f"show{order}-point{i + 1}" if i < 3 else f"ask{order}-gavenone"
        return 0.0, False, {nxt: 1.0}
    gave = name.split("gave")[1].replace("none", "")
    k = str(action + 1)
    if wait or k in gave:
        return -5.0, True, {}
    if len(gave) < 2:
        return 0.0, False, {f"ask{order}-gave{gave + k}": 1.0}
    return (5.0, True, {}) if gave + k == order else (-5.0, True, {})


@pytest.mark.parametrize("s", range(0, SEQUENCE.n_states, 3))
def test_sequence_every_state_action_pair(s):
    for s2 in range(s, min(s + 3, SEQUENCE.n_states)):
        for a in range(4):
            out = SEQUENCE.outcome(s2, a)
            nxt = {SEQUENCE.state_names[k]: p for k, p in out.next_distribution.items()}
            expected = _sequence_spec(SEQUENCE.state_names[s2], a)
            assert (out.reward, out.terminated, nxt) == expected


def _success(task, policy: np.ndarray) -> float:
    """Exact success of a memoryless policy (views x actions probabilities), averaged over
    the start states: P = b + M P over the task's hidden states."""
    n = task.n_states
    m, b = np.zeros((n, n)), np.zeros(n)
    for s in range(n):
        for a in range(4):
            p, out = policy[task.view_of[s], a], task.outcome(s, a)
            b[s] += p * out.success
            for k, q in out.next_distribution.items():
                m[s, k] += p * q
    values = np.linalg.solve(np.eye(n) - m, b)
    return float(values[list(task.initial)].mean())


def _optimal_policy(task) -> np.ndarray:
    """The action that avoids -5 in each view that only one kind of state shows."""
    policy = np.zeros((len(task.views), 4))
    for s in range(task.n_states):
        policy[task.view_of[s], task.optimal_action(s)] = 1.0
    return policy


@pytest.mark.parametrize("name", TASKS)
def test_optimal_policy_always_succeeds(name):
    task = get_task(name)
    rng = np.random.default_rng(0)
    for _ in range(300):
        s, steps = int(rng.choice(task.initial)), 0
        while True:
            out = task.outcome(s, task.optimal_action(s))
            steps += 1
            if out.terminated:
                assert out.success
                break
            s = sample_next(out.next_distribution, rng)
        if name == "sequence":
            assert 9 <= steps <= 12


def test_memory_best_memoryless_policy_succeeds_one_time_in_three():
    """In every view but neutral-empty one action avoids -5 and is taken; in neutral-empty
    a memoryless policy can only spread its picks (q1, q2, q3): every q on a grid of step
    1/50 scores at most 1/3, the uniform q exactly 1/3 (= p / (1 - (1 - p) / 3), p = 1/4)."""
    policy, neutral = _optimal_policy(MEMORY), MEMORY.view_names.index("neutral-empty")
    scores = []
    for i, j in itertools.product(range(51), repeat=2):
        if i + j <= 50:
            policy[neutral] = [i / 50, j / 50, (50 - i - j) / 50, 0.0]
            scores.append(_success(MEMORY, policy))
    policy[neutral] = [1 / 3, 1 / 3, 1 / 3, 0]
    assert _success(MEMORY, policy) == pytest.approx(1 / 3, abs=1e-12)
    assert max(scores) <= 1 / 3 + 1e-12 and max(scores) <= 0.40
    policy[neutral] = [1, 0, 0, 0]  # always the first object: 1/4 + 3/4 * 1/3 * 1/4
    assert _success(MEMORY, policy) == pytest.approx(5 / 16, abs=1e-12)


def test_sequence_best_memoryless_policy_succeeds_one_time_in_six():
    """While shown, waiting is the only action that goes on. Asked, a memoryless policy sees
    only the object given last, once each per episode, so its success is multilinear in its
    choices and the best is a deterministic one: all 3 x 2 x 2 x 2 are scored exactly."""
    ask = SEQUENCE.view_names.index("handover-empty")
    policy, scores = _optimal_policy(SEQUENCE), []
    for first, *nexts in itertools.product(range(3), range(2), range(2), range(2)):
        policy[ask] = np.eye(4)[first]
        for k, pick in enumerate(nexts):
            others = [m for m in range(3) if m != k]
            policy[ask + 1 + k] = np.eye(4)[others[pick]]
        scores.append(_success(SEQUENCE, policy))
    assert max(scores) == pytest.approx(1 / 6, abs=1e-12)


@pytest.mark.parametrize("name", TASKS)
@pytest.mark.parametrize("obs_mode", ["image", "state"])
def test_check_env_every_task(name, obs_mode):
    env = gym.make(get_task(name).env_id, obs_mode=obs_mode)
    check_env(env.unwrapped, skip_render_check=False)
    assert env.unwrapped.task.name == name


def test_bank_of_another_task_is_refused(tiny_bank):
    with pytest.raises(WmhriError, match="generate-images --task memory"):
        HRIEnv(task="memory", image_bank=tiny_bank)
    with pytest.raises(WmhriError, match="unknown task 'chess'"):
        HRIEnv(task="chess")
