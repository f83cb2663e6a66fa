"""Output folders and the files in them: validated, locked, written atomically, closed by a manifest.

Every file auv-mj writes is written atomically (`auv_mj.io.atomic_files`: under a temporary name in
its folder, then renamed into place), so a reader never sees half a file.

An output folder (``--out``) is handled by `OutputFolder`:

1. **validated** before any work (`OutputFolder.__init__`): not a file, not under a file, not on a
   virtual filesystem (``/proc``, ``/sys``, ``/dev``), its first existing ancestor writable; an
   existing non-empty folder is refused unless ``--overwrite`` (which empties it, only if it is an
   auv-mj folder) or ``--resume`` (which continues it). Nothing is created while validating.
2. **locked** for the whole command (`OutputFolder.open`, `auv_mj.io.folder_lock`): an exclusive ``fcntl.flock`` on
   ``.auv-mj.lock`` in the folder; a second writer is refused with one line naming the holder's pid.
   Forked workers drop their copy of the lock (``os.register_at_fork``), so a killed command's
   folder is free as soon as the command itself is gone.
3. **marked** while running: an ``INCOMPLETE`` file (JSON: command, pid, start time) is the first
   file written; a killed command leaves it, so an incomplete folder says so.
4. **closed** by ``manifest.json``, written last: every file with its size and SHA-256, the command
   line, the versions of auv-mj and its main dependencies, the wall time and ``"status": "complete"``.
   Then ``INCOMPLETE`` and the lock file are removed. `verify` checks a folder against its manifest
   (``auv-mj verify FOLDER``; `auv_mj.io.manifests`).

A command rejected before it starts (bad input) leaves nothing behind: folders created by `open`
are removed again when nothing but the marker was written.

Sub-folders (one per run of a study) carry their own ``manifest.json`` (`write_manifest`) with a
``key`` that identifies the run's configuration, so an interrupted study can skip the runs whose
results are complete (`complete_manifest`).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import shutil
import sys
import time
from collections.abc import Mapping
from pathlib import Path

from auv_mj.errors import ConfigError
from auv_mj.io import folder_lock
from auv_mj.io.atomic_files import to_jsonable, write_json
from auv_mj.io.folder_lock import LOCK
from auv_mj.io.manifests import INCOMPLETE, MANIFEST, versions, write_manifest

__all__ = ["OutputFolder", "output_dir", "identity_mismatch", "RUNS_DIR", "VIRTUAL_ROOTS"]

RUNS_DIR = "runs"
#: file systems that hold no results (the kernel's views); refused as --out
VIRTUAL_ROOTS = ("/proc", "/sys", "/dev")


def _is_virtual(path: Path) -> str | None:
    real = os.path.realpath(path)
    for root in VIRTUAL_ROOTS:
        if real == root or real.startswith(root + "/"):
            return root
    return None


def _subcommand(doc: Mapping) -> str | None:
    """The subcommand a marker or manifest names (its identity, else its argv or command line)."""
    import shlex

    ident = doc.get("identity")
    if isinstance(ident, Mapping) and isinstance(ident.get("command"), str):
        return ident["command"]
    argv = doc.get("argv")
    if not isinstance(argv, list):
        try:
            argv = shlex.split(str(doc.get("command", "")))
        except ValueError:
            return None
    words = [str(a) for a in argv[1:] if not str(a).startswith("-")]
    return words[0] if words else None


def identity_mismatch(folder: str | os.PathLike, identity: Mapping | None, command: list[str] | None = None) -> str:
    """Why `folder` (with a marker or a manifest) was written by another computation than `identity`
    (see `OutputFolder`), or "" when it was not, or when neither file says (nothing to compare).

    The subcommand is compared always (from `identity`, else `command`, an argv); the options when both
    sides record them, the first differing one named.
    """
    folder = Path(folder)
    doc = None
    for name in (INCOMPLETE, MANIFEST):
        try:
            doc = json.loads((folder / name).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(doc, dict):
            break
        doc = None
    if doc is None:
        return ""
    here = None
    if identity is not None:
        here = identity.get("command")
    elif command:
        here = _subcommand({"argv": list(command)})
    there = _subcommand(doc)
    if here and there and here != there:
        return f"the folder holds the output of 'auv-mj {there}', not of 'auv-mj {here}'"
    theirs = doc.get("identity")
    if identity is None or not isinstance(theirs, Mapping):
        return ""
    mine, old = dict(identity.get("options") or {}), dict(theirs.get("options") or {})
    for key in sorted(set(mine) | set(old)):
        if mine.get(key) != old.get(key):
            opt = "--" + key.replace("_", "-")
            return (f"the folder was written with other options ({opt} {json.dumps(old.get(key))} there, "
                    f"{json.dumps(mine.get(key))} here)")
    return ""


def _is_auv_mj_folder(path: Path) -> bool:
    return (path / MANIFEST).is_file() or (path / INCOMPLETE).is_file()


class OutputFolder:
    """The ``--out`` folder of one command: validated now, created and locked by `open`.

    Parameters
    ----------
    out : str or path, optional
        The folder; None means a new ``runs/<timestamp>-<label>`` folder.
    overwrite : bool
        Empty an existing auv-mj folder first (``--overwrite``).
    resume : bool
        Continue in an existing folder (``--resume``): its files are kept.
    resumable : bool
        The command has a ``--resume`` (named in the message that refuses a non-empty folder).
    command : list of str, optional
        The command line, for the marker and the manifest (default: ``sys.argv``).
    option : str
        The option's name in messages.
    identity : mapping, optional
        What the command computes: ``{"command": name, "options": {...}}`` (the parsed options that
        shape its results). Stored in the marker and the manifest; ``--resume`` into a folder whose
        marker or manifest names another command, or other options, is refused (`identity_mismatch`).

    Raises
    ------
    ConfigError
        One line naming the option and the folder: a file, under a file, on a virtual filesystem,
        not writable, not empty (without --overwrite/--resume), or in use by another command.
    """

    def __init__(self, out: str | os.PathLike | None, *, overwrite: bool = False, resume: bool = False,
                 command: list[str] | None = None, option: str = "--out", resumable: bool = False,
                 identity: Mapping | None = None):
        self.given = None if out is None else str(out)
        self.identity = None if identity is None else to_jsonable(dict(identity))
        self.overwrite, self.resume, self.option, self.resumable = overwrite, resume, option, resumable
        self.command = list(sys.argv) if command is None else list(command)
        self.path: Path | None = None
        self._fd: int | None = None
        self._created: Path | None = None
        self._target: Path | None = None
        self._t0 = time.perf_counter()  # the manifest's wall time counts from validation on
        self._started = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
        if self.given is not None:
            self._validate(Path(self.given))
        else:
            self._validate_parent(Path(RUNS_DIR))

    # validation (no side effects) -----------------------------------------------------------
    def _fail(self, message: str, path: Path | str | None = None):
        if path is None:
            path = self.given if self.given is not None else f"{RUNS_DIR}/ (the default)"
        raise ConfigError(message, source=f"{self.option} {path}")

    def _validate(self, path: Path) -> None:
        if not self.given.strip():  # pyright: ignore[reportOptionalMemberAccess]
            self._fail("an empty folder name", "''")
        root = _is_virtual(path)
        if root:
            self._fail(f"is under {root}, a virtual filesystem of the kernel, not a place for results")
        if path.exists() or path.is_symlink():
            if not path.is_dir():
                self._fail("exists and is not a folder (it is a file)")
            if not os.access(path, os.W_OK | os.X_OK):
                self._fail("the folder is not writable")
            holder = folder_lock.holder(path / LOCK)
            if holder is not None:
                self._fail(f"another auv-mj command (pid {holder}) is writing into this folder")
            contents = [p.name for p in path.iterdir() if p.name != LOCK]
            if contents and not (self.overwrite or self.resume):
                hint = "--resume to continue it, --overwrite to replace it" if self.resumable else \
                    "--overwrite to replace it"
                n = len(contents)
                self._fail(f"the folder exists and is not empty ({n} entr{'y' if n == 1 else 'ies'}); pass {hint}, "
                           "or choose another folder")
            if contents and self.resume:
                why = identity_mismatch(path, self.identity, self.command)
                if why:
                    self._fail(f"--resume refused: {why}; resume with the same command and options, or choose "
                               "another folder")
            if contents and self.overwrite and not self.resume and not _is_auv_mj_folder(path):
                self._fail(f"--overwrite refused: the folder is not an auv-mj output folder (no {MANIFEST} "
                           f"or {INCOMPLETE}); empty it yourself or choose another folder")
        else:
            if self.resume:
                self._fail("--resume: the folder does not exist (nothing to resume)")
            self._validate_parent(path)

    def _validate_parent(self, path: Path) -> None:
        parent = path.absolute()
        while not parent.exists():
            if parent.is_symlink():
                self._fail(f"lies under a dangling link ({parent})")
            parent = parent.parent
        if not parent.is_dir():
            self._fail(f"lies under a file ({parent})")
        root = _is_virtual(parent)
        if root:
            self._fail(f"is under {root}, a virtual filesystem of the kernel, not a place for results")
        if not os.access(parent, os.W_OK | os.X_OK):
            self._fail(f"cannot be created: {parent} is not writable")

    # the command's lifetime -----------------------------------------------------------------
    @contextlib.contextmanager
    def open(self, label: str = "out"):
        """Create (if needed) and lock the folder, mark it incomplete, yield its path; on success
        write the manifest last and remove the marker and the lock."""
        path = self._create(label)
        self.path = path
        ok = False
        try:
            self._lock(path)
            self._prepare(path)
            yield path
            ok = True
        except BaseException as exc:
            self._abandon(path, exc)
            raise
        finally:
            if ok:
                self._finish(path)
            self._unlock(path)
            if not ok:
                self._remove_if_empty(path)

    def _create(self, label: str) -> Path:
        if self.given is None:
            stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
            base = Path(RUNS_DIR) / f"{stamp}-{label}"
            k = 1
            while True:
                path = base if k == 1 else base.with_name(f"{base.name}-{k}")
                created = self._mkdirs(path, exist_ok=False)
                if created is not False:
                    return path
                k += 1
        path = Path(self.given)
        self._mkdirs(path, exist_ok=True)
        return path

    def _mkdirs(self, path: Path, exist_ok: bool) -> bool:
        """mkdir -p, remembering the topmost folder created; False if `path` existed (not exist_ok)."""
        self._target = target = path.absolute()
        missing = []
        p = target
        while not p.exists():
            missing.append(p)
            p = p.parent
        if not missing:
            if not target.is_dir():
                self._fail("exists and is not a folder (it is a file)", path)
            return exist_ok
        for q in reversed(missing):
            try:
                os.mkdir(q)
            except FileExistsError:
                if q == target and not exist_ok:
                    return False  # another command claimed this name first
                if not q.is_dir():
                    self._cleanup_created()
                    self._fail("lies under a file" if q != target else "exists and is not a folder", path)
                continue
            except OSError as exc:
                self._cleanup_created()
                self._fail(f"cannot be created ({exc.strerror or exc})", path)
            if self._created is None:
                self._created = q
        return True

    def _lock(self, path: Path) -> None:
        try:
            self._fd = folder_lock.acquire(path)
        except folder_lock.LockRefused as exc:
            if exc.unwritable:
                self._cleanup_created()
            self._fail(exc.reason, path)

    def _prepare(self, path: Path) -> None:
        contents = [p for p in path.iterdir() if p.name != LOCK]
        if contents and not self.resume:
            if not (self.overwrite and _is_auv_mj_folder(path)):
                # someone wrote here between validation and locking
                self._fail("the folder exists and is not empty; pass --overwrite to replace it", path)
            for p in contents:
                if p.is_dir() and not p.is_symlink():
                    shutil.rmtree(p)
                else:
                    p.unlink()
        (path / MANIFEST).unlink(missing_ok=True)  # a resumed folder is incomplete again
        write_json(path / INCOMPLETE, {"status": "running", "command": self.command_line, "pid": os.getpid(),
                                       "started": self._started, "argv": self.command, "identity": self.identity})

    @property
    def command_line(self) -> str:
        import shlex

        args = self.command[1:] if self.command else []
        return "auv-mj " + " ".join(shlex.quote(a) for a in args)

    def _finish(self, path: Path) -> None:
        write_manifest(path, command=self.command_line, argv=self.command, identity=self.identity,
                       versions=versions(),
                       started=self._started,
                       finished=_dt.datetime.now().astimezone().isoformat(timespec="seconds"),
                       wall_s=round(time.perf_counter() - self._t0, 3))
        (path / INCOMPLETE).unlink(missing_ok=True)

    def _abandon(self, path: Path, exc: BaseException) -> None:
        marker = path / INCOMPLETE
        if not marker.exists():
            return
        reason = "interrupted" if isinstance(exc, KeyboardInterrupt) else f"failed ({type(exc).__name__})"
        with contextlib.suppress(OSError):
            write_json(marker, {"status": reason, "command": self.command_line, "pid": os.getpid(),
                                "started": self._started, "argv": self.command, "identity": self.identity})

    def _unlock(self, path: Path) -> None:
        if self._fd is None:
            return
        folder_lock.release(path, self._fd)
        self._fd = None

    def _remove_if_empty(self, path: Path) -> None:
        """After a failure: a folder holding only the marker held no results; remove what we made."""
        try:
            contents = [p.name for p in path.iterdir()]
        except OSError:
            return
        if set(contents) <= {INCOMPLETE}:
            (path / INCOMPLETE).unlink(missing_ok=True)
            self._cleanup_created()

    def _cleanup_created(self) -> None:
        """Remove the folders this command created, if they are empty."""
        if self._created is None:
            return
        p = self._target
        assert p is not None   # set with _created
        while True:
            with contextlib.suppress(OSError):
                p.rmdir()
            if p == self._created or p == p.parent:
                break
            p = p.parent
        self._created = None


def output_dir(out: str | os.PathLike | None, label: str) -> Path:
    """Create and return a folder without validation, lock or manifest (library use; commands use
    `OutputFolder`)."""
    if out is None:
        stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        base = Path(RUNS_DIR) / f"{stamp}-{label}"
        path, k = base, 1
        while path.exists():
            k += 1
            path = base.with_name(f"{base.name}-{k}")
    else:
        path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    return path

