import itertools

import numpy as np
import pytest

from wmhri.params import rule_of
from wmhri.photo import PhotoConfig, PhotoRenderer
from wmhri.render import Renderer
from wmhri.styles import STYLES, renderer
from wmhri.task import N_STATES


def test_photo_images_are_seeded_uint8_of_the_size_asked():
    r = PhotoRenderer(PhotoConfig(size=48))
    a = r.render_many(np.arange(N_STATES), np.random.default_rng(3))
    b = r.render_many(np.arange(N_STATES), np.random.default_rng(3))
    assert a.shape == (N_STATES, 48, 48, 3) and a.dtype == np.uint8
    assert np.array_equal(a, b)
    assert not np.array_equal(a, r.render_many(np.arange(N_STATES), np.random.default_rng(4)))


@pytest.mark.parametrize("seed", range(6))
def test_every_pair_of_states_differs_under_the_same_nuisance(seed):
    """With the background, light and camera held fixed, each state shows something no
    other state shows: at least 30 pixels (of 4096) change by more than 40 levels. Were
    two states drawn alike, no V and no probe could tell them apart."""
    r = PhotoRenderer()
    images = [r.render_seeded(s, 10 + seed, 20 + seed).astype(np.int16) for s in range(N_STATES)]
    for a, b in itertools.combinations(range(N_STATES), 2):
        changed = (np.abs(images[a] - images[b]).max(-1) > 40).sum()
        assert changed >= 30, (a, b, changed)


def test_nuisance_dwarfs_the_task_signal():
    """The style is a test of V: the same state under other nuisance changes far more of
    the image than another state under the same nuisance does."""
    r = PhotoRenderer()
    by_state = np.abs(r.render_seeded(0, 1, 2).astype(int) - r.render_seeded(5, 1, 2)).mean()
    by_nuisance = np.abs(r.render_seeded(0, 1, 2).astype(int) - r.render_seeded(0, 7, 2)).mean()
    assert by_nuisance > 3 * by_state
    means = r.render_many(np.zeros(40, int), np.random.default_rng(0)).mean(axis=(1, 2))
    assert means.std(0).min() > 10  # each colour channel's level varies widely across images


def test_styles_by_name():
    assert STYLES[0] == "render"  # the default stays the paper-like renderer
    assert rule_of("images", "style")[1] == STYLES  # params.yaml and the CLI take the same
    assert isinstance(renderer("render", 32), Renderer)
    photo = renderer("photo", 32)
    assert isinstance(photo, PhotoRenderer) and photo.cfg.size == 32
    with pytest.raises(ValueError, match="unknown image style"):
        renderer("sketch", 32)
