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
    assert art.attrs["schema_version"] == 2 and "created" not in art.attrs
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


def test_plain_attributes_read_as_plain_values(tmp_path):
    """What h5py and h5dump users see: `kind` is "images", not the JSON text '"images"'."""
    out = artefacts.write(tmp_path / "a.h5", "images", _bank_data(), params={"seed": 1})
    with h5py.File(out) as f:
        assert f.attrs["kind"] == "images" and f.attrs["wmhri_version"] == artefacts.__version__
        assert int(f.attrs["schema_version"]) == artefacts.VERSION == 2
        assert json.loads(f.attrs["params"]) == {"seed": 1}  # nested values stay JSON


def test_version_1_files_whose_attributes_are_all_json_still_read(tmp_path):
    out = artefacts.write(tmp_path / "v1.h5", "images", _bank_data(), params={"seed": 1})
    with h5py.File(out, "a") as f:
        f.attrs["kind"], f.attrs["schema_version"] = json.dumps("images"), json.dumps(1)
        f.attrs["wmhri_version"] = json.dumps("0.1.0")
    art = artefacts.read(out, "images")
    assert art.kind == "images" and art.attrs["schema_version"] == 1
    assert art.attrs["wmhri_version"] == "0.1.0" and art.params == {"seed": 1}


@pytest.mark.parametrize(
    "dataset, value, message",
    [
        ("state", 99, "dataset 'state' holds 99, outside 0..11"),
        ("state", -1, "dataset 'state' holds -1, outside 0..11"),
        ("split", 2, "dataset 'split' holds 2, outside 0..1"),
    ],
)
def test_labels_out_of_range_are_refused_naming_the_dataset(tmp_path, dataset, value, message):
    out = artefacts.write(tmp_path / "a.h5", "images", _bank_data())
    with h5py.File(out, "a") as f:
        f[dataset][5] = value
    with pytest.raises(WmhriError, match=message):
        artefacts.read(out, "images")


def test_actions_out_of_range_are_refused(tmp_path):
    t = 6
    data = {
        **{k: np.zeros((t, 4), np.float32) for k in ("mu", "logvar", "next_mu", "next_logvar")},
        **{k: np.zeros(t, np.int64) for k in ("action", "episode", "step", "state", "next_state")},
        "reward": np.zeros(t, np.float32),
        "terminated": np.zeros(t, bool),
        "truncated": np.zeros(t, bool),
        "coverage": np.zeros((12, 4), np.int64),
    }
    data["action"][2] = 4
    out = artefacts.write(tmp_path / "t.h5", "transitions", data)
    with pytest.raises(WmhriError, match="dataset 'action' holds 4, outside 0..3"):
        artefacts.read(out, "transitions")


def test_a_bank_whose_images_differ_from_its_recorded_size_is_refused(tmp_path):
    out = artefacts.write(tmp_path / "a.h5", "images", _bank_data(), params={"size": 64})
    with pytest.raises(WmhriError, match="holds 8x8 images but the bank records size 64"):
        artefacts.read(out, "images")
