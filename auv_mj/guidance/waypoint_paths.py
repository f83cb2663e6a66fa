"""Paths through waypoints: the C² cubic spline (`WaypointSpline`) and waypoint CSV files
(`load_waypoints_csv`); the straight legs with turns are `auv_mj.guidance.legs`.
"""

from __future__ import annotations

import csv
import math
import os

import numpy as np
from scipy.interpolate import CubicSpline

from auv_mj.errors import ConfigError
from auv_mj.guidance.path_base import Path, _combine

__all__ = ["WaypointSpline", "load_waypoints_csv", "waypoint_array"]

# --------------------------------------------------------------------------- #
# Waypoint splines
# --------------------------------------------------------------------------- #
def waypoint_array(points, key: str, label) -> np.ndarray:
    """Waypoints as a float (N, 2) array of finite x, y [m]; ConfigError under `key` otherwise.

    `label(i)` names point i in the messages (the spline and the legs number them differently)."""
    try:
        P = np.array(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"expected an (N, 2) array of numbers x, y ({exc})", key=key) from None
    if P.ndim != 2 or P.shape[1] != 2:
        raise ConfigError(f"expected an (N, 2) array of x, y (got shape {P.shape})", key=key)
    bad = ~np.all(np.isfinite(P), axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise ConfigError(f"{label(i)} is not finite ({P[i, 0]:g}, {P[i, 1]:g})", key=key)
    return P


def _validate_waypoints(points, closed: bool) -> np.ndarray:
    key = "waypoints"
    P = waypoint_array(points, key, lambda i: f"waypoints[{i}]")
    n_distinct = len(np.unique(P, axis=0)) if P.size else 0
    if n_distinct < 2:
        raise ConfigError(f"need at least 2 distinct points (got {n_distinct})", key=key)
    if closed and len(P) > 1 and np.array_equal(P[0], P[-1]):
        P = P[:-1]
    same = np.all(P[1:] == P[:-1], axis=1)
    if np.any(same):
        i = int(np.argmax(same)) + 1
        raise ConfigError(
            f"waypoints[{i}] repeats waypoints[{i - 1}] ({P[i, 0]:g}, {P[i, 1]:g}); consecutive points must differ",
            key=key,
        )
    if closed and n_distinct < 3:
        raise ConfigError(f"a closed spline needs at least 3 distinct points (got {n_distinct})", key=key)
    return P


class WaypointSpline(Path):
    """C² cubic spline through waypoints, parameterised by cumulative chord length.

    θ ∈ [0, total chord length] [m]; ``‖p′‖ ≈ 1`` but not exactly (use
    :meth:`arc_length` for true arc length).  Open splines use natural end
    conditions (zero curvature at the ends, so the straight extension beyond
    them is curvature-continuous); closed splines are periodic through the
    closing chord from the last point back to the first.  Curvature is
    continuous everywhere (including the seam of a closed spline); dc_c/ds
    jumps at the waypoints.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Waypoints [m], inertial frame.  At least 2 distinct points (3 if
        closed), consecutive points distinct, all finite.  For ``closed=True``
        the last point should not repeat the first; if it does, it is dropped.
    closed : bool
        Periodic spline (lappable) instead of an open one.
    name : str

    Raises
    ------
    ConfigError
        For invalid waypoints, or if the spline has a cusp.

    Attributes
    ----------
    points : ndarray, shape (N, 2)
        The waypoints used (closing duplicate removed).
    knots : ndarray
        θ at each waypoint (for a closed spline also the closing θ = period).
    spline : scipy.interpolate.CubicSpline
        The underlying spline (``spline(theta, nu)``); :meth:`derivatives`
        evaluates the same piecewise polynomial with less per-call overhead.
    """

    def __init__(self, points, closed: bool = False, *, name: str = "waypoints"):
        if not isinstance(closed, (bool, np.bool_)):
            raise ConfigError(f"must be true or false (got {closed!r})", key="closed")
        P = _validate_waypoints(points, bool(closed))
        ring = np.vstack([P, P[:1]]) if closed else P
        t = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ring, axis=0).T))])
        self.spline = CubicSpline(t, ring, axis=0, bc_type="periodic" if closed else "natural")
        self._x = self.spline.x
        c3, c2, c1, c0 = self.spline.c            # each (pieces, 2); p = c3 h³ + c2 h² + c1 h + c0
        # Per piece, [h³, h², h, 1] @ K = [p, p′, p″, p‴] (x, y pairs): K has shape (pieces, 4, 4, 2).
        K = np.zeros((len(self._x) - 1, 4, 4, 2))
        K[:, :, 0] = np.stack([c3, c2, c1, c0], axis=1)               # p
        K[:, 1:, 1] = np.stack([3 * c3, 2 * c2, c1], axis=1)          # p′
        K[:, 2:, 2] = np.stack([6 * c3, 2 * c2], axis=1)              # p″
        K[:, 3, 3] = 6 * c3                                            # p‴
        K = K.reshape(-1, 4, 8)
        x = self._x
        if closed:
            self._x_search, self._x_base = x[1:-1], x[:-1]
        else:
            # Two extra linear pieces, before the start and after the end, make
            # the straight extension part of the same single gather.
            # The end values come from the same arithmetic as θ = theta_end on the
            # last piece, so the extension joins it bit for bit.
            h = np.array([0.0, x[-1] - x[-2]])
            h2 = h * h
            p_end, d_end, _, _ = _combine((2,), (h2 * h, h2, h, 1.0), K[[0, -1]])
            lin = np.zeros((2, 4, 8))
            lin[:, 2, 0:2] = lin[:, 3, 2:4] = d_end              # p = p_end + h p′_end, p′ = p′_end
            lin[:, 3, 0:2] = p_end
            K = np.concatenate([lin[:1], K, lin[1:]])
            # θ = theta_end itself stays on the last spline piece (as in Path._extended).
            self._x_search = np.append(x[:-1], np.nextafter(x[-1], np.inf))
            self._x_base = np.concatenate([x[:1], x[:-1], x[-1:]])
        self._K = np.ascontiguousarray(K)
        self._x_search = np.ascontiguousarray(self._x_search)   # searchsorted here gives the piece index
        self.points = P
        self.knots = t
        P.setflags(write=False)
        t.setflags(write=False)
        super().__init__(name, bool(closed), 0.0, float(t[-1]))
        self._tables  # noqa: B018  (build now; raises ConfigError on a cusp)

    def _breakpoints(self):
        return self._x

    def _derivatives(self, theta):
        # Evaluates the spline's piecewise polynomial directly: one gather and
        # one small matmul for all four derivatives (CubicSpline.__call__
        # needs one call, with its own overhead, per derivative).
        if self.closed:
            theta = np.mod(theta, self.theta_end)
        i = np.searchsorted(self._x_search, theta, side="right")
        h = theta - self._x_base[i]
        h2 = h * h
        return _combine(theta.shape, (h2 * h, h2, h, 1.0), self._K[i])

    def _extended(self, theta):
        # _derivatives already extends an open spline straight (and
        # _tangent_angle's table lookup clamps θ itself).
        return (theta, *self._derivatives(theta))


