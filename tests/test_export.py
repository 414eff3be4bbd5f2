"""`wmhri export --format minari`: a Minari dataset that loads back with the same episodes."""

from __future__ import annotations

import numpy as np
import pytest

from wmhri import artefacts
from wmhri.env import ImageBank


def test_minari_round_trip(cli, chain, tmp_path, monkeypatch):
    minari = pytest.importorskip("minari")
    root = tmp_path / "datasets"
    args = ("export", root, "--transitions", chain["transitions"], "--images", chain["images"])
    r = cli(*args, "--dataset-id", "wmhri/tiny-v0")
    assert r.exit_code == 0, r.output
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    ds = minari.load_dataset("wmhri/tiny-v0")
    tr = artefacts.read(chain["transitions"], "transitions")
    bank = ImageBank.load(chain["images"])
    episodes = np.unique(tr["episode"])
    assert ds.total_episodes == len(episodes) and ds.total_steps == len(tr["action"])
    for ep in ds.iterate_episodes(list(range(3))):
        rows = np.flatnonzero(tr["episode"] == episodes[ep.id])
        assert np.array_equal(ep.actions, tr["action"][rows])
        assert np.allclose(ep.rewards, tr["reward"][rows])
        assert np.array_equal(ep.terminations, tr["terminated"][rows])
        shown = np.append(tr["image_index"][rows], tr["next_image_index"][rows[-1]])
        assert np.array_equal(ep.observations, bank.images[shown])  # steps + 1 images
        assert np.allclose(ep.infos["latent"][:-1], tr["mu"][rows])
    again = cli(*args, "--dataset-id", "wmhri/tiny-v0")  # never over an existing dataset
    assert again.exit_code == 1 and "exists already" in again.stderr


def test_transitions_without_image_indices_read_as_minus_one(chain, tmp_path):
    """Files collected before image indices were recorded still load (and say so)."""
    import h5py

    old = tmp_path / "old.h5"
    old.write_bytes(chain["transitions"].read_bytes())
    with h5py.File(old, "a") as f:
        del f["image_index"], f["next_image_index"]
    tr = artefacts.read(old, "transitions")
    assert (tr["image_index"] == -1).all() and len(tr["image_index"]) == len(tr["action"])
    current = artefacts.read(chain["transitions"], "transitions")
    assert (current["image_index"] >= 0).all()
