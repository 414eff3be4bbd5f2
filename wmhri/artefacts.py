"""The one module that owns the HDF5 layout of every wmhri artefact.

Each kind has a schema: its datasets' names, dtypes and shapes (with named dimensions that
must agree across datasets), the ranges of its label datasets, and a schema version. Every
file carries root attributes `kind`, `schema_version` and `wmhri_version` as plain HDF5
strings and integers (`h5py.File(p).attrs["kind"] == "vae"`), and `params`, `inputs` and
any nested attribute as JSON text; never pickles. Version 1 files, whose every attribute
was JSON, are still read. No timestamp: the same inputs give the same bytes,
so DVC can skip the stages downstream of a rerun that changed nothing. Writes are atomic: a
temporary file in the same folder, fsync, then `os.replace`; inside `transaction()` (every
CLI command runs in one) all of a stage's outputs are replaced together at its end.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from wmhri import __version__
from wmhri.atomic import atomic_path, recover
from wmhri.errors import WmhriError
from wmhri.task import N_ACTIONS

WEIGHTS = "weights"  # group holding a model's parameters, one dataset per state_dict entry
PLAIN = ("kind", "schema_version", "wmhri_version")  # stored as plain HDF5 attributes (v2)
VERSION = 2  # every kind's schema version: 2 made the PLAIN attributes plain


@dataclass(frozen=True)
class Dataset:
    """A dataset's name, dtype kind and shape; str dims are named and must agree."""

    name: str
    dtype: str  # "uint8", "int64", "float32", "bool", "str"
    shape: tuple[int | str | None, ...]  # None: any size; str: a named dimension
    chunk_images: bool = False  # chunk one image per chunk and gzip-compress
    values: int | str | None = None  # labels lie in 0 .. values - 1 (str: a named dim's size)
    optional: bool = False  # older files may lack it: read as -1 over its first dimension


@dataclass(frozen=True)
class Kind:
    """The schema of one artefact kind."""

    name: str
    version: int
    datasets: tuple[Dataset, ...]
    has_weights: bool = False


def _images(name: str) -> Dataset:
    return Dataset(name, "uint8", ("N", "H", "W", 3), chunk_images=True)


KINDS: dict[str, Kind] = {
    k.name: k
    for k in (
        Kind(
            "images",
            VERSION,
            (
                _images("images"),
                Dataset("state", "int64", ("N",), values="S"),  # a view of the bank's task
                Dataset("split", "uint8", ("N",), values=2),  # 0 train, 1 validation
                Dataset("state_names", "str", ("S",)),
            ),
        ),
        Kind("vae", VERSION, (Dataset("loss_curve", "float32", ("E", 3)),), has_weights=True),
        Kind(
            "transitions",
            VERSION,
            (
                Dataset("mu", "float32", ("T", "D")),
                Dataset("logvar", "float32", ("T", "D")),
                Dataset("next_mu", "float32", ("T", "D")),
                Dataset("next_logvar", "float32", ("T", "D")),
                Dataset("action", "int64", ("T",), values=N_ACTIONS),
                Dataset("reward", "float32", ("T",)),
                Dataset("terminated", "bool", ("T",)),
                Dataset("truncated", "bool", ("T",)),
                Dataset("episode", "int64", ("T",)),
                Dataset("step", "int64", ("T",)),
                Dataset("state", "int64", ("T",), values="S"),  # diagnostics only
                Dataset("next_state", "int64", ("T",), values="S"),
                # the bank images shown (-1: not a bank image); older files lack them
                Dataset("image_index", "int64", ("T",), optional=True),
                Dataset("next_image_index", "int64", ("T",), optional=True),
                Dataset("coverage", "int64", ("S", 4)),  # the task's states x actions
            ),
        ),
        Kind(
            "mdn",
            VERSION,
            (
                Dataset("centroids", "float32", ("V", "D")),  # one per view of V's bank
                Dataset("initial_latents", "float32", (None, "D")),
                Dataset("loss_curve", "float32", ("E", 3)),
            ),
            has_weights=True,
        ),
        Kind(
            "controller",
            VERSION,
            (
                Dataset("curve_return", "float32", ("P",)),
                Dataset("curve_success", "bool", ("P",)),
                Dataset("curve_real_steps", "int64", ("P",)),
            ),
            has_weights=True,
        ),
        Kind(
            "dreams",
            VERSION,
            (
                _images("seed_images"),
                Dataset("latents", "float32", ("R", "L", "D")),
                Dataset("actions", "int64", ("R", "L")),
                Dataset("rewards", "float32", ("R", "L")),
                Dataset("dones", "bool", ("R", "L")),
                Dataset("images", "uint8", ("R", "L", "H", "W", 3)),
            ),
        ),
    )
}


