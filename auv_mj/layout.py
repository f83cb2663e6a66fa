"""Named layouts of packed arrays: every packed float vector is declared once, with its field names.

The compiled kernels exchange data in plain float arrays (rows of ``(n, size)`` batches), because
Numba handles those fastest. A `Layout` is the single declaration of what each column means; the
kernels index with the layout's named integer constants, which Numba folds at compile time::

    GAINS = Layout("pd.gains", ("k_p", "k_d", "feedforward"))
    G = GAINS.index                       # a namedtuple of ints: G.k_p == 0, G.k_d == 1, ...

    @njit(cache=True)
    def kernel(g, ...):
        k_p, k_d = g[G.k_p], g[G.k_d]     # named, and a constant inside the compiled code

and Python code packs and unpacks by name (`Layout.pack`, `Layout.unpack`, `Layout.view`), so no
order has to be remembered anywhere else.

A compiled kernel embeds the indices of the layouts it reads. Numba's own cache would check only
the kernel's file, so auv-mj keys its cache directory by a digest of the whole source tree
(``auv_mj/__init__.py``, `_numba_cache`): after a layout is edited, anywhere, every kernel is
recompiled on the next run, and fields may be added or reordered freely.
"""

from __future__ import annotations

import re
from collections import namedtuple
from collections.abc import Iterable, Mapping

import numpy as np

__all__ = ["Layout"]


class Layout:
    """The ordered field names of a packed float array.

    Parameters
    ----------
    name : str
        What the array holds (used in messages and as the namedtuple's type name).
    fields : iterable of str
        Column names, in storage order. They must be valid Python identifiers.

    Attributes
    ----------
    fields : tuple of str
    size : int
    index : namedtuple
        ``index.<field>`` is the column of that field (use it inside Numba kernels).
    """

    def __init__(self, name: str, fields: Iterable[str]):
        self.name = name
        self.fields = tuple(fields)
        if len(set(self.fields)) != len(self.fields):
            raise ValueError(f"layout {name}: duplicate field names")
        self.size = len(self.fields)
        typename = "".join(part.capitalize() for part in re.split(r"[^0-9A-Za-z]+", name) if part)
        self.index = namedtuple(typename or "Index", self.fields)(*range(self.size))

    def __len__(self) -> int:
        return self.size

    def __iter__(self):
        return iter(self.fields)

    def __contains__(self, field: str) -> bool:
        return field in self.fields

    def __repr__(self) -> str:
        return f"Layout({self.name!r}, {self.fields})"

    def __add__(self, other: Layout) -> Layout:
        return Layout(f"{self.name}+{other.name}", self.fields + other.fields)

    def col(self, field: str) -> int:
        """Column of `field` (a KeyError naming the layout if absent)."""
        try:
            return getattr(self.index, field)
        except AttributeError:
            raise KeyError(f"{self.name} has no field {field!r} (fields: {', '.join(self.fields)})") from None

    def empty(self, n: int | None = None, fill: float = np.nan) -> np.ndarray:
        """A ``(size,)`` or ``(n, size)`` array filled with `fill`."""
        shape = (self.size,) if n is None else (int(n), self.size)
        return np.full(shape, fill, dtype=float)

    def pack(self, values: Mapping[str, float] | None = None, **kw) -> np.ndarray:
        """A ``(size,)`` float array from a mapping (all fields required, no others)."""
        vals = {**(values or {}), **kw}
        missing = [f for f in self.fields if f not in vals]
        extra = sorted(set(vals) - set(self.fields))
        if missing or extra:
            raise KeyError(f"{self.name}: missing {missing}, unknown {extra}")
        return np.array([float(vals[f]) for f in self.fields], dtype=float)

    def pack_rows(self, rows: Iterable[Mapping[str, float]]) -> np.ndarray:
        """An ``(n, size)`` C-contiguous array, one mapping per row."""
        out = [self.pack(r) for r in rows]
        return np.ascontiguousarray(np.array(out, dtype=float).reshape(len(out), self.size))

    def unpack(self, row) -> dict[str, float]:
        """``{field: value}`` of one packed row."""
        return {f: float(row[j]) for j, f in enumerate(self.fields)}

    def view(self, array: np.ndarray) -> dict[str, np.ndarray]:
        """``{field: array[..., j]}`` views of a packed array (last axis = the layout)."""
        if array.shape[-1] != self.size:
            raise ValueError(f"{self.name}: last axis must have {self.size} columns (got {array.shape[-1]})")
        return {f: array[..., j] for j, f in enumerate(self.fields)}
