"""scripts/probe_views.py reads an image as the mean of V's latents over it and jittered
copies: K = 0 is V's own encoding, the copies are seeded, and they move the reading."""

import runpy
import sys
from pathlib import Path

import numpy as np
import torch

from wmhri.vision import VAE, VAEConfig, encode

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))  # the script imports its sibling _runs, as when run
encode_views = runpy.run_path(str(ROOT / "scripts" / "probe_views.py"))["encode_views"]


def test_views_are_v_at_zero_seeded_and_cover_every_batch():
    torch.manual_seed(0)
    vae = VAE(VAEConfig(latent=3, size=16))
    images = np.random.default_rng(0).integers(0, 256, (5, 16, 16, 3), dtype=np.uint8)
    np.testing.assert_allclose(encode_views(vae, images, 0, seed=0), encode(vae, images)[0])
    four = encode_views(vae, images, 4, seed=3)
    assert four.shape == (5, 3) and four.dtype == np.float32
    np.testing.assert_array_equal(four, encode_views(vae, images, 4, seed=3))
    small = encode_views(vae, images, 4, seed=3, batch=2)  # three batches: 2, 2 and 1
    assert small.shape == (5, 3) and not np.isnan(small).any()
    np.testing.assert_array_equal(small, encode_views(vae, images, 4, seed=3, batch=2))
    assert not np.allclose(four, encode_views(vae, images, 4, seed=4))
    assert not np.allclose(four, encode(vae, images)[0])