@dataclass
class Artefact:
    """A loaded artefact: its data in memory, its attributes decoded from JSON."""

    path: Path
    kind: str
    data: dict[str, np.ndarray]
    attrs: dict[str, Any]
    weights: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def params(self) -> dict[str, Any]:
        return self.attrs.get("params", {})

    @property
    def inputs(self) -> list[dict[str, str]]:
        return self.attrs.get("inputs", [])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]


def sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def provenance(inputs: Mapping[str, str | Path]) -> list[dict[str, str]]:
    """The `inputs` attribute: role, path and SHA-256 of each input artefact."""
    return [{"role": role, "path": str(p), "sha256": sha256(p)} for role, p in inputs.items()]


def write(
    path: str | Path,
    kind: str,
    data: Mapping[str, np.ndarray],
    *,
    params: Mapping[str, Any] | None = None,
    inputs: list[dict[str, str]] | None = None,
    attrs: Mapping[str, Any] | None = None,
    weights: Mapping[str, np.ndarray] | None = None,
) -> Path:
    """Validate `data` against the kind's schema and write it atomically to `path`."""
    spec = _kind(kind, path)
    data = dict(data)
    for d in spec.datasets:  # an optional dataset not given is written as -1 throughout
        if d.optional and d.name not in data:
            data[d.name] = np.full(len(data[spec.datasets[0].name]), -1, np.int64)
    arrays = {d.name: _coerce(d, data, path) for d in spec.datasets}
    _check_dims(spec, arrays, path)
    root = {
        "kind": kind,
        "schema_version": spec.version,
        "wmhri_version": __version__,
        "params": params or {},
        "inputs": inputs or [],
        **(attrs or {}),
    }
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        for key, value in root.items():
            f.attrs[key] = value if key in PLAIN else json.dumps(value)
        for d in spec.datasets:
            _write_dataset(f, d, arrays[d.name])
        if spec.has_weights:
            group = f.create_group(WEIGHTS)
            for name, w in (weights or {}).items():
                group.create_dataset(name, data=np.asarray(w, np.float32))
    return Path(path)


def _write_dataset(f: h5py.File, d: Dataset, a: np.ndarray) -> None:
    if d.dtype == "str":
        f.create_dataset(d.name, data=a.astype(object), dtype=h5py.string_dtype())
    elif d.chunk_images and a.size:
        chunks = (1,) * (a.ndim - 3) + a.shape[-3:]
        f.create_dataset(d.name, data=a, chunks=chunks, compression="gzip", compression_opts=4)
    else:
        f.create_dataset(d.name, data=a)


