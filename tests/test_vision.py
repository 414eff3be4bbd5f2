import json

import h5py
import numpy as np
import torch

from wmhri import checkpoints
from wmhri.vision import VAE, VAEConfig, decode, encode, load_vae, nearest, state_centroids


def test_weights_round_trip_bit_for_bit(tmp_path):
    torch.manual_seed(0)
    vae = VAE(VAEConfig(latent=3, size=32))
    path = checkpoints.save(
        tmp_path / "vae.h5",
        "vae",
        vae,
        {"loss_curve": np.zeros((1, 3), np.float32)},
        params={},
        inputs={},
    )
    loaded, art = load_vae(path)
    assert loaded.cfg == vae.cfg
    for (k, a), (_, b) in zip(vae.state_dict().items(), loaded.state_dict().items(), strict=True):
        assert torch.equal(a, b), k
    images = np.random.default_rng(0).integers(0, 255, (5, 32, 32, 3), dtype=np.uint8)
    assert np.array_equal(encode(vae, images)[0], encode(loaded, images)[0])


def test_encode_decode_shapes_and_batching():
    vae = VAE(VAEConfig(latent=4, size=32))
    images = np.random.default_rng(1).integers(0, 255, (7, 32, 32, 3), dtype=np.uint8)
    mu, logvar = encode(vae, images, batch_size=3)
    assert mu.shape == logvar.shape == (7, 4) and mu.dtype == np.float32
    assert np.allclose(mu, encode(vae, images, batch_size=100)[0], atol=1e-5)
    out = decode(vae, np.zeros((2, 3, 4), np.float32))
    assert out.shape == (2, 3, 32, 32, 3) and out.dtype == np.uint8


def test_nearest_centroid():
    latents = np.array([[0, 0], [0.1, 0], [5, 5], [5.2, 4.9]], np.float32)
    c = state_centroids(latents, np.array([0, 0, 1, 1]), n_states=2)
    assert np.allclose(c[1], [5.1, 4.95])
    assert nearest(np.array([[4.0, 4.0], [1.0, 0.0]]), c).tolist() == [1, 0]


def test_pca_2d_keeps_the_directions_of_largest_spread():
    from wmhri.vision import pca_2d

    rng = np.random.default_rng(0)
    # spread 10 along (1, 1, 0, 0)/sqrt2, 3 along (0, 0, 1, 0), 0.1 elsewhere
    a, b = rng.normal(0, 10, 500), rng.normal(0, 3, 500)
    x = np.stack([a / np.sqrt(2), a / np.sqrt(2), b, rng.normal(0, 0.1, 500)], 1) + 5.0
    p = pca_2d(x.astype(np.float32))
    assert p.shape == (500, 2) and np.allclose(p.mean(0), 0, atol=1e-3)
    assert abs(np.corrcoef(p[:, 0], a)[0, 1]) > 0.999 and abs(np.corrcoef(p[:, 1], b)[0, 1]) > 0.99
    assert pca_2d(x[:, :1].astype(np.float32)).shape == (500, 2)  # a 1-d latent still plots


def test_copies_average_v_over_the_image_and_its_fixed_views():
    """A V with `copies: K` reads each image as the mean of its latent (mu and logvar) over
    the image and augment.fixed_views(K); copies 0 is the image alone, bit for bit."""
    from dataclasses import replace

    from wmhri.augment import apply_jitter, fixed_views
    from wmhri.vision import to_tensor

    torch.manual_seed(0)
    plain = VAE(VAEConfig(latent=3, size=32)).eval()
    images = np.random.default_rng(2).integers(0, 255, (5, 32, 32, 3), dtype=np.uint8)
    copied = VAE(replace(plain.cfg, copies=3)).eval()
    copied.load_state_dict(plain.state_dict())
    mu0, logvar0 = encode(plain, images)
    mu, logvar = encode(copied, images)
    x, views = to_tensor(images), fixed_views(3)
    with torch.no_grad():
        reads = [plain.encode(x)] + [
            plain.encode(apply_jitter(x, views.take(torch.full((5,), k)))) for k in range(3)
        ]
    want_mu = torch.stack([r[0] for r in reads]).mean(0).numpy()
    want_logvar = torch.stack([r[1] for r in reads]).mean(0).numpy()
    assert np.allclose(mu, want_mu, atol=1e-5) and np.allclose(logvar, want_logvar, atol=1e-5)
    assert not np.allclose(mu, mu0, atol=1e-3)  # the copies changed the reading
    with torch.no_grad():
        assert np.array_equal(mu0, plain.encode(x)[0].numpy())


def test_copies_do_not_depend_on_the_batch_or_a_seed():
    """An image's latent is the same read alone, in any batch, after any random draws."""
    from dataclasses import replace

    torch.manual_seed(0)
    vae = VAE(replace(VAEConfig(latent=3, size=32), copies=4)).eval()
    images = np.random.default_rng(3).integers(0, 255, (9, 32, 32, 3), dtype=np.uint8)
    whole = encode(vae, images)[0]
    torch.rand(100)  # the global generator moves: the views must not
    alone = np.concatenate([encode(vae, images[i : i + 1])[0] for i in range(9)])
    assert np.allclose(whole, alone, atol=1e-5)
    assert np.allclose(whole, encode(vae, images, batch_size=7)[0], atol=1e-5)


def test_an_older_v_without_copies_loads_as_reading_the_image_alone(tmp_path):
    """A V saved before `copies` existed (no such field in its config) reads images alone."""
    vae = VAE(VAEConfig(latent=3, size=32))
    path = checkpoints.save(
        tmp_path / "vae.h5", "vae", vae, {"loss_curve": np.zeros((1, 3), np.float32)},
        params={}, inputs={},
    )  # fmt: skip
    with h5py.File(path, "r+") as f:
        cfg = json.loads(f.attrs["config"])
        del cfg["copies"]
        f.attrs["config"] = json.dumps(cfg)
    assert load_vae(path)[0].cfg.copies == 0
