"""scripts/set_copies.py: a copy of a trained V that reads images through K fixed copies,
its weights, provenance and health kept, and the pipeline reading it as train-vae --copies
K's V."""

import runpy
from pathlib import Path

import numpy as np
import pytest

from wmhri import checkpoints
from wmhri.vision import VAE, VAEConfig, encode, load_vae

ROOT = Path(__file__).resolve().parents[1]
set_copies = runpy.run_path(str(ROOT / "scripts" / "set_copies.py"))["set_copies"]


def test_the_copy_reads_through_k_copies_and_keeps_everything_else(tmp_path):
    vae = VAE(VAEConfig(latent=3, size=16))
    src = checkpoints.save(
        tmp_path / "vae.h5", "vae", vae, {"loss_curve": np.ones((2, 3), np.float32)},
        params={"seed": 7}, inputs={}, attrs={"health": {"warning": None}, "task": "pickplace"},
    )  # fmt: skip
    out = set_copies(src, 4, tmp_path / "vae4.h5")
    copied, art = load_vae(out)
    _, orig = load_vae(src)
    assert copied.cfg.copies == 4 and art.params == {"seed": 7, "copies": 4}
    assert art.attrs["health"] == orig.attrs["health"] and art.inputs == orig.inputs
    assert np.array_equal(art["loss_curve"], orig["loss_curve"])
    images = np.random.default_rng(0).integers(0, 256, (6, 16, 16, 3), dtype=np.uint8)
    again = load_vae(src)[0]
    again.cfg = copied.cfg
    assert np.array_equal(encode(copied, images)[0], encode(again, images)[0])
    assert not np.allclose(encode(copied, images)[0], encode(load_vae(src)[0], images)[0])


def test_it_refuses_a_bad_count_and_overwriting_its_source(tmp_path):
    vae = VAE(VAEConfig(latent=3, size=16))
    src = checkpoints.save(
        tmp_path / "vae.h5", "vae", vae, {"loss_curve": np.ones((2, 3), np.float32)},
        params={}, inputs={},
    )  # fmt: skip
    with pytest.raises(SystemExit):
        set_copies(src, 4, src)
    with pytest.raises(Exception, match="copies"):
        set_copies(src, -1, tmp_path / "bad.h5")
    assert not (tmp_path / "bad.h5").exists()
