"""Files written atomically: a file is written under a temporary name in its folder and renamed
into place (``os.replace`` is atomic on one filesystem), so a reader never sees half a file.

Every file auv-mj writes goes through this module (CSV columns, JSON, TOML, raw bytes); the output
folders that hold them are `auv_mj.io.outputs`, their manifests `auv_mj.io.manifests`.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import math
import os
from collections.abc import Iterable, Mapping
from json.encoder import encode_basestring_ascii
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

__all__ = ["atomic_write_bytes", "atomic_write_chunks", "write_csv", "read_csv", "write_json", "write_toml",
           "to_jsonable", "json_text"]

_UMASK = os.umask(0)
os.umask(_UMASK)
#: temporary names: ``.<name>.<pid>-<n>.tmp`` beside the target (created exclusively; a name left by a
#: killed writer is skipped)
_TMP_NUMBERS = itertools.count()
_TMP_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write `data` to `path` via a temporary file in the same folder and a rename."""
    return atomic_write_chunks(path, (data,))


def atomic_write_chunks(path: str | os.PathLike, chunks: Iterable[bytes]) -> Path:
    """`atomic_write_bytes` of the concatenated `chunks`, written as they come (a large file made
    piece by piece, e.g. a study's manifest, is never held whole).

    The temporary file is created exclusively (0600, as ``tempfile.mkstemp`` would, under a name of
    this process) and given the usual permissions before the rename; the folder is made if missing.
    A study writes a few files per run, so this is the bare system calls (half the CPU of
    ``mkstemp`` and a file object)."""
    target = os.fspath(path)
    folder, name = os.path.split(target)
    while True:
        tmp = os.path.join(folder, f".{name}.{os.getpid()}-{next(_TMP_NUMBERS)}.tmp")
        try:
            fd = os.open(tmp, _TMP_FLAGS, 0o600)
            break
        except FileExistsError:   # left by a killed writer of the same pid: the next number
            continue
        except FileNotFoundError:
            if not folder or os.path.isdir(folder):
                raise
            os.makedirs(folder, exist_ok=True)
    try:
        try:
            for data in chunks:
                view = memoryview(data)
                while view.nbytes:
                    view = view[os.write(fd, view):]
            os.fchmod(fd, 0o666 & ~_UMASK)   # created 0600; give the file the usual permissions
        finally:
            os.close(fd)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return Path(target)


def write_csv(path: str | os.PathLike, columns: Mapping[str, np.ndarray], fmt: str = "%.10g") -> Path:
    """Write equal-length columns with a header row."""
    return atomic_write_bytes(path, csv_bytes(columns, fmt))


#: tables of at least this many values in the default format are formatted in compiled code
#: (`auv_mj.io.floatfmt`: 5x faster than Python's ``%``, the same text)
COMPILED_CSV = 4096


def csv_bytes(columns: Mapping[str, np.ndarray], fmt: str = "%.10g") -> bytes:
    """`write_csv`'s contents: ``np.savetxt(data, fmt, delimiter=",", header=names, comments="")``
    of the columns side by side, byte for byte (tested): in the default format and from
    `COMPILED_CSV` values on by `auv_mj.io.floatfmt`, else every row by one ``%`` over the whole
    table (savetxt formats row by row, a fifth slower)."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    if not isinstance(fmt, str) or fmt.count("%") != 1 or data.ndim != 2 or not data.shape[1]:
        buf = io.BytesIO()   # other formats (several specifiers, literal %): savetxt itself
        np.savetxt(buf, data, fmt=fmt, delimiter=",", header=",".join(names), comments="")
        return buf.getvalue()
    head = (",".join(names) + "\n").encode("latin1")
    if fmt == "%.10g" and data.size >= COMPILED_CSV:
        from auv_mj.io import floatfmt

        return head + floatfmt.format_rows(data)
    row = ",".join([fmt] * data.shape[1]) + "\n"
    return head + ((row * data.shape[0]) % tuple(data.ravel().tolist())).encode("latin1")


def read_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a file written by `write_csv` back into columns."""
    with open(path, encoding="utf-8") as fh:
        names = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {n: data[:, i] for i, n in enumerate(names)}


