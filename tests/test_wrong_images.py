"""scripts/wrong_images.py: the probe margin is below 1 exactly where the nearest-centroid
probe errs, and the table counts each image's wrong controllers against the right action."""

import runpy
from pathlib import Path

import numpy as np

from wmhri.vision import nearest

SCRIPT = runpy.run_path(str(Path(__file__).resolve().parents[1] / "scripts" / "wrong_images.py"))
margins, wrong_table = SCRIPT["margins"], SCRIPT["wrong_table"]


def test_margin_below_one_exactly_where_the_probe_errs():
    rng = np.random.default_rng(0)
    centroids = rng.normal(size=(5, 3)).astype(np.float32)
    states = rng.integers(0, 5, 400)
    latents = centroids[states] + rng.normal(scale=0.8, size=(400, 3))
    m = margins(latents, states, centroids)
    probe_wrong = nearest(latents, centroids) != states
    assert probe_wrong.any() and not probe_wrong.all()  # both kinds occur
    np.testing.assert_array_equal(m < 1, probe_wrong)


def test_margin_is_the_distance_ratio():
    centroids = np.array([[0.0, 0.0], [4.0, 0.0]])
    latents = np.array([[1.0, 0.0], [3.0, 0.0]])
    m = margins(latents, np.array([0, 0]), centroids)
    np.testing.assert_allclose(m, [3.0, 1 / 3])


def test_table_counts_wrong_controllers_per_image():
    states = np.array([0, 1, 2, 1])
    optimal = np.array([3, 0, 1])  # right action of states 0, 1, 2
    actions = np.array(
        [
            [3, 0, 1, 2],  # wrong on image 3 only
            [3, 2, 1, 2],  # wrong on images 1 and 3
            [3, 0, 1, 0],  # right everywhere
        ]
    )
    margin = np.array([2.0, 1.5, 3.0, 0.9])
    rows = wrong_table(actions, states, optimal, margin)
    assert [(r["image"], r["wrong_in"]) for r in rows] == [(3, 2), (1, 1)]
    assert rows[0]["margin_rank"] == 0 and rows[1]["margin_rank"] == 1
    assert rows[0]["state"] == 1
    assert wrong_table(actions[2:], states, optimal, margin) == []
