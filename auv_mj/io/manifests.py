"""Manifests: ``manifest.json`` closes a finished folder (every file with its size and SHA-256, the
command line, the versions of auv-mj and its main dependencies, ``"status": "complete"``);
`verify` checks a folder against it (``auv-mj verify FOLDER``).

Sub-folders (one per run of a study) carry their own manifest (`write_manifest`) with a ``key``
that identifies the run's configuration, so an interrupted study can skip the runs whose results
are complete (`complete_manifest`). ``INCOMPLETE`` marks a folder while it is written
(`auv_mj.io.outputs`).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path

from auv_mj.io.atomic_files import atomic_write_chunks, json_text, to_jsonable
from auv_mj.io.folder_lock import LOCK

__all__ = ["write_manifest", "read_manifest", "complete_manifest", "verify", "versions", "content_key",
           "MANIFEST", "INCOMPLETE", "MANIFEST_VERSION"]

MANIFEST = "manifest.json"
INCOMPLETE = "INCOMPLETE"
MANIFEST_VERSION = 1
_BOOKKEEPING = {MANIFEST, INCOMPLETE, LOCK}


def versions() -> dict[str, str]:
    """Versions of auv-mj, Python and the libraries that shape the results (read once per process:
    `importlib.metadata` parses the installed packages' metadata files, ~10 ms a package, and a
    study asks for the auv-mj version in every run's key)."""
    return dict(_versions())


@functools.lru_cache(maxsize=1)
def _versions() -> dict[str, str]:
    from importlib import metadata

    out = {"python": sys.version.split()[0]}
    for dist in ("auv-mj", "mujoco", "numpy", "numba", "scipy", "rerun-sdk"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:  # pragma: no cover - an uninstalled checkout
            out[dist] = "unknown"
    return out


def content_key(obj) -> str:
    """SHA-256 of `obj` as canonical JSON: the identity of a configuration (e.g. one run's)."""
    text = json.dumps(to_jsonable(obj), sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _listed_files(folder: Path) -> list[Path]:
    """Files of the folder's results: everything but the bookkeeping files and temporary files."""
    return list(_iter_files(folder))


def _iter_files(folder: Path) -> Iterator[Path]:
    """`_listed_files` one at a time, in the order of ``sorted(folder.rglob("*"))`` (depth first,
    names sorted within each folder; symbolic links to folders are not followed), holding one
    folder's names at a time: a study's folder holds a file per run and seed."""

    def walk(d: Path, top: bool) -> Iterator[Path]:
        with os.scandir(d) as it:
            entries = sorted(it, key=lambda e: e.name)
        for e in entries:
            if e.is_dir(follow_symlinks=False):
                yield from walk(Path(e.path), False)
            elif e.is_file() and not (top and e.name in _BOOKKEEPING) and not (
                    e.name.startswith(".") and e.name.endswith(".tmp")):   # a writer's temporary file
                yield Path(e.path)

    return walk(Path(folder), True)


def write_manifest(folder: str | os.PathLike, written: Mapping[str, bytes] | None = None, **fields) -> Path:
    """Write ``manifest.json`` into `folder`, listing every file below it (size, SHA-256).

    `fields` are stored as well (e.g. ``key`` of a run, ``command``); ``status`` is ``complete``.
    The file is `write_json`'s text of the whole document, written entry by entry as the files are
    hashed (a study's folder lists a file per run and seed). `written`: the contents of files the
    caller has just written (path relative to `folder` -> bytes), hashed from memory instead of
    being read back (every file is listed, whether in `written` or not).
    """
    folder = Path(folder)
    head = json_text({"manifest_version": MANIFEST_VERSION, "status": "complete", **fields, "files": []})
    assert head.endswith('"files": []\n}')
    written = written or {}

    def chunks() -> Iterator[bytes]:
        n = 0
        for p in _iter_files(folder):
            rel = p.relative_to(folder).as_posix()
            data = written.get(rel)
            entry = ({"path": rel, "size": p.stat().st_size, "sha256": _sha256(p)} if data is None else
                     {"path": rel, "size": len(data), "sha256": hashlib.sha256(data).hexdigest()})
            text = json_text(entry, "    ")
            yield ((head[:-4] + "[\n    " if n == 0 else ",\n    ") + text).encode()
            n += 1
        yield (head + "\n" if n == 0 else "\n  ]\n}\n").encode()

    return atomic_write_chunks(folder / MANIFEST, chunks())


def read_manifest(folder: str | os.PathLike) -> dict | None:
    """The folder's manifest, or None when it has none (or an unreadable one)."""
    try:
        doc = json.loads((Path(folder) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def verify(folder: str | os.PathLike, *, hashes: bool = True) -> list[str]:
    """What is wrong with a folder against its manifest (empty list: complete and unchanged)."""
    folder = Path(folder)
    problems = []
    if (folder / INCOMPLETE).exists():
        try:
            info = json.loads((folder / INCOMPLETE).read_text(encoding="utf-8"))
            what = f"by '{info.get('command', '?')}' (pid {info.get('pid', '?')}, started {info.get('started', '?')})"
        except (OSError, ValueError, AttributeError):
            what = "by an earlier command"
        problems.append(f"incomplete: left unfinished {what}")
    doc = read_manifest(folder)
    if doc is None:
        if not problems:
            problems.append(f"no {MANIFEST} (not a finished auv-mj folder)")
        return problems
    if doc.get("status") != "complete" or not isinstance(doc.get("files"), list):
        return problems + [f"{MANIFEST} does not mark the folder complete"]
    listed = set()
    for entry in doc["files"]:
        try:
            rel, size, digest = entry["path"], entry["size"], entry["sha256"]
        except (KeyError, TypeError):
            return problems + [f"{MANIFEST} is damaged"]
        listed.add(rel)
        p = folder / rel
        if not p.is_file():
            problems.append(f"{rel} is missing")
        elif p.stat().st_size != size:
            problems.append(f"{rel} has {p.stat().st_size} bytes (manifest: {size})")
        elif hashes and _sha256(p) != digest:
            problems.append(f"{rel} was modified (SHA-256 differs from the manifest)")
    extra = [p.relative_to(folder).as_posix() for p in _listed_files(folder)]
    extra = [r for r in extra if r not in listed]
    if extra:
        problems.append(f"{len(extra)} file(s) not in the manifest, e.g. {extra[0]}")
    return problems


def complete_manifest(folder: str | os.PathLike, key: str) -> dict | None:
    """The manifest of a sub-folder whose results are complete for configuration `key`, else None.

    Complete means: a manifest with this key, and every listed file present with its size (hashes
    are not recomputed here: a resumed study trusts sizes, `verify` checks contents).
    """
    folder = Path(folder)
    doc = read_manifest(folder)
    if doc is None or doc.get("key") != key or doc.get("status") != "complete":
        return None
    if (folder / INCOMPLETE).exists():
        return None
    try:
        for entry in doc["files"]:
            if (folder / entry["path"]).stat().st_size != entry["size"]:
                return None
    except (OSError, KeyError, TypeError):
        return None
    return doc