def load_waypoints_csv(path) -> np.ndarray:
    """Read waypoints from a CSV file with a header naming ``x`` and ``y`` columns.

    Column names are matched case-insensitively after stripping spaces; other
    columns are ignored.  Blank lines and lines starting with ``#`` are
    skipped.  Values are in metres, inertial frame.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file.

    Returns
    -------
    ndarray, shape (N, 2)
        The waypoints, in file order (geometry is validated by
        :class:`WaypointSpline`).

    Raises
    ------
    ConfigError
        Naming the file (and the line, 1-based, header included) if the file
        cannot be read, lacks an x or y column, has a short row or a value that
        is not a finite number, or has no data rows.
    """
    src = os.fspath(path)
    try:
        with open(src, newline="", encoding="utf-8-sig") as fh:
            lines = fh.read().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise ConfigError(f"cannot read waypoints file ({reason})", source=src) from None
    numbered = [(n, ln) for n, ln in enumerate(lines, 1) if ln.strip() and not ln.lstrip().startswith("#")]
    if not numbered:
        raise ConfigError("empty waypoints file (expected a header with x and y columns)", source=src)
    rows = list(csv.reader([ln for _, ln in numbered]))
    header = [h.strip().lower() for h in rows[0]]
    missing = [c for c in ("x", "y") if c not in header]
    if missing:
        raise ConfigError(
            f"line {numbered[0][0]}: header must contain x and y columns (missing {', '.join(missing)}; "
            f"got {', '.join(rows[0]) or 'nothing'})",
            source=src,
        )
    ix, iy = header.index("x"), header.index("y")
    out = []
    for (n, _), row in zip(numbered[1:], rows[1:], strict=False):
        if len(row) <= max(ix, iy):
            raise ConfigError(f"line {n}: expected at least {max(ix, iy) + 1} columns (got {len(row)})", source=src)
        xy = []
        for col, j in (("x", ix), ("y", iy)):
            try:
                v = float(row[j])
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise ConfigError(f"line {n}: {col} is not a finite number ({row[j].strip()!r})", source=src)
            xy.append(v)
        out.append(xy)
    if not out:
        raise ConfigError("no waypoint rows after the header", source=src)
    return np.array(out)

