"""The lock of an output folder: an exclusive ``fcntl.flock`` on ``.auv-mj.lock`` in the folder, held
for the whole command; a second writer is refused with one line naming the holder's pid.

Forked workers drop their copy of the lock (``os.register_at_fork``), so a killed command's folder
is free as soon as the command itself is gone. The lock file holds the holder's pid; it is removed
while still held (`release`), and `acquire` locks the file that is there after it got the lock
(the holder before it may have removed the one it opened).
"""

from __future__ import annotations

import contextlib
import errno
import os
from pathlib import Path

from auv_mj.io.atomic_files import _UMASK

__all__ = ["LOCK", "LockRefused", "acquire", "release", "holder"]

LOCK = ".auv-mj.lock"
#: lock files this process holds open (`acquire`)
_HELD_LOCKS: set[int] = set()


def _release_inherited_locks() -> None:
    """In a forked child (a worker of the process pool): drop the copies of the parent's lock fds, so
    that the lock ends with the command that took it, not with its last worker."""
    for fd in list(_HELD_LOCKS):
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD_LOCKS.clear()


os.register_at_fork(after_in_child=_release_inherited_locks)


class LockRefused(Exception):
    """The folder could not be locked: `reason` (one line); `unwritable` when the lock file could
    not even be created (the caller then removes the folders it made)."""

    def __init__(self, reason: str, unwritable: bool = False):
        super().__init__(reason)
        self.reason, self.unwritable = reason, unwritable


def holder(lock: Path) -> str | None:
    """The pid text of another process holding `lock`, or None when it is free (probe only)."""
    import fcntl

    try:
        fd = os.open(lock, os.O_RDONLY)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError:
        try:
            return os.read(fd, 64).decode(errors="replace").strip() or "?"
        finally:
            os.close(fd)
    fcntl.flock(fd, fcntl.LOCK_UN)
    os.close(fd)
    return None


def acquire(path: Path) -> int:
    """Lock the folder `path` (exclusive, non-blocking) and write this pid into the lock file;
    returns the held fd. Raises `LockRefused`."""
    import fcntl

    lock = path / LOCK
    for _ in range(3):
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666 & ~_UMASK)
        except OSError as exc:
            raise LockRefused(f"cannot write into the folder ({exc.strerror or exc})", unwritable=True) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            try:
                pid = os.read(fd, 64).decode(errors="replace").strip() or "?"
            finally:
                os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise LockRefused(f"another auv-mj command (pid {pid}) is writing into this folder") from None
            raise LockRefused(f"cannot lock the folder ({exc.strerror or exc})") from None
        # the holder before us may have removed the file it locked: lock the file that is there
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            _HELD_LOCKS.add(fd)
            return fd
        os.close(fd)
    raise LockRefused("another auv-mj command is writing into this folder")


def release(path: Path, fd: int) -> None:
    """Remove the lock file of folder `path` (while still holding it, see `acquire`) and close `fd`."""
    with contextlib.suppress(OSError):
        (path / LOCK).unlink()
    _HELD_LOCKS.discard(fd)
    os.close(fd)
