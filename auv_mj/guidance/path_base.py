"""Planar reference paths for Serret–Frenet (virtual-target) path following.

A path is a regular planar curve ``p(θ) = (x(θ), y(θ))`` in the inertial frame
(x, y horizontal, metres; see ``docs/conventions.md``), described by its
*native parameter* θ:

========================  =======================================  ==========
path                      native parameter θ                       units of θ
========================  =======================================  ==========
:class:`Line`             arc length from the start                m
:class:`Circle`           polar angle about the centre             rad
:class:`Ellipse`          eccentric angle                          rad
:class:`Sinusoid`         abscissa x                               m
:class:`ClothoidPath`     arc length (intrinsic curve, θ = s)      m
:class:`BulbTurn`         arc length (intrinsic curve, θ = s)      m
:class:`WaypointSpline`   cumulative chord length                  m
========================  =======================================  ==========

The guidance integrates the virtual target in θ (``θ̇ = ṡ / ‖p′(θ)‖``), so
evaluation in θ is exact and cheap; arc length ``s(θ)`` and its inverse are
available through :meth:`Path.arc_length` and :meth:`Path.theta_at`.

Geometry (docs/model.md §2.3), with primes denoting d/dθ::

    ψ_F     = atan2(y′, x′)                                   tangent angle [rad]
    c_c     = (x′y″ − y′x″) / ‖p′‖³                          curvature [1/m], > 0 turning left
    dc_c/ds = [(x′y‴ − y′x‴)‖p′‖² − 3(x′y″ − y′x″)(x′x″ + y′y″)] / ‖p′‖⁶
    ds/dθ   = ‖p′‖

``ψ_F`` is returned *unwrapped*: it is a continuous function of θ, whatever the
order of the queries, including over many laps of a closed path.

Domains
-------
*Closed* paths (:attr:`Path.closed`) are periodic with period
``theta_end − theta_start`` and can be lapped: any θ is valid, and
``arc_length`` adds :attr:`Path.length` per lap.

*Open* paths are defined on ``[theta_start, theta_end]``.  Outside that interval
they are **extended straight along the end tangents**, at the end's parameter
speed: ``p(θ) = p(θ_end) + (θ − θ_end) p′(θ_end)`` beyond the end (and likewise
before the start), with constant ψ_F, zero curvature and zero dc_c/ds.  A
virtual target that overshoots the end of an open path thus keeps a sensible
frame.  ``arc_length`` and ``theta_at`` extend linearly in the same way (s < 0
before the start, s > length beyond the end).  Curvature is generally
discontinuous at the ends of the extension (except for paths that end straight,
like :class:`Line`, :class:`BulbTurn` and the natural :class:`WaypointSpline`).

This module holds the base class and its numerics; the kinds of path are
`auv_mj.guidance.analytic_paths` (line, circle, ellipse, sinusoid),
`auv_mj.guidance.clothoid_paths` (clothoid pieces, the bulb turn),
`auv_mj.guidance.waypoint_paths` (the spline through waypoints, CSV files) and
`auv_mj.guidance.legs` (survey legs); built-in paths by name are
`auv_mj.guidance.paths` (:data:`PATHS`, :func:`make_path`, :func:`path_from_config`).
"""

from __future__ import annotations

import abc
import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from auv_mj.errors import ConfigError

__all__ = ["PathPoint", "Path", "TWO_PI"]

# --------------------------------------------------------------------------- #
# Constants
# --------------------------------------------------------------------------- #
TWO_PI = 2.0 * math.pi

# Numerics of the tabulated arc length and tangent angle (Path base class).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)   # Gauss–Legendre nodes/weights on [-1, 1]
_TABLE_MIN_INTERVALS = 512      # initial number of table intervals per traversal
_TABLE_MAX_INTERVALS = 2**18    # refinement cap
_TABLE_MAX_DPSI = 0.05          # [rad] max tangent-angle change per table interval
_TABLE_MAX_DLOGSPEED = 0.05     # max change of ln‖p′‖ per table interval
_REGULAR_SPEED_RTOL = 1e-9      # ‖p′‖ below this × max‖p′‖ counts as a cusp
_NEWTON_MAX_ITER = 12           # theta_at refinement iterations (converges in ~3)
_NEWTON_RTOL = 4.0 * np.finfo(float).eps


