"""scripts/mixed_failures.py sorts failed episodes by their failing step: random, a greedy
first try of the pair, or a greedy repeat near or far from the pair's earlier failure."""

import runpy
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = runpy.run_path(str(ROOT / "scripts" / "mixed_failures.py"))
Step, episodes, classify = SCRIPT["Step"], SCRIPT["episodes"], SCRIPT["classify"]


def _step(state, action, reward, greedy=True, x=(0.0, 0.0)):
    return Step(state, action, reward, greedy, np.array(x, np.float32), None, [0.0] * 4)


def test_episodes_end_at_a_failure_or_a_handover_and_not_at_a_pick():
    steps = [_step(0, 0, 1.0), _step(3, 3, 5.0), _step(0, 1, -5.0), _step(1, 1, 1.0)]
    assert [len(e) for e in episodes(steps)] == [2, 1]  # the open last episode is left out


def test_classify_tells_random_first_and_near_and_far_repeats_apart():
    eps = [
        [_step(0, 0, 1.0), _step(1, 2, -5.0)],  # greedy, first failure of (1, 2)
        [_step(1, 2, -5.0, x=(0.5, 0.0))],  # greedy repeat, 0.5 away: near
        [_step(1, 2, -5.0, x=(3.0, 0.0))],  # greedy repeat, 2.5 from the nearest: far
        [_step(1, 2, -5.0, greedy=False)],  # a random action, whatever it repeats
        [_step(2, 2, -5.0)],  # another state: a first try again
        [_step(3, 3, 5.0)],  # a success is no failure
    ]
    got = classify(eps, radius=1.0)
    assert {k: v for k, v in got.items() if k != "repeats"} == {
        "failed": 5, "random": 1, "first": 2, "repeat_near": 1, "repeat_far": 1
    }  # fmt: skip
    (near,) = got["repeats"]
    assert near.x[0] == 0.5
