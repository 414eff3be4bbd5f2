import numpy as np

from wmhri.render import RenderConfig, Renderer, render_dataset
from wmhri.task import N_STATES


def test_shapes_and_dtype(rng):
    img = Renderer(RenderConfig(size=48)).render(0, rng)
    assert img.shape == (48, 48, 3) and img.dtype == np.uint8


def test_states_are_separable_on_raw_pixels():
    train, s_train = render_dataset(20, RenderConfig(), np.random.default_rng(0))
    test, s_test = render_dataset(10, RenderConfig(), np.random.default_rng(1))
    x_train = train.reshape(len(train), -1).astype(np.float32)
    centroids = np.stack([x_train[s_train == s].mean(0) for s in range(N_STATES)])
    x_test = test.reshape(len(test), -1).astype(np.float32)
    d = ((x_test[:, None, :] - centroids[None]) ** 2).sum(-1)
    assert (d.argmin(1) == s_test).mean() == 1.0


def test_images_differ_within_a_state(rng):
    r = Renderer()
    a, b = r.render(4, rng), r.render(4, rng)
    assert np.abs(a.astype(int) - b.astype(int)).mean() > 2


def test_seeded_rendering_is_deterministic():
    a = render_dataset(2, RenderConfig(), np.random.default_rng(9))[0]
    b = render_dataset(2, RenderConfig(), np.random.default_rng(9))[0]
    assert np.array_equal(a, b)
