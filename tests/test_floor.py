"""The exploration floor's oracle learner (wmhri/floor.py)."""

import dataclasses

import numpy as np
import pytest

from wmhri.floor import Oracle, floor, oracle_run, success_after
from wmhri.imagination import episodes_to_solve
from wmhri.task import INITIAL_STATES, N_ACTIONS, N_STATES, TaskConfig, optimal_action
from wmhri.tasks import pickplace_task


def test_oracle_needs_exactly_its_wrong_tries_plus_the_window():
    # One start state and always a handover after the pick: two states to learn, each
    # with its wrong tries uniform on 0..3 (no wrong action twice), then 20 in a row.
    one_path = pickplace_task(TaskConfig(p_handover=1.0))
    one_path = dataclasses.replace(one_path, initial=(INITIAL_STATES[0],))
    solved = floor(2000, seed=0, task=one_path)
    counts = np.bincount(solved - 20, minlength=7) / len(solved)
    assert solved.min() == 20 and solved.max() == 26
    np.testing.assert_allclose(counts, np.array([1, 2, 3, 4, 3, 2, 1]) / 16, atol=0.025)


def test_oracle_never_repeats_a_wrong_action_and_ends_on_twenty_successes():
    for seed in range(50):
        solved, successes, wrong = oracle_run(np.random.default_rng(seed))
        assert wrong.max() <= N_ACTIONS - 1
        assert solved == episodes_to_solve(successes) == len(successes)


def test_floor_is_seeded():
    np.testing.assert_array_equal(floor(30, seed=3), floor(30, seed=3))
    assert not np.array_equal(floor(30, seed=3), floor(30, seed=4))


def test_success_is_the_exact_chance_of_a_fixed_guess():
    # Everything known but point1-empty: its one fixed guess is right 1 time in 4 (then
    # every episode succeeds); if wrong, only the episodes that never come to point1-empty
    # succeed: none from it, half from each other start (x = 1/3 + x/3 from either), so
    # 1/4 + 3/4 * 1/3 = 1/2. Guessing afresh at each visit would give 5/11 instead.
    oracle = Oracle()
    oracle.right = {s: optimal_action(s) for s in range(N_STATES)}
    assert oracle.success() == pytest.approx(1.0, abs=1e-8)  # truncated at max_steps
    del oracle.right[INITIAL_STATES[0]]
    assert oracle.success() == pytest.approx(0.5, abs=1e-8)
    oracle.tried[INITIAL_STATES[0], [1, 2]] = True  # two wrong guesses ruled out
    assert oracle.success() == pytest.approx(1 / 2 * 1 + 1 / 2 * 1 / 3, abs=1e-8)


def test_success_of_many_unknown_states_is_drawn_and_seeded():
    fresh = Oracle()  # 4 ** 12 assignments: drawn
    a = fresh.success(np.random.default_rng(0), limit=512)
    assert a == fresh.success(np.random.default_rng(0), limit=512)
    assert 0.0 < a < 0.1
    assert 1 / 46 < success_after(25, np.random.default_rng(0)) < 1.0


def test_epsilon_one_is_the_random_policy():
    # At epsilon 1 every step is a uniform action, so an episode succeeds with the random
    # policy's exact chance, 1/46, whatever the oracle has learnt.
    oracle, rng = Oracle(), np.random.default_rng(5)
    wins = np.mean([oracle.episode(rng, epsilon=1.0) for _ in range(20000)])
    assert wins == pytest.approx(1 / 46, abs=0.004)
    assert floor(200, seed=1, epsilon_decay=30).mean() > floor(200, seed=1).mean() + 5