def read(path: str | Path, kind: str | None = None) -> Artefact:
    """Load and validate an artefact; raise `WmhriError` naming the file and the problem."""
    path = Path(path)
    if not path.is_file():
        raise WmhriError(f"{path}: no such file; run the stage that makes it first")
    try:
        with h5py.File(path, "r") as f:
            attrs = {k: _decode_attr(path, k, v) for k, v in f.attrs.items()}
            found = attrs.get("kind")
            if found not in KINDS:
                raise WmhriError(f"{path}: not a wmhri artefact (no known 'kind' attribute)")
            if kind is not None and found != kind:
                raise WmhriError(
                    f"{path}: is a '{found}' artefact, expected '{kind}'; pass a {kind} file"
                )
            spec = KINDS[found]
            version = attrs.get("schema_version")
            if not isinstance(version, int) or version > spec.version:
                raise WmhriError(
                    f"{path}: schema_version {version} is newer than this wmhri "
                    f"({__version__}) reads ({spec.version}); upgrade wmhri"
                )
            data = {
                d.name: _read_dataset(f, d, path)
                for d in spec.datasets
                if not (d.optional and d.name not in f)
            }
            for d in spec.datasets:
                if d.name not in data:  # an optional dataset an older file lacks
                    size = next(data[o.name].shape[0] for o in spec.datasets if o.name in data)
                    data[d.name] = np.full(size, -1, np.int64)
            weights = {}
            if spec.has_weights:
                if WEIGHTS not in f or not isinstance(f[WEIGHTS], h5py.Group):
                    raise WmhriError(f"{path}: missing group '{WEIGHTS}'; file is incomplete")
                group = f[WEIGHTS]
                if not all(isinstance(group[k], h5py.Dataset) for k in group):
                    raise WmhriError(
                        f"{path}: '{WEIGHTS}' holds something other than "
                        "datasets; not a wmhri model file"
                    )
                weights = {k: _read_array(group[k], path) for k in group}
    except WmhriError:
        raise
    except (OSError, KeyError, ValueError, TypeError, RuntimeError) as exc:
        raise WmhriError(
            f"{path}: not a readable HDF5 file ({_short(exc)}); "
            "it may be truncated or corrupt, rerun the stage that makes it"
        ) from exc
    _check_dims(spec, data, path)
    _check_content(spec, data, attrs, path)
    for name, a in [*data.items(), *weights.items()]:
        if a.dtype.kind == "f" and not np.isfinite(a).all():
            raise WmhriError(
                f"{path}: dataset '{name}' contains NaN or inf; rerun the stage that makes it"
            )
    return Artefact(path, found, data, attrs, weights)


def _read_dataset(f: h5py.File, d: Dataset, path: Path) -> np.ndarray:
    if d.name not in f or not isinstance(f[d.name], h5py.Dataset):
        raise WmhriError(f"{path}: missing dataset '{d.name}'; file is incomplete")
    if d.dtype == "str":
        return np.array([s.decode() if isinstance(s, bytes) else str(s) for s in f[d.name][()]])
    a = _read_array(f[d.name], path)
    if a.dtype != np.dtype(d.dtype):
        raise WmhriError(f"{path}: dataset '{d.name}' has dtype {a.dtype}, expected {d.dtype}")
    return a


def _read_array(ds: h5py.Dataset, path: Path) -> np.ndarray:
    if ds.dtype.kind not in "biuf":  # refuse object, opaque and string payloads
        raise WmhriError(f"{path}: dataset '{ds.name}' has unsupported dtype {ds.dtype}")
    return ds[()]


def _decode_attr(path: Path, key: str, value: Any) -> Any:
    if isinstance(value, bytes | np.bytes_):
        value = value.decode("utf-8", "replace")
    if key in PLAIN:  # plain since version 2; JSON text in version 1 files
        if isinstance(value, np.integer | int) and not isinstance(value, bool):
            return int(value)
        if (
            isinstance(value, str)
            and not value.startswith(('"', "{", "["))
            and key != ("schema_version")
        ):
            return value
    if not isinstance(value, str):
        raise WmhriError(f"{path}: attribute '{key}' is not JSON text; not a wmhri artefact")
    try:
        return json.loads(value)
    except json.JSONDecodeError:
        raise WmhriError(
            f"{path}: attribute '{key}' is not valid JSON; not a wmhri artefact"
        ) from None


def _limit(spec: Kind, data: Mapping[str, np.ndarray], values: int | str | None) -> int | None:
    """A label bound: an int as given, or the size of the dimension named `values`."""
    if not isinstance(values, str):
        return values
    for d in spec.datasets:
        if values in d.shape and d.name in data:
            return int(data[d.name].shape[d.shape.index(values)])
    return None


