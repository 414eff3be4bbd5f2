"""Interrupted stages, run-twice determinism, pickle safety, and a corruption fuzz."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wmhri import artefacts, atomic
from wmhri.controller import load_controller
from wmhri.errors import WmhriError

WMHRI = str(Path(sys.executable).parent / "wmhri")


def _datasets(path: Path) -> dict[str, np.ndarray]:
    out = {}
    with h5py.File(path) as f:
        f.visititems(
            lambda name, obj: (
                out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None
            )
        )
    return out


def test_sigterm_mid_stage_keeps_the_previous_output(tmp_path, tiny_bank):
    out = tmp_path / "vae.h5"
    out.write_bytes(b"previous output")
    proc = subprocess.Popen(
        [
            WMHRI,
            "train-vae",
            "--images",
            str(tiny_bank),
            "--epochs",
            "5000",
            "--out",
            str(out),
            "--metrics",
            str(tmp_path / "m.json"),
            "--plots",
            str(tmp_path / "plots"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(10)  # well past start-up (imports take 2-4 s), well into training
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert any(line.startswith("error: interrupted") for line in stderr.splitlines())
    assert out.read_bytes() == b"previous output"
    assert not list(tmp_path.glob(".wmhri-tmp-*")) and not (tmp_path / "m.json").exists()


KILL_MID_WRITE = """
import os, signal, sys
import numpy as np
from wmhri import atomic
from wmhri.task import STATE_NAMES
n = 48
data = {"images": np.ones((n, 8, 8, 3), np.uint8), "state": np.arange(n) % 12,
        "split": np.zeros(n, np.uint8), "state_names": np.array(STATE_NAMES)}
with atomic.atomic_path(sys.argv[1]) as tmp:
    tmp.write_bytes(b"half")
    os.kill(os.getpid(), signal.SIGKILL)
