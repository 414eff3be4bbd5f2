import json

import h5py
import numpy as np
import pytest

from wmhri import artefacts, atomic
from wmhri.errors import WmhriError
from wmhri.task import STATE_NAMES


def _bank_data(n=24):
    return {
        "images": np.zeros((n, 8, 8, 3), np.uint8),
        "state": np.arange(n) % 12,
        "split": np.zeros(n, np.uint8),
        "state_names": np.array(STATE_NAMES),
    }


def test_round_trip_with_provenance(tmp_path):
    src = tmp_path / "src.h5"
    artefacts.write(src, "images", _bank_data())
    data = _bank_data()
    data["images"][3] = 7
    out = artefacts.write(
        tmp_path / "a.h5",
        "images",
        data,
        params={"seed": 1},
        inputs=artefacts.provenance({"images": src}),
    )
    art = artefacts.read(out, "images")
    assert np.array_equal(art["images"], data["images"])
    assert list(art["state_names"]) == list(STATE_NAMES)
    assert art.params == {"seed": 1}
    assert art.inputs[0]["sha256"] == artefacts.sha256(src)
    assert art.attrs["schema_version"] == 1 and "created" not in art.attrs
    with h5py.File(out) as f:
        assert f["images"].compression == "gzip" and f["images"].chunks == (1, 8, 8, 3)


def test_crash_mid_write_keeps_old_file(tmp_path):
    path = tmp_path / "a.h5"
    artefacts.write(path, "images", _bank_data())
    before = path.read_bytes()
    with pytest.raises(RuntimeError), atomic.atomic_path(path) as tmp:
        tmp.write_bytes(b"half a file")
        raise RuntimeError("crash")
    assert path.read_bytes() == before
    assert not list(tmp_path.glob(".wmhri-tmp-*"))


def test_shape_disagreement_is_refused_at_write(tmp_path):
    data = _bank_data()
    data["state"] = data["state"][:5]
    with pytest.raises(WmhriError, match="state"):
        artefacts.write(tmp_path / "a.h5", "images", data)
    assert not (tmp_path / "a.h5").exists()


@pytest.mark.parametrize(
    "content, message",
    [
        (b"not hdf5 at all", "not a readable HDF5"),
        (b"", "not a readable HDF5"),
    ],
)
def test_not_hdf5(tmp_path, content, message):
    p = tmp_path / "x.h5"
    p.write_bytes(content)
    with pytest.raises(WmhriError, match=message):
        artefacts.read(p)


def test_truncated(tmp_path):
    p = artefacts.write(tmp_path / "a.h5", "images", _bank_data())
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    with pytest.raises(WmhriError, match=str(p)):
        artefacts.read(p)


def test_wrong_kind_missing_and_newer_schema(tmp_path):
    p = artefacts.write(tmp_path / "a.h5", "images", _bank_data())
    with pytest.raises(WmhriError, match="is a 'images' artefact, expected 'vae'"):
        artefacts.read(p, "vae")
    with h5py.File(p, "a") as f:
        f.attrs["schema_version"] = json.dumps(99)
    with pytest.raises(WmhriError, match="newer"):
        artefacts.read(p)
    with pytest.raises(WmhriError, match="no such file"):
        artefacts.read(tmp_path / "missing.h5")


def test_plain_hdf5_is_not_an_artefact(tmp_path):
    p = tmp_path / "plain.h5"
    with h5py.File(p, "w") as f:
        f["x"] = np.zeros(3)
    with pytest.raises(WmhriError, match="not a wmhri artefact"):
        artefacts.read(p)


def test_missing_dataset_and_nan(tmp_path):
    p = artefacts.write(tmp_path / "a.h5", "images", _bank_data())
    with h5py.File(p, "a") as f:
        del f["split"]
    with pytest.raises(WmhriError, match="missing dataset 'split'"):
        artefacts.read(p)
    w = artefacts.write(
        tmp_path / "c.h5",
        "controller",
        {
            "curve_return": np.array([np.nan], np.float32),
            "curve_success": np.array([True]),
            "curve_real_steps": np.array([1]),
        },
        weights={},
    )
    with pytest.raises(WmhriError, match="NaN"):
        artefacts.read(w)