def _check_content(spec: Kind, data: Mapping[str, np.ndarray], attrs: dict, path: Path) -> None:
    """Labels in range, and an image bank's images of the size its params record."""
    for d in spec.datasets:
        a, limit = data[d.name], _limit(spec, data, d.values)
        if limit is not None and a.size and (a.min() < 0 or a.max() >= limit):
            bad = a[(a < 0) | (a >= limit)][0]
            raise WmhriError(
                f"{path}: dataset '{d.name}' holds {bad}, outside 0..{limit - 1}; "
                "the file is corrupt or was not written by wmhri"
            )
    size = attrs.get("params", {}).get("size") if isinstance(attrs.get("params"), dict) else None
    if (
        spec.name == "images"
        and isinstance(size, int)
        and data["images"].shape[1:3]
        != (
            size,
            size,
        )
    ):
        raise WmhriError(
            f"{path}: dataset 'images' holds {data['images'].shape[1]}x"
            f"{data['images'].shape[2]} images but the bank records size {size}; regenerate it"
        )


def _coerce(d: Dataset, data: Mapping[str, np.ndarray], path: str | Path) -> np.ndarray:
    if d.name not in data:
        raise ValueError(f"{path}: dataset '{d.name}' missing from data to write")
    a = np.asarray(data[d.name])
    return a.astype(str) if d.dtype == "str" else a.astype(d.dtype, copy=False)


def _check_dims(spec: Kind, arrays: Mapping[str, np.ndarray], path: str | Path) -> None:
    named: dict[str, int] = {}
    for d in spec.datasets:
        a = arrays[d.name]
        if a.ndim != len(d.shape):
            raise WmhriError(
                f"{path}: dataset '{d.name}' has shape {a.shape}, "
                f"expected {len(d.shape)} dimensions"
            )
        for axis, (want, got) in enumerate(zip(d.shape, a.shape, strict=True)):
            if isinstance(want, int) and want != got:
                raise WmhriError(
                    f"{path}: dataset '{d.name}' axis {axis} is {got}, expected {want}"
                )
            if isinstance(want, str) and named.setdefault(want, got) != got:
                raise WmhriError(
                    f"{path}: dataset '{d.name}' axis {axis} is {got}, but "
                    f"other datasets give {want}={named[want]}"
                )


def _kind(kind: str, path: str | Path) -> Kind:
    if kind not in KINDS:
        raise ValueError(f"{path}: unknown artefact kind {kind!r}")
    return KINDS[kind]


def _short(exc: BaseException) -> str:
    return str(exc).split("\n")[0][:120] or type(exc).__name__


def describe(path: str | Path) -> tuple[dict[str, Any], list[tuple[str, str, str]]]:
    """Root attributes and (name, shape, dtype) of every dataset, for `wmhri inspect`."""
    art = read(path)
    rows = [(k, str(v.shape), str(v.dtype)) for k, v in art.data.items()]
    rows += [(f"{WEIGHTS}/{k}", str(v.shape), str(v.dtype)) for k, v in art.weights.items()]
    return art.attrs, rows


def prepare_outputs(*paths: str | Path) -> None:
    """Check, before any work, that every output can be written: its folder exists or can be
    made, and the path is not a folder. A stage then never fails between two of its writes
    for a bad path."""
    outs = [Path(p) for p in paths]
    for p in outs:
        clash = [q for q in outs if q in p.parents]
        if clash:
            raise WmhriError(f"{p}: lies inside another output, {clash[0]}; choose another path")
    for p in outs:
        if p.is_dir():
            raise WmhriError(f"{p}: is a folder; give a file path for this output")
        for parent in [p.parent, *p.parent.parents]:
            if parent.exists() and not parent.is_dir():
                raise WmhriError(f"{p}: {parent} is a file, not a folder; choose another path")
    for p in outs:  # only once every path passed: a failed check makes no folder
        p.parent.mkdir(parents=True, exist_ok=True)
    recover(sorted({p.parent for p in outs}))
    for p in outs:
        if not os.access(p.parent, os.W_OK):
            raise WmhriError(f"{p}: folder {p.parent} is not writable")