# --------------------------------------------------------------------------- #
# Evaluation result
# --------------------------------------------------------------------------- #
@dataclass(frozen=True)
class PathPoint:
    """Path geometry at one or more parameter values.

    Every field has the shape of the query ``theta`` (a NumPy scalar for a
    scalar query).

    Attributes
    ----------
    x, y : ndarray
        Position [m], inertial frame.
    psi : ndarray
        Tangent angle ψ_F [rad], counter-clockwise from inertial +x, continuous
        (unwrapped) along θ.
    kappa : ndarray
        Curvature c_c = dψ_F/ds [1/m], positive for a left (CCW) turn.
    dkappa : ndarray
        dc_c/ds [1/m²].
    speed : ndarray
        Parameter speed ds/dθ = ‖p′(θ)‖ [m per unit of θ].
    """

    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    kappa: np.ndarray
    dkappa: np.ndarray
    speed: np.ndarray

    @property
    def position(self) -> np.ndarray:
        """Position stacked on a last axis of size 2, shape ``(..., 2)`` [m]."""
        return np.stack([self.x, self.y], axis=-1)


class _Tables(NamedTuple):
    grid: np.ndarray           # θ breakpoints over one traversal, (M+1,)
    s: np.ndarray              # arc length at the breakpoints, (M+1,), s[0] = 0
    psi: np.ndarray            # unwrapped tangent angle at the breakpoints, (M+1,)
    turn: float                # net turning per lap [rad] (closed paths; a multiple of 2π)
    slope: float               # turn / period [rad per unit θ] (closed paths)
    psi_detrended: np.ndarray  # psi − slope (θ − θ_start): periodic for closed paths
    grid_from_start: np.ndarray  # grid − θ_start
    in_principal_range: bool   # open path whose ψ_F never leaves (−π, π): ψ_F = atan2 exactly


def _complex(d: np.ndarray) -> np.ndarray:
    """View an ``(..., 2)`` float array of (x, y) as a complex array ``x + iy`` of shape ``(...)``."""
    return np.ascontiguousarray(d).view(np.complex128)[..., 0]


def _combine(shape: tuple, basis, K: np.ndarray) -> tuple:
    """p, p′, p″, p‴ as linear combinations of basis functions: one small matmul.

    Parameters
    ----------
    shape : tuple
        Shape of θ.
    basis : sequence of ndarray or float
        The m basis functions evaluated at θ (arrays of ``shape`` or scalars).
    K : ndarray, shape (m, 8) or shape + (m, 8)
        Coefficients; columns are x, y, x′, y′, x″, y″, x‴, y‴.

    Returns
    -------
    tuple of four ndarray views, each ``shape + (2,)``
    """
    B = np.empty(shape + (1, len(basis)))
    for k, b in enumerate(basis):
        B[..., 0, k] = b
    D = (B @ K).reshape(shape + (4, 2))
    return D[..., 0, :], D[..., 1, :], D[..., 2, :], D[..., 3, :]


def _wrap(a):
    """Wrap angles to [−π, π)."""
    return (np.asarray(a) + math.pi) % TWO_PI - math.pi