def to_jsonable(obj) -> Any:
    """Numpy scalars/arrays, paths and dataclass-like values to JSON types (inf stays a float)."""
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    return obj


def json_text(obj, indent: str = "") -> str:
    """``json.dumps(to_jsonable(obj), indent=2, allow_nan=True)``, the same text character for
    character (tested), made in one pass by plain recursion (the json module's indented encoder is
    its pure-Python one, several times slower; a study writes a few documents per run). `indent`:
    the indentation of the document's own lines after the first (nested documents)."""
    out: list[str] = []
    _emit(obj, "\n" + indent, out)
    return "".join(out)


_INF = float("inf")


def _float(o: float) -> str:   # json's floatstr with allow_nan
    return "NaN" if o != o else "Infinity" if o == _INF else "-Infinity" if o == -_INF else float.__repr__(o)


def _emit(o, nl: str, out: list[str]) -> None:
    t = type(o)
    if t is float:   # the plain types first, by type (most leaves), then the general cases
        out.append(_float(o))
    elif t is str:
        out.append(encode_basestring_ascii(o))
    elif t is dict:
        _emit_items(o, nl, out)
    elif t is int:
        out.append(int.__repr__(o))
    elif t is list or t is tuple:
        _emit_list(o, nl, out)
    elif o is None:
        out.append("null")
    elif o is True:
        out.append("true")
    elif o is False:
        out.append("false")
    # to_jsonable's cases in its order, then json's for what to_jsonable leaves as it is
    elif isinstance(o, Mapping):
        _emit_items(o, nl, out)
    elif isinstance(o, (list, tuple)):
        _emit_list(o, nl, out)
    elif isinstance(o, np.ndarray):
        _emit(o.tolist(), nl, out)
    elif isinstance(o, np.generic):
        _emit(o.item(), nl, out)
    elif isinstance(o, Path):
        out.append(encode_basestring_ascii(str(o)))
    elif isinstance(o, str):
        out.append(encode_basestring_ascii(o))
    elif isinstance(o, int):
        out.append(int.__repr__(o))
    elif isinstance(o, float):
        out.append(_float(o))
    else:
        raise TypeError(f"Object of type {type(o).__name__} is not JSON serializable")


def _emit_items(o, nl: str, out: list[str]) -> None:
    if not o:
        out.append("{}")
        return
    inner = nl + "  "
    sep = "{" + inner
    for k, v in o.items():
        out.append(sep)
        out.append(encode_basestring_ascii(k if type(k) is str else str(k)))
        out.append(": ")
        t = type(v)
        if t is float:
            out.append(_float(v))
        elif t is str:
            out.append(encode_basestring_ascii(v))
        else:
            _emit(v, inner, out)
        sep = "," + inner
    out.append(nl + "}")


def _emit_list(o, nl: str, out: list[str]) -> None:
    if not o:
        out.append("[]")
        return
    inner = nl + "  "
    sep = "[" + inner
    for v in o:
        out.append(sep)
        _emit(v, inner, out)
        sep = "," + inner
    out.append(nl + "]")


def write_json(path: str | os.PathLike, obj) -> Path:
    """Write JSON (indent 2). Non-finite floats are written as ``Infinity``/``NaN``, which Python's
    json module (and most scientific tools) read back; a diverged run's metrics are infinite."""
    return atomic_write_bytes(path, (json_text(obj) + "\n").encode())


def _toml_clean(obj):
    if isinstance(obj, Mapping):
        return {str(k): _toml_clean(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, (list, tuple)):
        return [_toml_clean(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    return obj


def write_toml(path: str | os.PathLike, obj: Mapping, header: str = "") -> Path:
    text = tomli_w.dumps(_toml_clean(to_jsonable(obj)))  # pyright: ignore[reportArgumentType]
    if header:
        text = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines()) + "\n" + text
    return atomic_write_bytes(path, text.encode())

