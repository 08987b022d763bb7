"""One writer per dataset root (or benchmark folder): an OS lock held for a writer's whole lifetime.

``--resume`` repairs a killed recording's open files, so a second ``plato-record --resume`` started
while the first one still runs would "repair" (delete) the live recording's episodes. Every writer
of a root (``plato-record``, fresh or resumed, and ``plato-segment`` on its output) therefore holds
``flock`` on ``<root>.lock`` beside the dataset (next to ``<root>.shards``, outside the folder LeRobot
creates). The kernel drops a ``flock`` when its holder dies, however it dies, so a stale lock file
left by a SIGKILL never blocks the ``--resume`` that repairs it. The file holds the holder's PID,
only to name it in the refusal. ``plato-benchmark`` holds the same lock on its ``--output`` folder: two
benchmarks in one folder would train, evaluate and write results.json over each other's stages.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path


class DatasetLockedError(RuntimeError):
    """Another live process writes this dataset root."""


def lock_path(root: Path) -> Path:
    root = Path(root).resolve()
    return root.parent / f"{root.name}.lock"


def holder_pid(path: Path) -> str:
    try:
        return path.read_text().strip() or "unknown"
    except OSError:
        return "unknown"


def _open_locked(path: Path, what: str, keeps: str) -> int:
    """Open and ``flock`` the lock file; retry when the file was replaced between open and lock."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise DatasetLockedError(
                f"{path.with_suffix('')} is being written by another process (PID {holder_pid(path)}, lock {path}); "
                f"wait for it to finish or stop it (Ctrl-C keeps {keeps}), then {what}."
            ) from None
        # A holder that released and removed the file between our open and our flock leaves us holding
        # a lock nobody else can see: take the lock of the file that is there now instead.
        try:
            if os.stat(path).st_ino == os.fstat(fd).st_ino:
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)


@contextlib.contextmanager
def writer_lock(
    root: Path, what: str = "rerun the same command", keeps: str = "its finished episodes"
) -> Iterator[Path]:
    """Hold the root's writer lock for the ``with`` block; refuse at once if a live process holds it.

    ``what`` is the refusal's fix ("rerun with --resume"), ``keeps`` what Ctrl-C of the holder keeps.
    """
    path = lock_path(root)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = _open_locked(path, what, keeps)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield path
    finally:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()  # while still holding it: a waiter that opened the old file retries (_open_locked)
        os.close(fd)


def ensure_not_being_written(root: Path, what: str, keeps: str = "its finished episodes") -> None:
    """Refuse to read a root that a live writer holds (a recording in progress is not a dataset yet)."""
    path = lock_path(root)
    if not path.exists():
        return
    with writer_lock(root, what, keeps):
        pass
