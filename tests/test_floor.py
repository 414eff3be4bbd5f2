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


def test_success_is_the_exact_chance_of_what_the_oracle_knows():
    # Knowing nothing: from a pointing state E = 1/4 (1/3 H + 2/3 P), with H = 1/4 at a
    # handover and P = E / 4 where the human points elsewhere, so E = 1/46.
    assert Oracle().success() == pytest.approx(1 / 46, rel=1e-9)
    solved = Oracle()
    solved.right = {s: optimal_action(s) for s in range(N_STATES)}
    assert solved.success() == pytest.approx(1.0, abs=1e-8)  # truncated at max_steps
    rng = np.random.default_rng(0)
    assert 1 / 46 < success_after(25, rng) < 1.0
