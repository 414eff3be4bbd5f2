"""A stage's outputs replaced all together or not at all.

Guaranteed (tests/test_hardening.py kills stages to check each):

- A file is written under a temporary name (`.wmhri-tmp-<pid>-*`) beside its final path,
  fsynced, then renamed over it: a reader sees the old file or the whole new one.
- Inside `transaction()` (every CLI command runs in one) the renames wait for the end of
  the stage and happen together. An error, Ctrl-C or SIGTERM before the end replaces
  nothing; Ctrl-C or SIGTERM during the renames waits for them to finish.
- SIGKILL at any moment leaves the previous outputs, or (mid-commit) a set that the next
  stage writing to any of the same folders settles before it starts: the commit first
  writes a journal (`.wmhri-journal-<pid>-*`) into every output folder, and settling
  finishes the renames when every journal of the commit is there (renaming may have
  begun) and undoes the commit when one is missing (renaming had not begun). Journals
  hold relative paths, so a moved project still settles.
- The temporary files and journals of a process that is still running are never touched.

Not guaranteed: pids mean nothing across pid namespaces, so a writer in another container
sharing the folder looks dead (only the minute's age rule protects its temporary files);
two stages writing the same output at once each replace it whole, the last one winning;
a temporary file left by SIGKILL outside a commit stays until a stage next writes there.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from wmhri.errors import GateFailure

TMP_PREFIX = ".wmhri-tmp-"
JOURNAL_PREFIX = ".wmhri-journal-"
STALE_AFTER_S = 60  # a dead writer's temporary file is removed once this old
_HELD = (signal.SIGINT, signal.SIGTERM)  # signals that wait for a commit to finish


class Transaction:
    """The outputs written so far, waiting for the commit; `discard()` drops them all."""

    def __init__(self) -> None:
        self.pending: list[tuple[Path, Path]] = []  # (temporary, final)
        self.discarded = False
        self.journaled = False  # a journal may name the temps: only settling touches them
        self.committed = False

    def discard(self) -> None:
        self.discarded = True


_current: Transaction | None = None


@contextlib.contextmanager
def atomic_path(final: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside `final`; on success fsync it and move it into place.

    Inside `transaction()` the move waits for the commit. On any exception, Ctrl-C or
    SIGTERM the temporary file is removed and `final` is left as it was.
    """
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    recover([final.parent])
    fd, name = tempfile.mkstemp(f"{final.suffix}", f"{TMP_PREFIX}{os.getpid()}-", final.parent)
    os.close(fd)
    tmp = Path(name)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file normal permissions
    previous = sigterm_interrupts()
    waiting = False
    try:
        yield tmp
        _fsync(tmp)
        if _current is not None:
            _current.pending.append((tmp, final))
            waiting = True
        else:
            os.replace(tmp, final)
            _fsync_dir(final.parent)
    finally:
        if not waiting:
            tmp.unlink(missing_ok=True)
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def transaction() -> Iterator[Transaction]:
    """Replace every output written inside at once, at the end, or none of them.

    A `GateFailure` (the work is done, its result missed a threshold) still commits. A
    transaction opened inside another one is part of it.
    """
    global _current
    if _current is not None:
        yield _current
        return
    tx = _current = Transaction()
    try:
        yield tx
        if not tx.discarded:
            _commit(tx)
    except GateFailure:
        _commit(tx)
        raise
    finally:
        _current = None
        if not tx.journaled:
            for tmp, _ in tx.pending:
                tmp.unlink(missing_ok=True)


def _commit(tx: Transaction) -> None:
    """Journals into every folder, then the renames, then the journals go."""
    folders = sorted({final.parent for _, final in tx.pending})
    name = f"{JOURNAL_PREFIX}{os.getpid()}-{os.urandom(4).hex()}.json"
    journals = [d / name for d in folders]
    with _signals_held():
        if tx.pending:
            tx.journaled = True
            for j in journals:
                _write_synced(j, _journal_text(j.parent, tx.pending, journals))
            for d in folders:
                _fsync_dir(d)
            for tmp, final in tx.pending:
                os.replace(tmp, final)
            for d in folders:
                _fsync_dir(d)
            for j in journals:
                j.unlink(missing_ok=True)
        tx.committed = True