"""


def test_sigkill_mid_write_leaves_old_file_and_a_harmless_temp(tmp_path):
    final = tmp_path / "images.h5"
    final.write_bytes(b"old good file")
    done = subprocess.run([sys.executable, "-c", KILL_MID_WRITE, str(final)])
    assert done.returncode == -signal.SIGKILL
    assert final.read_bytes() == b"old good file"
    temps = list(tmp_path.glob(".wmhri-tmp-*"))
    assert len(temps) == 1
    old = time.time() - 3600
    os.utime(temps[0], (old, old))
    atomic.clean_stale_temps(tmp_path)  # what the next write does first
    assert not list(tmp_path.glob(".wmhri-tmp-*"))


def test_stages_are_bit_identical_run_to_run(cli, tmp_path, chain):
    d = tmp_path
    steps = [
        (
            "generate-images",
            "--per-state",
            "6",
            "--seed",
            "3",
            "--out",
            d / "images.h5",
            "--plot",
            d / "images.png",
        ),
        (
            "train-vae",
            "--images",
            d / "images.h5",
            "--epochs",
            "3",
            "--out",
            d / "vae.h5",
            "--metrics",
            d / "vae.json",
            "--plots",
            d / "plots",
        ),
        (
            "collect",
            "--images",
            d / "images.h5",
            "--vae",
            d / "vae.h5",
            "--episodes",
            "40",
            "--out",
            d / "transitions.h5",
        ),
        (
            "train-mdn",
            "--transitions",
            d / "transitions.h5",
            "--vae",
            d / "vae.h5",
            "--images",
            d / "images.h5",
            "--components",
            "4",
            "--hidden",
            "16",
            "--epochs",
            "3",
            "--out",
            d / "mdn.h5",
            "--metrics",
            d / "mdn.json",
            "--plots",
            d / "plots",
        ),
        (
            "train-controller",
            "--source",
            "dream",
            "--episodes",
            "40",
            "--images",
            d / "images.h5",
            "--vae",
            d / "vae.h5",
            "--mdn",
            d / "mdn.h5",
            "--out",
            d / "c.h5",
            "--metrics",
            d / "c.json",
            "--plots",
            d / "plots",
        ),
    ]
    for step in steps:
        assert cli(*step).exit_code == 0, step
    for name in ("images", "vae", "transitions", "mdn"):
        a, b = _datasets(d / f"{name}.h5"), _datasets(chain[name])
        assert a.keys() == b.keys()
        for key in a:
            assert np.array_equal(a[key], b[key]), (name, key)
    rerun = [str(x) for x in steps[-1]]
    rerun[rerun.index(str(d / "c.h5"))] = str(d / "c2.h5")
    assert cli(*rerun).exit_code == 0
    a, b = _datasets(d / "c.h5"), _datasets(d / "c2.h5")
    assert a.keys() == b.keys() and len(a) > 3
    assert all(np.array_equal(a[k], b[k]) for k in a)
    # no timestamp in the file: same inputs, same bytes, so DVC skips what is downstream
    assert artefacts.sha256(d / "c.h5") == artefacts.sha256(d / "c2.h5")


def test_pickle_payloads_are_refused_not_executed(tmp_path):
    import pickle

    marker = tmp_path / "executed"

    class Evil:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    path = tmp_path / "evil.h5"
    with h5py.File(path, "w") as f:
        f.attrs["kind"] = np.void(pickle.dumps(Evil()))
        f["images"] = np.frombuffer(pickle.dumps(Evil()), np.uint8)
    with pytest.raises(WmhriError, match="not JSON"):
        artefacts.read(path)
    opaque = tmp_path / "opaque.h5"
    artefacts.write(opaque, "vae", {"loss_curve": np.zeros((1, 3), np.float32)}, weights={})
    with h5py.File(opaque, "a") as f:
        f["weights"]["w"] = np.void(pickle.dumps(Evil()))
    with pytest.raises(WmhriError, match="unsupported dtype"):
        artefacts.read(opaque)
    assert not marker.exists()


def _valid_file(tmp_path: Path) -> Path:
    from wmhri.task import STATE_NAMES

    n = 24
    return artefacts.write(
        tmp_path / "a.h5",
        "images",
        {
            "images": np.arange(n * 8 * 8 * 3, dtype=np.uint8).reshape(n, 8, 8, 3),
            "state": np.arange(n) % 12,
            "split": np.zeros(n, np.uint8),
            "state_names": np.array(STATE_NAMES),
        },
    )


CORRUPTIONS = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0.0, 0.99)),
    st.tuples(
        st.just("flip"),
        st.lists(st.tuples(st.floats(0, 0.999), st.integers(1, 255)), min_size=1, max_size=20),
    ),
    st.tuples(st.just("drop"), st.sampled_from(["images", "state", "split", "state_names"])),
    st.tuples(st.just("dtype"), st.sampled_from(["images", "state", "split"])),
    st.tuples(st.just("shape"), st.sampled_from(["images", "state", "split"])),
    st.tuples(st.just("attr"), st.sampled_from(["kind", "schema_version", "params"])),
)


# derandomize: the same corruptions every run. A random bit flip can send the HDF5 library
# into a loop it never leaves (seen once in CI, at 100% CPU for 15 minutes), which a test
# cannot time out; these examples were checked to finish.
@settings(
    max_examples=120,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(corruption=CORRUPTIONS)
def test_fuzz_reader_loads_valid_or_raises_the_clear_error(tmp_path, corruption):
    path = _valid_file(tmp_path)
    how, arg = corruption
    raw = bytearray(path.read_bytes())
    if how == "truncate":
        path.write_bytes(bytes(raw[: int(arg * len(raw))]))
    elif how == "flip":
        for pos, xor in arg:
            raw[int(pos * len(raw))] ^= xor
        path.write_bytes(bytes(raw))
    else:
        with h5py.File(path, "a") as f:
            if how == "drop":
                del f[arg]
            elif how == "dtype":
                data = f[arg][()]
                del f[arg]
                f[arg] = data.astype(np.float64)
            elif how == "shape":
                data = f[arg][()]
                del f[arg]
                f[arg] = data.reshape(-1)[: max(1, data.size // 2)]
            else:
                f.attrs[arg] = "{not json"
    try:
        art = artefacts.read(path)
    except WmhriError as exc:
        assert str(path) in str(exc)
    else:
        assert art.kind == "images" and art["images"].shape[1:] == (8, 8, 3)
        assert len(art["state"]) == len(art["images"])


def test_evaluate_and_dream_are_bit_identical_run_to_run(cli, controllers, tmp_path):
    c = controllers
    for i in (1, 2):
        assert (
            cli(
                "evaluate",
                "--controller",
                c["dream"],
                "--vae",
                c["vae"],
                "--images",
                c["images"],
                "--runs",
                "2",
                "--episodes",
                "15",
                "--out",
                tmp_path / f"e{i}.json",
            ).exit_code
            == 0
        )
        assert (
            cli(
                "dream",
                "--controller",
                c["dream"],
                "--mdn",
                c["mdn"],
                "--vae",
                c["vae"],
                "--images",
                c["images"],
                "--rollouts",
                "2",
                "--steps",
                "3",
                "--out",
                tmp_path / f"d{i}.h5",
                "--plot",
                tmp_path / f"d{i}.png",
            ).exit_code
            == 0
        )
    assert (tmp_path / "e1.json").read_text() == (tmp_path / "e2.json").read_text()
    a, b = _datasets(tmp_path / "d1.h5"), _datasets(tmp_path / "d2.h5")
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    assert artefacts.sha256(tmp_path / "d1.h5") == artefacts.sha256(tmp_path / "d2.h5")


def test_empty_transitions_and_zero_temperature(cli, chain, tmp_path):
    tr = artefacts.read(chain["transitions"], "transitions")
    empty = {k: (v[:0] if k != "coverage" else v) for k, v in tr.data.items()}
    path = artefacts.write(tmp_path / "t.h5", "transitions", empty, inputs=tr.inputs)
    r = cli(
        "train-mdn",
        "--transitions",
        path,
        "--vae",
        chain["vae"],
        "--images",
        chain["images"],
        "--out",
        tmp_path / "m.h5",
    )
    assert r.exit_code == 1 and "no non-terminal transitions" in r.stderr
    for args in (
        ("dream", "--temperature", "0"),
        ("train-controller", "--source", "dream", "--temperature", "0"),
    ):
        r = cli(*args, "--out", tmp_path / "x.h5")
        assert r.exit_code == 2 and r.stderr.startswith("error: --temperature must be > 0")
    assert not (tmp_path / "m.h5").exists() and not (tmp_path / "x.h5").exists()


@settings(
    max_examples=60,
    deadline=None,
    derandomize=True,  # as above: the same corruptions every run
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    cut=st.floats(0.0, 0.99),
    flips=st.lists(st.tuples(st.floats(0, 0.999), st.integers(1, 255)), max_size=10),
)
def test_fuzz_model_artefacts(tmp_path, cut, flips):
    """A controller artefact (config + weights group), truncated and/or with flipped bytes."""
    from wmhri import checkpoints
    from wmhri.controller import ControllerConfig, QNet

    path = checkpoints.save(
        tmp_path / "c.h5",
        "controller",
        QNet(ControllerConfig()),
        {
            "curve_return": np.zeros(3, np.float32),
            "curve_success": np.zeros(3, bool),
            "curve_real_steps": np.arange(3),
        },
        params={},
        inputs={},
    )
    raw = bytearray(path.read_bytes())
    for pos, xor in flips:
        raw[int(pos * len(raw))] ^= xor
    path.write_bytes(bytes(raw[: max(1, int((1 - cut) * len(raw)))]))
    try:
        q, _ = load_controller(path)
    except WmhriError as exc:
        assert str(path) in str(exc)
    else:
        assert q.cfg.obs_dim > 0


def test_transaction_replaces_all_outputs_or_none(tmp_path):
    a, b = tmp_path / "a.h5", tmp_path / "sub" / "b.json"
    b.parent.mkdir()
    a.write_text("old a")
    b.write_text("old b")
    with pytest.raises(RuntimeError), atomic.transaction():
        with atomic.atomic_path(a) as tmp:
            tmp.write_text("new a")
        assert a.read_text() == "old a"  # written, but waiting for the commit
        raise RuntimeError("the stage fails before its second output")
    assert (a.read_text(), b.read_text()) == ("old a", "old b")
    assert not list(tmp_path.rglob(".wmhri-*"))
    with atomic.transaction():
        for path, text in ((a, "new a"), (b, "new b")):
            with atomic.atomic_path(path) as tmp:
                tmp.write_text(text)
    assert (a.read_text(), b.read_text()) == ("new a", "new b")
    assert not list(tmp_path.rglob(".wmhri-*"))


@pytest.mark.parametrize("relative", [False, True])
def test_a_long_stage_keeps_its_waiting_temps(tmp_path, monkeypatch, relative):
    """Also with relative output paths, as the stages give them (data/metrics/...): the
    temps are then found by a relative glob but were made with absolute names."""
    monkeypatch.chdir(tmp_path)
    folder = Path("out") if relative else tmp_path / "out"
    with atomic.transaction():
        with atomic.atomic_path(folder / "a.txt") as tmp:
            tmp.write_text("a")
        old = time.time() - 3600  # as if the stage then trained for an hour
        os.utime(tmp, (old, old))
        with atomic.atomic_path(folder / "b.txt") as tmp2:  # cleans stale temps first
            tmp2.write_text("b")
    assert (folder / "a.txt").read_text() == "a" and (folder / "b.txt").read_text() == "b"


COMMIT_IN_CHILD = """
import os, signal, sys
from wmhri import atomic
when, sig, paths = sys.argv[1], getattr(signal, sys.argv[2]), sys.argv[3:]
atomic.sigterm_interrupts()  # as the CLI does
real_replace, fired = os.replace, []
def replace_then_signal(src, dst):
    real_replace(src, dst)
    placed = "journal" if ".wmhri-journal-" in str(dst) else "output"
    if placed == when and not fired:  # the first journal, or the first output, is in place
        fired.append(dst)
        os.kill(os.getpid(), sig)
