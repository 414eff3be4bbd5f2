"""scripts/mixed_trace.py's counts and its variants' rules, and
scripts/latent_neighbourhoods.py's recall and purity, on constructed cases."""

import runpy
import sys
from pathlib import Path

import numpy as np
import torch

from wmhri.controller import ReplayBuffer

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))  # the script imports its sibling, as when run
TRACE = runpy.run_path(str(ROOT / "scripts" / "mixed_trace.py"))
NEAR = runpy.run_path(str(ROOT / "scripts" / "latent_neighbourhoods.py"))


def test_classify_counts_failures_by_whether_the_state_was_solved_and_stops_at_solve():
    logged = [  # (state, action, reward, ended)
        (0, 1, 1.0, False),  # state 0 solved in episode 1
        (3, 0, -5.0, True),  # greedy, state 3 unsolved: episode 1 ends
        (0, 2, -5.0, True),  # greedy, state 0 solved before: episode 2
        (0, 3, -5.0, True),  # random in a solved state: episode 3
        (5, 0, 0.0, False),  # episode 4 runs out of steps: ended, no failure
        (5, 1, 0.0, True),
        (7, 2, -5.0, True),  # episode 5: past `solve`, not counted
    ]
    greedy = [True, True, True, False, True, True, True]
    got = TRACE["classify"](logged, greedy, solve=4)
    assert got == {
        "failed": 3, "random_unsolved": 0, "random_solved": 1, "greedy_unsolved": 1,
        "greedy_solved": 1, "every_state_solved_by": None,
    }  # fmt: skip


def test_every_state_solved_by_is_the_episode_of_the_last_first_right_action():
    logged = [(s, 0, 1.0, True) for s in range(12)]  # one state solved an episode
    got = TRACE["classify"](logged, [True] * 12, solve=12)
    assert got["every_state_solved_by"] == 12 and got["failed"] == 0


def _buffer(rows):
    b = ReplayBuffer(16, 2)
    for x, a, r, done in rows:
        b.add(np.array(x, np.float32), np.array([a]), np.array([r]), np.zeros(2), np.array([done]))
    return b


def test_recorded_pays_the_mean_reward_of_the_near_steps_that_took_the_action():
    b = _buffer([((0, 0), 1, 1.0, 0.0), ((0.5, 0), 1, 0.0, 0.0), ((3, 0), 1, -5.0, 1.0)])
    z = torch.tensor([[0.0, 0.0], [0.0, 0.0], [3.0, 0.0]])
    known, reward, ended = TRACE["recorded"](b, z, torch.tensor([1, 2, 1]))
    assert known.tolist() == [True, False, True]  # action 2 was never taken
    assert reward[0] == 0.5 and reward[2] == -5.0  # (1 + 0) / 2; only the far step at 3
    assert ended.tolist() == [False, False, True]


def test_nearest_outcomes_follow_the_nearest_step_not_any_within_the_radius():
    b = _buffer([((0.1, 0), 0, 1.0, 0.0), ((0.6, 0), 0, -5.0, 1.0), ((0.9, 0), 2, -5.0, 1.0)])
    out = TRACE["nearest_outcomes"](b, np.array([0.0, 0.0], np.float32))
    assert out.tolist() == [1, 0, -1, 0]  # 0: its nearest step paid though another failed


def test_neighbourhoods_recall_and_purity():
    # two states, two images each: state 0 at x = 0 and 0.4, state 1 at x = 1 and 3
    mu = np.array([[0, 0], [0.4, 0], [1, 0], [3, 0]], np.float32)
    got = NEAR["neighbourhoods"](mu, np.array([0, 0, 1, 1]), radii=(0.5, 1.0))
    by = {r["radius"]: r for r in got["radii"]}
    assert by[0.5]["own_state_within"] == 0.5  # each of state 0 finds its twin, state 1 not
    assert by[0.5]["purity"] == 1.0
    # at 1.0: pairs (0,1), (1,2), (0,2): 1 of 3 near pairs share a state, each counted twice
    assert by[1.0]["purity"] == 1 / 3 and by[1.0]["own_state_within"] == 0.5
    assert got["nearest_image_same_state"] == 0.75  # only image 2: its nearest is 0.4
    np.testing.assert_allclose(got["spread"], [0.2, 1.0])


def test_the_oracle_never_fails_twice_the_same_way_and_solves_after_finding_states():
    got = TRACE["oracle_counts"](200, 0)
    # each state's right action is found after 1.5 wrong ones on average (none repeated)
    assert 16 <= got["failed"] <= 19
    assert 20 <= got["every_state_solved_by"] <= got["episodes_to_solve"]
    with_epsilon = TRACE["oracle_counts"](200, 30)
    assert with_epsilon["episodes_to_solve"] > got["episodes_to_solve"] + 5  # 57 against 47