# --------------------------------------------------------------------------- #
# Base class
# --------------------------------------------------------------------------- #
class Path(abc.ABC):
    """A regular planar curve ``p(θ)`` with native parameter θ.

    A new path subclasses :class:`Path`, calls ``super().__init__`` and
    implements the one abstract hook :meth:`_derivatives` (p, p′, p″, p‴ on the
    native domain); the public :meth:`derivatives` wraps it with the open-path
    extension, so every path extends the same way.  The base class provides
    the generic geometry of §2.3 (:meth:`evaluate`), the unwrapped tangent
    angle, and arc length both ways (a dense Gauss–Legendre table, a local
    Gauss–Legendre correction and a vectorised Newton inverse; ~1e-14
    relative).  Subclasses with closed forms override :meth:`arc_length`,
    :meth:`theta_at`, :attr:`length` and ``_tangent_angle``.

    Parameters
    ----------
    name : str
        Human-readable name (used in logs).
    closed : bool
        True for a periodic curve that can be lapped.
    theta_start, theta_end : float
        Native parameter at the start and end of one traversal (one period for
        a closed path).

    Attributes
    ----------
    name : str
    closed : bool
    theta_start, theta_end : float
    length : float
        Arc length of one traversal [m].
    """

    def __init__(self, name: str, closed: bool, theta_start: float, theta_end: float):
        self.name = str(name)
        self.closed = bool(closed)
        self.theta_start = float(theta_start)
        self.theta_end = float(theta_end)
        if not self.theta_end > self.theta_start:
            raise ValueError("theta_end must be > theta_start")

    # ---- to implement ------------------------------------------------------ #
    @abc.abstractmethod
    def _derivatives(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """p, p′, p″, p‴ at ``theta`` (float ndarray), each of shape ``theta.shape + (2,)``.

        For an open path ``theta`` lies in ``[theta_start, theta_end]``; for a
        closed path it may be any real number (the curve is periodic).
        """

    # ---- public geometry --------------------------------------------------- #
    @property
    def period(self) -> float:
        """``theta_end − theta_start``: the θ span of one traversal (one lap)."""
        return self.theta_end - self.theta_start

    @property
    def length(self) -> float:
        """Arc length of one traversal [m]."""
        return float(self._tables.s[-1])

    def derivatives(self, theta):
        """Position and its first three derivatives with respect to θ.

        Parameters
        ----------
        theta : array_like
            Native parameter, any shape.  Open paths are extended straight
            beyond their ends (see module docstring).

        Returns
        -------
        p, dp, d2p, d3p : ndarray
            Each of shape ``np.shape(theta) + (2,)``, the last axis being
            (x, y): p [m], p′ [m/θ], p″ [m/θ²], p‴ [m/θ³], inertial frame.
        """
        return self._extended(np.asarray(theta, dtype=float))[1:]

    def evaluate(self, theta) -> PathPoint:
        """Position, tangent angle, curvature and its arc-length derivative.

        Parameters
        ----------
        theta : array_like
            Native parameter, any shape.

        Returns
        -------
        PathPoint
            Fields of shape ``np.shape(theta)``.  ψ_F is continuous in θ
            (unwrapped); c_c and dc_c/ds follow §2.3.
        """
        tc, p, d1, d2, d3 = self._extended(np.asarray(theta, dtype=float))
        # With z = x + iy:  conj(z′) z″ = (x′x″ + y′y″) + i (x′y″ − y′x″), likewise for z‴.
        z1 = _complex(d1)
        w2 = z1.conjugate() * _complex(d2)
        w3 = z1.conjugate() * _complex(d3)
        speed = np.abs(z1)                        # ‖p′‖
        n2 = speed * speed
        cross = np.imag(w2)                       # x′y″ − y′x″
        kappa = cross / (n2 * speed)
        dkappa = (np.imag(w3) * n2 - 3.0 * cross * np.real(w2)) / (n2 * n2 * n2)
        psi = self._tangent_angle(tc, d1)
        return PathPoint(p[..., 0], p[..., 1], psi, kappa, dkappa, speed)

    def arc_length(self, theta):
        """Arc length s(θ) [m] from ``theta_start``.

        Closed paths add :attr:`length` per lap (s < 0 for θ < theta_start);
        open paths extend linearly beyond their ends.

        Parameters
        ----------
        theta : array_like
            Native parameter, any shape.

        Returns
        -------
        ndarray
            s, same shape as ``theta``.
        """
        theta = np.asarray(theta, dtype=float)
        ts, period = self.theta_start, self.period
        if self.closed:
            k = np.floor((theta - ts) / period)
            r = np.clip(theta - k * period, ts, self.theta_end)
            return k * self.length + self._arc_within(r)
        tc = np.clip(theta, ts, self.theta_end)
        s = self._arc_within(tc)
        dt = theta - tc
        if np.any(dt != 0.0):
            s = s + dt * np.where(dt > 0.0, self._end_speed(1), self._end_speed(0))
        return s

    def theta_at(self, s):
        """Native parameter at arc length ``s`` [m]: the inverse of :meth:`arc_length`.

        Accurate to ~1e-14 relative (Newton refinement of the tabulated
        inverse).  Handles laps (closed) and the straight extension (open).

        Parameters
        ----------
        s : array_like
            Arc length from the start [m], any shape.

        Returns
        -------
        ndarray
            θ, same shape as ``s``.
        """
        s = np.asarray(s, dtype=float)
        length = self.length
        if self.closed:
            k = np.floor(s / length)
            r = np.clip(s - k * length, 0.0, length)
            return k * self.period + self._theta_within(r)
        sc = np.clip(s, 0.0, length)
        th = self._theta_within(sc)
        ds = s - sc
        if np.any(ds != 0.0):
            th = th + ds / np.where(ds > 0.0, self._end_speed(1), self._end_speed(0))
        return th

    def at_arc_length(self, s) -> PathPoint:
        """:meth:`evaluate` at arc length ``s`` [m] (i.e. at ``theta_at(s)``)."""
        return self.evaluate(self.theta_at(s))

    def sample(self, n: int | None = None, *, ds: float | None = None) -> np.ndarray:
        """Polyline of one traversal, equally spaced in arc length.

        Parameters
        ----------
        n : int, optional
            Number of points (≥ 2), both ends included.  Default 256.
        ds : float, optional
            Maximum spacing [m] instead of ``n``.

        Returns
        -------
        ndarray, shape (N, 2)
            Positions [m]; for a closed path the last point repeats the first.
        """
        if n is not None and ds is not None:
            raise ValueError("give n or ds, not both")
        if ds is not None:
            if not ds > 0:
                raise ValueError(f"ds must be > 0 (got {ds})")
            n = max(2, int(math.ceil(self.length / ds)) + 1)
        n = 256 if n is None else int(n)
        if n < 2:
            raise ValueError(f"n must be >= 2 (got {n})")
        p, *_ = self.derivatives(self.theta_at(np.linspace(0.0, self.length, n)))
        return p

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r}: length {self.length:.6g} m, closed={self.closed}>"

    # ---- generic machinery ------------------------------------------------- #
    def _breakpoints(self) -> np.ndarray:
        """θ values the arc-length table must include (where p‴ may jump)."""
        return np.array([self.theta_start, self.theta_end])

    def _extended(self, theta: np.ndarray):
        """``(tc, p, p′, p″, p‴)`` at ``theta`` with the open-path straight extension.

        ``tc`` is ``theta`` clipped to the native domain (``theta`` itself for
        a closed path): the point whose tangent the extension follows.
        """
        if self.closed:
            return (theta, *self._derivatives(theta))
        tc = np.minimum(np.maximum(theta, self.theta_start), self.theta_end)
        p, d1, d2, d3 = self._derivatives(tc)
        dt = theta - tc
        if dt.any():
            p = p + dt[..., None] * d1
            out = (dt != 0.0)[..., None]
            d2 = np.where(out, 0.0, d2)
            d3 = np.where(out, 0.0, d3)
        return tc, p, d1, d2, d3

    @functools.cached_property
    def _end_speeds(self) -> tuple[float, float]:
        """‖p′‖ at theta_start and theta_end (slopes of the open-path extension of s(θ))."""
        d1 = self._derivatives(np.array([self.theta_start, self.theta_end]))[1]
        sp = np.hypot(d1[:, 0], d1[:, 1])
        return float(sp[0]), float(sp[1])

    def _end_speed(self, end: int) -> float:
        """‖p′‖ at theta_start (end=0) or theta_end (end=1)."""
        return self._end_speeds[end]

    def _tangent_angle(self, tc: np.ndarray, d1: np.ndarray) -> np.ndarray:
        """Unwrapped ψ_F at (clipped) θ: the exact atan2 moved to the tabulated branch.

        The table gives a reference ψ accurate to far better than π; the
        result is ``atan2(y′, x′) + 2πk`` with k the integer bringing it nearest
        the reference.  Closed paths add ``turn`` per lap (the table is stored
        detrended, i.e. periodic, and the trend is added back).
        """
        a = np.arctan2(d1[..., 1], d1[..., 0])
        T = self._tables
        if self.closed:
            u = tc - self.theta_start
            ref = np.interp(np.mod(u, self.period), T.grid_from_start, T.psi_detrended) + T.slope * u
        elif T.in_principal_range:
            return a
        else:
            ref = np.interp(tc, T.grid, T.psi)
        return a + TWO_PI * np.rint((ref - a) * (1.0 / TWO_PI))

    @functools.cached_property
    def _tables(self) -> _Tables:
        """Dense θ grid with cumulative arc length and unwrapped tangent angle.

        The grid is refined (doubling) until the tangent angle changes by at
        most ``_TABLE_MAX_DPSI`` and ln‖p′‖ by at most ``_TABLE_MAX_DLOGSPEED``
        per interval; each interval is integrated with 8-point Gauss–Legendre,
        so the table is exact to rounding for smooth paths.
        """
        breaks = np.unique(np.asarray(self._breakpoints(), dtype=float))
        spans = np.diff(breaks)
        n = _TABLE_MIN_INTERVALS
        while True:
            counts = np.maximum(1, np.ceil(n * spans / spans.sum()).astype(int))
            pieces = [np.linspace(b0, b1, c + 1)[:-1]
                      for b0, b1, c in zip(breaks[:-1], breaks[1:], counts, strict=False)]
            grid = np.concatenate(pieces + [breaks[-1:]])
            d1 = self._derivatives(grid)[1]
            speed = np.hypot(d1[:, 0], d1[:, 1])
            top = float(np.max(speed)) if np.all(np.isfinite(speed)) else np.nan
            if not (np.isfinite(top) and top > 0.0):
                raise ConfigError(f"{self.name}: path derivative is not finite or vanishes everywhere")
            low = speed <= _REGULAR_SPEED_RTOL * top
            if np.any(low):
                raise ConfigError(
                    f"{self.name}: path is not regular (‖p′‖ = 0, a cusp) near θ = {grid[np.argmax(low)]:.6g}"
                )
            a = np.arctan2(d1[:, 1], d1[:, 0])
            dpsi = _wrap(np.diff(a))
            dls = np.diff(np.log(speed))
            if np.max(np.abs(dpsi)) <= _TABLE_MAX_DPSI and np.max(np.abs(dls)) <= _TABLE_MAX_DLOGSPEED:
                break
            if 2 * n > _TABLE_MAX_INTERVALS:
                bad = int(np.argmax(np.abs(dpsi) / _TABLE_MAX_DPSI + np.abs(dls) / _TABLE_MAX_DLOGSPEED))
                raise ConfigError(
                    f"{self.name}: path turns too sharply (near cusp or kink) near θ = {grid[bad]:.6g}"
                )
            n *= 2
        lo, hi = grid[:-1], grid[1:]
        half = 0.5 * (hi - lo)
        nodes = (lo + half)[:, None] + half[:, None] * _GL_X
        dn = self._derivatives(nodes)[1]
        seg = half * (np.hypot(dn[..., 0], dn[..., 1]) @ _GL_W)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        psi = a[0] + np.concatenate([[0.0], np.cumsum(dpsi)])
        turn = TWO_PI * round((psi[-1] - psi[0]) / TWO_PI) if self.closed else 0.0
        slope = turn / self.period
        detrended = psi - slope * (grid - self.theta_start)
        # Between nodes ψ_F moves by < _TABLE_MAX_DPSI, so this margin is safe.
        principal = (not self.closed) and bool(np.max(np.abs(psi)) < math.pi - 2.0 * _TABLE_MAX_DPSI)
        from_start = grid - self.theta_start
        for arr in (grid, s, psi, detrended, from_start):
            arr.setflags(write=False)
        return _Tables(grid, s, psi, turn, slope, detrended, from_start, principal)

    def _arc_within(self, th: np.ndarray) -> np.ndarray:
        """Arc length at θ inside one traversal: table value plus a local Gauss–Legendre integral."""
        T = self._tables
        i = np.clip(np.searchsorted(T.grid, th, side="right") - 1, 0, T.grid.size - 2)
        lo = T.grid[i]
        half = 0.5 * (th - lo)
        nodes = (lo + half)[..., None] + half[..., None] * _GL_X
        d1 = self._derivatives(nodes)[1]
        return T.s[i] + half * (np.hypot(d1[..., 0], d1[..., 1]) @ _GL_W)

    def _theta_within(self, s: np.ndarray) -> np.ndarray:
        """θ at arc length s ∈ [0, length]: table interpolation, then vectorised Newton."""
        T = self._tables
        i = np.clip(np.searchsorted(T.s, s, side="right") - 1, 0, T.grid.size - 2)
        lo, hi = T.grid[i], T.grid[i + 1]
        s0 = T.s[i]
        th = lo + (s - s0) / (T.s[i + 1] - s0) * (hi - lo)
        scale = abs(self.theta_start) + abs(self.theta_end)
        xs = np.append(_GL_X, 1.0)          # last node is θ itself (for ‖p′(θ)‖)
        for _ in range(_NEWTON_MAX_ITER):
            half = 0.5 * (th - lo)
            nodes = (lo + half)[..., None] + half[..., None] * xs
            d1 = self._derivatives(nodes)[1]
            sp = np.hypot(d1[..., 0], d1[..., 1])
            f = s0 + half * (sp[..., :-1] @ _GL_W) - s
            step = f / sp[..., -1]
            th = np.clip(th - step, lo, hi)
            if np.all(np.abs(step) <= _NEWTON_RTOL * scale):
                break
        return th



# --------------------------------------------------------------------------- #
# Input validation helpers
# --------------------------------------------------------------------------- #
def _real(value, key: str, *, gt: float | None = None, ge: float | None = None) -> float:
    """A finite real number, optionally bounded below; ConfigError naming ``key`` otherwise."""
    rng = f" > {gt:g}" if gt is not None else f" >= {ge:g}" if ge is not None else ""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f"must be a finite number{rng} (got {value!r})", key=key)
    v = float(value)
    if not math.isfinite(v) or (gt is not None and not v > gt) or (ge is not None and not v >= ge):
        raise ConfigError(f"must be a finite number{rng} (got {value!r})", key=key)
    return v


def _point(value, key: str) -> np.ndarray:
    """A finite (x, y) pair [m]."""
    try:
        p = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        p = None
    if p is None or p.shape != (2,) or not np.all(np.isfinite(p)):
        raise ConfigError(f"must be a finite (x, y) pair in m (got {value!r})", key=key)
    return p