def _journal_text(folder: Path, pending: list[tuple[Path, Path]], journals: list[Path]) -> str:
    """Paths relative to `folder` (lexical, never resolved, so no symlink is followed)."""

    def rel(p: Path) -> str:
        return os.path.relpath(os.path.abspath(p), os.path.abspath(folder))

    pairs = [[rel(tmp), rel(final)] for tmp, final in pending]
    return json.dumps({"replace": pairs, "journals": [rel(j) for j in journals]})


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Record Ctrl-C and SIGTERM instead of acting on them; re-send them after the block.

    Python runs signal handlers in the main thread whichever thread the signal hits, so
    swapping the handlers holds the signal back for the whole process. Off the main
    thread nothing can be swapped.
    """
    caught: list[int] = []
    previous: dict[int, Any] = {}
    with contextlib.suppress(ValueError):  # ValueError: not the main thread
        for s in _HELD:
            previous[s] = signal.signal(s, lambda n, f: caught.append(n))
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        for n in caught:
            signal.raise_signal(n)


def recover(folders: list[Path]) -> None:
    """Settle any commit a SIGKILL cut short in these folders, then remove stale temps.

    Journals first, in every folder: a journal may name temps in another of the folders."""
    for folder in folders:
        for journal in sorted(folder.glob(f"{JOURNAL_PREFIX}*.json")):
            _settle(journal)
    for folder in folders:
        clean_stale_temps(folder)


def clean_stale_temps(folder: Path) -> None:
    """Remove temporary files of writers that are gone and that are over a minute old
    (in case the pid is another machine's); this transaction's waiting ones stay."""
    now = time.time()
    # absolute both sides: mkstemp names the temps absolutely, a relative folder globs
    # relative names, and a waiting temp missed here would be deleted before the commit
    pending = _current.pending if _current is not None else []
    waiting = {os.path.abspath(tmp) for tmp, _ in pending}
    for p in folder.glob(f"{TMP_PREFIX}*"):
        if os.path.abspath(p) in waiting or _writer_alive(p.name, TMP_PREFIX):
            continue
        with contextlib.suppress(OSError):
            if now - p.stat().st_mtime > STALE_AFTER_S:
                p.unlink()


def _settle(journal: Path) -> None:
    """Finish or undo the commit `journal` describes, unless its writer still runs."""
    if _writer_alive(journal.name, JOURNAL_PREFIX):
        return
    try:
        entry = json.loads(journal.read_text())
        here = journal.parent
        pairs = [(here / tmp, here / final) for tmp, final in entry["replace"]]
        journals = [here / j for j in entry["journals"]]
    except (OSError, ValueError, KeyError, TypeError):
        journal.unlink(missing_ok=True)  # not one of ours; its temps age out
        return
    if all(j.exists() for j in journals):  # renaming may have begun: finish it
        for tmp, final in pairs:  # every temp was complete and synced before any journal
            with contextlib.suppress(FileNotFoundError):  # another stage settling it too
                os.replace(tmp, final)
    else:  # a journal was never written, so no rename began: undo
        for tmp, _ in pairs:
            tmp.unlink(missing_ok=True)
    for j in [*journals, journal]:
        j.unlink(missing_ok=True)


def _writer_alive(name: str, prefix: str) -> bool:
    """Whether the process whose pid follows `prefix` in a file name is still running.

    A file with this process's own pid is a dead namesake's (a container's earlier run):
    this process settles nothing of its own while it commits."""
    try:
        pid = int(name[len(prefix) :].split("-", 1)[0])
    except ValueError:
        return False
    if pid <= 0 or pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def sigterm_interrupts():
    """Turn SIGTERM into KeyboardInterrupt so `finally` blocks clean up (main thread only).

    Returns the previous handler, or None off the main thread, where it cannot be set."""

    def handler(signum, frame):
        raise KeyboardInterrupt("terminated")

    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        return None


def _write_synced(path: Path, text: str) -> None:
    """Write `path` whole or not at all (a journal is either complete or absent)."""
    tmp = path.with_name(f"{TMP_PREFIX}{os.getpid()}-{path.name}")  # a temp if cut off
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _fsync(path: Path) -> None:
    with open(path, "rb+") as f:
        os.fsync(f.fileno())


def _fsync_dir(folder: Path) -> None:
    """Flush a folder's entries (renames) to disk, where the OS allows it."""
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