os.replace = replace_then_signal
tx = None
try:
    with atomic.transaction() as tx:
        for path in paths:
            with atomic.atomic_path(path) as tmp:
                tmp.write_text("new")
except KeyboardInterrupt:
    print("interrupted, committed:", tx.committed)
"""


def _commit_in_child(folder: Path, when: str, sig: str):
    """Two old outputs in two folders; a child commits new ones and gets `sig` `when`."""
    a, b = folder / "a.h5", folder / "metrics" / "b.json"
    b.parent.mkdir(parents=True)
    a.write_text("old")
    b.write_text("old")
    cmd = [sys.executable, "-c", COMMIT_IN_CHILD, when, sig, str(a), str(b)]
    return a, b, subprocess.run(cmd, capture_output=True, text=True)


def test_sigkill_mid_commit_is_rolled_forward_by_the_next_stage(tmp_path):
    a, b, done = _commit_in_child(tmp_path, "output", "SIGKILL")
    assert done.returncode == -signal.SIGKILL
    assert (a.read_text(), b.read_text()) == ("new", "old")  # the mixed set SIGKILL left
    assert len(list(tmp_path.rglob(".wmhri-journal-*"))) == 2
    artefacts.prepare_outputs(b)  # the next stage's first step, with any one of the outputs
    assert (a.read_text(), b.read_text()) == ("new", "new")
    assert not list(tmp_path.rglob(".wmhri-*"))


def test_a_stage_failing_after_its_first_write_replaces_nothing(
    cli, tiny_mdn_args, tmp_path, monkeypatch
):
    import stages.train_mdn

    out, metrics = tmp_path / "mdn.h5", tmp_path / "mdn.json"
    out.write_bytes(b"previous model")
    metrics.write_text("previous metrics")

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device", str(tmp_path / "plots" / "mdn_loss.csv"))

    monkeypatch.setattr(stages.train_mdn, "save_csv", full_disk)  # the last of its writes
    r = cli(*tiny_mdn_args(out))
    assert r.exit_code == 1 and "No space left on device" in r.stderr
    assert out.read_bytes() == b"previous model"  # written to a temp, never moved in
    assert metrics.read_text() == "previous metrics"
    assert not list(tmp_path.rglob(".wmhri-*"))


def test_sigkill_before_every_journal_is_written_is_undone(tmp_path):
    a, b, done = _commit_in_child(tmp_path, "journal", "SIGKILL")
    assert done.returncode == -signal.SIGKILL
    assert len(list(tmp_path.rglob(".wmhri-journal-*"))) == 1
    old = time.time() - 3600  # even once the temps are stale, nothing is half-applied
    for p in tmp_path.rglob(".wmhri-*"):
        os.utime(p, (old, old))
    atomic.recover([b.parent])  # a stage writing into the folder without a journal
    atomic.recover([tmp_path])
    assert (a.read_text(), b.read_text()) == ("old", "old")
    assert not list(tmp_path.rglob(".wmhri-*"))


def test_sigterm_during_the_commit_waits_for_it(tmp_path):
    a, b, done = _commit_in_child(tmp_path, "output", "SIGTERM")
    assert done.stdout.strip() == "interrupted, committed: True", done.stderr
    assert (a.read_text(), b.read_text()) == ("new", "new")
    assert not list(tmp_path.rglob(".wmhri-*"))


def test_a_running_writers_journal_and_temps_are_left_alone(tmp_path):
    final = tmp_path / "a.h5"
    final.write_text("old")
    writer = subprocess.Popen(["sleep", "30"])  # stands in for a stage still committing
    try:
        tmp = tmp_path / f"{atomic.TMP_PREFIX}{writer.pid}-x.h5"
        tmp.write_text("new")
        journal = tmp_path / f"{atomic.JOURNAL_PREFIX}{writer.pid}-0.json"
        journal.write_text(
            json.dumps({"replace": [[tmp.name, final.name]], "journals": [journal.name]})
        )
        old = time.time() - 3600
        os.utime(tmp, (old, old))
        atomic.recover([tmp_path])
        assert final.read_text() == "old" and tmp.exists() and journal.exists()
    finally:
        writer.kill()
        writer.wait()
    atomic.recover([tmp_path])  # the writer is gone: its complete commit is finished
    assert final.read_text() == "new" and not list(tmp_path.glob(".wmhri-*"))


def test_a_nested_transaction_is_part_of_the_outer_one(tmp_path):
    with atomic.transaction() as outer:
        with atomic.transaction() as inner:
            with atomic.atomic_path(tmp_path / "a.txt") as tmp:
                tmp.write_text("a")
            inner.discard()  # e.g. an in-process CLI call that failed
        assert inner is outer
    assert not (tmp_path / "a.txt").exists() and not list(tmp_path.glob(".wmhri-*"))


def test_a_commit_cut_short_settles_after_the_project_moved(tmp_path):
    first = tmp_path / "first"
    _, _, done = _commit_in_child(first, "output", "SIGKILL")
    assert done.returncode == -signal.SIGKILL
    moved = tmp_path / "moved"
    first.rename(moved)  # e.g. mounted at another path in the next container
    atomic.recover([moved, moved / "metrics"])
    assert (moved / "a.h5").read_text() == "new" and (
        moved / "metrics" / "b.json"
    ).read_text() == "new"
    assert not list(moved.rglob(".wmhri-*"))


def test_a_journal_with_our_own_pid_is_a_dead_namesakes(tmp_path):
    final, tmp = tmp_path / "a.h5", tmp_path / f"{atomic.TMP_PREFIX}{os.getpid()}-x.h5"
    final.write_text("old")
    tmp.write_text("new")
    journal = tmp_path / f"{atomic.JOURNAL_PREFIX}{os.getpid()}-0.json"
    journal.write_text(
        json.dumps({"replace": [[tmp.name, final.name]], "journals": [journal.name]})
    )
    atomic.recover([tmp_path])  # a container's earlier run had our pid and was killed
    assert final.read_text() == "new" and not list(tmp_path.glob(".wmhri-*"))


def test_outputs_get_the_umasks_permissions_not_mkstemps_private_ones(tmp_path):
    """Other users (a DVC cache shared by a team) can read what a stage writes."""
    umask = os.umask(0o022)
    try:
        with atomic.atomic_path(tmp_path / "a.h5") as tmp:
            tmp.write_text("new")
    finally:
        os.umask(umask)
    assert (tmp_path / "a.h5").stat().st_mode & 0o777 == 0o644
