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

Built-in paths are available by name through :data:`PATHS`, :func:`make_path`
and :func:`path_from_config`.
"""

from __future__ import annotations

import abc
import csv
import functools
import inspect
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.special import fresnel

from auv_mj.errors import ConfigError
from auv_mj.layout import Layout

__all__ = [
    "PathPoint",
    "Path",
    "Line",
    "Circle",
    "Ellipse",
    "Sinusoid",
    "ClothoidPath",
    "BulbTurn",
    "WaypointSpline",
    "load_waypoints_csv",
    "TWISTED_WAYPOINTS",
    "PATHS",
    "make_path",
    "path_from_config",
]

# --------------------------------------------------------------------------- #
# Constants
# --------------------------------------------------------------------------- #
TWO_PI = 2.0 * math.pi

# Built-in path parameters (SI units).
PAPER_ELLIPSE_A = 80.0          # [m]  semi-axis along x of the paper's "circular" path
PAPER_ELLIPSE_B = 50.0          # [m]  semi-axis along y
CIRCLE_RADIUS = 50.0            # [m]
SINUSOID_AMPLITUDE = 20.0       # [m]
SINUSOID_WAVELENGTH = 200.0     # [m]
SINUSOID_X_LENGTH = 800.0       # [m]  > 630 s × 1 m/s mission
PAPER_LINE_LENGTH = 800.0       # [m]
PAPER_LINE_HEADING = math.atan2(50.0, 80.0)   # [rad] y_d/x_d = 50/80 (≈ 0.5586 rad, 32.0°)
BULB_LEG_LENGTH = 60.0          # [m]  entry leg
BULB_RADIUS = 40.0              # [m]  radius of the lobe's circular arc
BULB_CLOTHOID_LENGTH = 20.0     # [m]  each of the two transition clothoids
BULB_TURN = 1.5 * math.pi       # [rad] total (left) turning, 270°
BULB_RETURN_LENGTH = 60.0       # [m]  return leg

#: Waypoints [m] of the built-in ``"twisted"`` spline: an S-shaped track that
#: starts at the origin heading east (ψ_F ≈ −0.6°), bends left to the north,
#: right to the north-west, then left again, ending heading east (ψ_F ≈ 7°) at
#: (240, 300); length ≈ 527.3 m, max |c_c| ≈ 0.0224 1/m (radius ≥ 44.6 m).
TWISTED_WAYPOINTS = (
    (0.0, 0.0),
    (90.0, 5.0),
    (160.0, 40.0),
    (170.0, 120.0),
    (120.0, 190.0),
    (150.0, 270.0),
    (240.0, 300.0),
)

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


def _ellipse_coefficients(a: float, b: float) -> np.ndarray:
    """Coefficients of x = a sin θ, y = b (1 − cos θ) on the basis (sin θ, cos θ, sin²(θ/2))."""
    #                  x     y      x′   y′    x″   y″    x‴   y‴
    return np.array([[a,   0.0,   0.0, b,   -a,  0.0,  0.0, -b],     # sin θ
                     [0.0, 0.0,   a,   0.0, 0.0, b,   -a,   0.0],    # cos θ
                     [0.0, 2 * b, 0.0, 0.0, 0.0, 0.0,  0.0, 0.0]])   # sin²(θ/2) (1 − cos θ = 2 sin²(θ/2))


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
    def _derivatives(self, theta: np.ndarray):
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
        cross = w2.imag                           # x′y″ − y′x″
        kappa = cross / (n2 * speed)
        dkappa = (w3.imag * n2 - 3.0 * cross * w2.real) / (n2 * n2 * n2)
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


# --------------------------------------------------------------------------- #
# Analytic paths
# --------------------------------------------------------------------------- #
class Line(Path):
    """Straight segment ``p(θ) = start + θ (cos h, sin h)``, θ = s ∈ [0, length] [m].

    Parameters
    ----------
    start : (float, float)
        Start point [m], inertial frame.
    heading : float
        Direction h [rad], counter-clockwise from +x.  ψ_F = h everywhere.
    length : float
        Length [m], > 0.  Beyond the ends the line simply continues.
    name : str
    """

    def __init__(self, start=(0.0, 0.0), heading: float = 0.0, length: float = 100.0, *, name: str = "line"):
        self.start = _point(start, "start")
        self.heading = _real(heading, "heading")
        L = _real(length, "length", gt=0.0)
        (x0, y0), ux, uy = self.start, math.cos(self.heading), math.sin(self.heading)
        #                    x   y   x′  y′  x″ … y‴
        self._K = np.array([[x0, y0, ux, uy, 0, 0, 0, 0],      # 1
                            [ux, uy, 0, 0, 0, 0, 0, 0]],       # θ
                           dtype=float)
        super().__init__(name, False, 0.0, L)

    @property
    def length(self) -> float:
        return self.theta_end

    def _derivatives(self, theta):
        return _combine(theta.shape, (1.0, theta), self._K)

    def _extended(self, theta):  # the formula is its own straight extension
        return (theta, *self._derivatives(theta))

    def _tangent_angle(self, tc, d1):
        return np.full(np.shape(tc), self.heading)

    def arc_length(self, theta):
        return np.asarray(theta, dtype=float) + 0.0

    def theta_at(self, s):
        return np.asarray(s, dtype=float) + 0.0


class Circle(Path):
    """Counter-clockwise circle ``x = R sin θ, y = R (1 − cos θ)``, θ ∈ [0, 2π) [rad].

    Starts at the origin heading +x; centre (0, R).  ψ_F = θ, c_c = 1/R,
    s = Rθ.  Closed.

    Parameters
    ----------
    radius : float
        R [m], > 0.
    name : str
    """

    def __init__(self, radius: float = CIRCLE_RADIUS, *, name: str = "circle"):
        self.radius = _real(radius, "radius", gt=0.0)
        self._K = _ellipse_coefficients(self.radius, self.radius)
        super().__init__(name, True, 0.0, TWO_PI)

    @property
    def length(self) -> float:
        return TWO_PI * self.radius

    def _derivatives(self, theta):
        h = np.sin(0.5 * theta)
        return _combine(theta.shape, (np.sin(theta), np.cos(theta), h * h), self._K)

    def _tangent_angle(self, tc, d1):
        return tc + 0.0

    def arc_length(self, theta):
        return self.radius * np.asarray(theta, dtype=float)

    def theta_at(self, s):
        return np.asarray(s, dtype=float) / self.radius


class Ellipse(Path):
    """Ellipse ``x = a sin θ, y = b (1 − cos θ)``, θ ∈ [0, 2π) [rad], closed, CCW.

    The paper's "circular" reference, typo-corrected (docs/model.md
    §3.8 item 19): it starts at the origin heading +x, centre (0, b).
    Curvature ``c_c = ab / (a² cos²θ + b² sin²θ)^{3/2}``; for a = 80, b = 50
    m it spans [0.0078, 0.032] 1/m (minimum radius 31.25 m).  Arc length is
    tabulated (it is an incomplete elliptic integral of the second kind).

    Parameters
    ----------
    a, b : float
        Semi-axes along x and y [m], > 0.
    name : str
    """

    def __init__(self, a: float = PAPER_ELLIPSE_A, b: float = PAPER_ELLIPSE_B, *, name: str = "ellipse"):
        self.a = _real(a, "a", gt=0.0)
        self.b = _real(b, "b", gt=0.0)
        self._K = _ellipse_coefficients(self.a, self.b)
        super().__init__(name, True, 0.0, TWO_PI)
        self._tables  # noqa: B018  (build now: no first-call latency inside a control loop)

    def _derivatives(self, theta):
        h = np.sin(0.5 * theta)
        return _combine(theta.shape, (np.sin(theta), np.cos(theta), h * h), self._K)

    def _tangent_angle(self, tc, d1):
        # p′ = (a cos θ, b sin θ) lies in θ's quadrant, so |ψ_F − θ| < π/2: θ picks the branch.
        a = np.arctan2(d1[..., 1], d1[..., 0])
        return a + TWO_PI * np.rint((tc - a) * (1.0 / TWO_PI))


class Sinusoid(Path):
    """Sinusoid ``x = θ, y = A sin(2πθ/λ)``, θ = x ∈ [0, x_length] [m], open.

    The "nonlinear" path of docs/model.md §3.8 item 20.  Starts at the origin
    with ψ_F = atan(Aω), ω = 2π/λ; curvature
    ``c_c = −Aω² sin(ωθ) / (1 + A²ω² cos²(ωθ))^{3/2}``, max |c_c| = Aω² at
    the crests.  Arc length is tabulated.

    Parameters
    ----------
    amplitude : float
        A [m], ≥ 0 (0 gives a straight line).
    wavelength : float
        λ [m], > 0.
    x_length : float
        Extent along x [m], > 0.
    name : str
    """

    def __init__(
        self,
        amplitude: float = SINUSOID_AMPLITUDE,
        wavelength: float = SINUSOID_WAVELENGTH,
        x_length: float = SINUSOID_X_LENGTH,
        *,
        name: str = "sinusoid",
    ):
        self.amplitude = _real(amplitude, "amplitude", ge=0.0)
        self.wavelength = _real(wavelength, "wavelength", gt=0.0)
        self.x_length = _real(x_length, "x_length", gt=0.0)
        A = self.amplitude
        w = self._omega = TWO_PI / self.wavelength
        #                  x    y    x′   y′     x″   y″          x‴   y‴
        self._K = np.array([[0.0, 0.0, 1.0, 0.0,   0.0, 0.0,        0.0, 0.0],            # 1
                            [1.0, 0.0, 0.0, 0.0,   0.0, 0.0,        0.0, 0.0],            # θ
                            [0.0, A,   0.0, 0.0,   0.0, -A * w * w, 0.0, 0.0],            # sin ωθ
                            [0.0, 0.0, 0.0, A * w, 0.0, 0.0,        0.0, -A * w**3]])     # cos ωθ
        super().__init__(name, False, 0.0, self.x_length)
        self._tables  # noqa: B018  (build now)

    def _derivatives(self, theta):
        wt = self._omega * theta
        return _combine(theta.shape, (1.0, theta, np.sin(wt), np.cos(wt)), self._K)


# --------------------------------------------------------------------------- #
# Intrinsic paths (θ = s): piecewise-linear curvature
# --------------------------------------------------------------------------- #
# The per-piece parameter table of a ClothoidPath (one gather per call), one row per piece: start
# arc length, start curvature, half and full curvature rate, start heading; anchor point (the start,
# or an arc's centre), line flag and unit tangent, arc radius; clothoid flag and its Fresnel scale a,
# t0, sign of the curvature rate, C(t0), S(t0) and the rotation to the inflection point. Fields a
# piece kind does not use stay 0 (the clothoid terms are masked by the flag).
_PIECE = Layout("clothoid_piece", ("s0", "k0", "half_kk", "kk", "psi0", "anchor_x", "anchor_y", "line",
                                   "tangent_x", "tangent_y", "radius", "fresnel", "fresnel_a", "fresnel_t0",
                                   "fresnel_sign", "fresnel_c0", "fresnel_s0", "fresnel_cos", "fresnel_sin"))


class ClothoidPath(Path):
    """Intrinsic curve with continuous, piecewise-linear curvature; θ = s [m].

    The curvature is linear in s between knots: ``κ(s)`` goes from
    ``kappas[j]`` to ``kappas[j+1]`` over ``lengths[j]``.  Each piece is a line
    (κ ≡ 0), a circular arc (κ constant) or a clothoid (κ linear in s), with
    positions in closed form: lines and arcs elementarily, clothoids by scaled
    and rotated Fresnel integrals (``scipy.special.fresnel``); there is no
    numerical integration.  ``ψ_F(s) = heading + ∫κ ds`` is piecewise
    quadratic and exact.  dc_c/ds is piecewise constant and **jumps at the
    knots**.  Speed is 1; ``arc_length`` and ``theta_at`` are the identity.
    Open (extended straight along the end tangents) or, with ``closed=True``,
    a closed loop lapped with period :attr:`length` (ψ_F gains the net turning
    per lap).  :meth:`evaluate` uses the closed forms (it agrees with the
    generic formulas of :meth:`Path.evaluate` to rounding).

    A zero-length piece is allowed and represents a curvature jump.

    Parameters
    ----------
    lengths : sequence of float
        Piece lengths [m], ≥ 0, total > 0.
    kappas : sequence of float
        Curvature at the ``len(lengths) + 1`` knots [1/m].
    start : (float, float)
        Start point [m].
    heading : float
        Initial tangent angle [rad].
    closed : bool
        The curve is a loop: its end must meet its start (to 1e-9 of the
        length) with the same tangent (net turning a multiple of 2π).
    name : str

    Attributes
    ----------
    knots : ndarray
        Arc length at the piece joints, including 0 and :attr:`length` [m]
        (zero-length pieces removed).

    Notes
    -----
    A clothoid piece ``κ = κ₀ + k σ`` has ``ψ = φ + (k/2)(σ + κ₀/k)²``, so with
    ``a = sqrt(π/|k|)`` and ``t = (σ + κ₀/k)/a`` its displacement is
    ``a R(φ) [C(t) − C(t₀), sgn(k) (S(t) − S(t₀))]``, with C, S the Fresnel
    integrals and R(φ) the rotation by φ (the heading at the inflection
    point).  This is accurate to ~1e-13 m when the inflection point is within
    a few ``a`` of the piece, as for transition clothoids; an arc's position
    is ``centre − (1/κ) n(ψ)``, accurate to ~1e-16/|κ| m.
    """

    PIECE = _PIECE
    _S0, _K0, _HK, _KK, _PSI0 = (_PIECE.col(f) for f in ("s0", "k0", "half_kk", "kk", "psi0"))
    _AX, _AY, _B, _UX, _UY, _RR = (_PIECE.col(f) for f in ("anchor_x", "anchor_y", "line", "tangent_x",
                                                           "tangent_y", "radius"))
    _F, _FA, _FT0, _FSG, _FC0, _FS0, _FCP, _FSP = (_PIECE.col(f) for f in (
        "fresnel", "fresnel_a", "fresnel_t0", "fresnel_sign", "fresnel_c0", "fresnel_s0", "fresnel_cos", "fresnel_sin"))

    def __init__(self, lengths, kappas, start=(0.0, 0.0), heading: float = 0.0, *, closed: bool = False,
                 name: str = "clothoid"):
        lengths = [_real(v, f"lengths[{j}]", ge=0.0) for j, v in enumerate(lengths)]
        kappas = [_real(v, f"kappas[{j}]") for j, v in enumerate(kappas)]
        if len(kappas) != len(lengths) + 1:
            raise ConfigError(f"need len(lengths) + 1 = {len(lengths) + 1} knot curvatures (got {len(kappas)})",
                              key="kappas")
        if not sum(lengths) > 0.0:
            raise ConfigError(f"total length must be > 0 (got {sum(lengths)!r})", key="lengths")
        self.start = _point(start, "start")
        self.heading = _real(heading, "heading")
        pieces = [(lengths[j], kappas[j], kappas[j + 1]) for j in range(len(lengths)) if lengths[j] > 0.0]
        rows = np.zeros((len(pieces), self.PIECE.size))
        s0, p0, psi0 = 0.0, self.start.copy(), self.heading
        for j, (L, ka, kb) in enumerate(pieces):
            rows[j] = self._piece_row(s0, p0, psi0, ka, (kb - ka) / L)
            p0 = self._positions(rows[j : j + 1], np.array([L]))[0]
            psi0 = psi0 + L * (ka + 0.5 * (kb - ka))
            s0 += L
        rows.setflags(write=False)
        self._rows = rows
        self._s_inner = np.ascontiguousarray(rows[1:, self._S0])   # searchsorted here gives the piece index
        self.knots = np.append(rows[:, self._S0], s0)
        self.knots.setflags(write=False)
        self._turn = psi0 - self.heading                            # net turning of one traversal [rad]
        if closed:
            gap = float(np.hypot(*(p0 - self.start)))
            laps = round(self._turn / TWO_PI)
            if gap > 1e-9 * max(s0, 1.0) or abs(self._turn - TWO_PI * laps) > 1e-9:
                raise ConfigError(f"a closed curve must end where it starts with the same tangent "
                                  f"(gap {gap:.3g} m, net turning {self._turn:.6g} rad)", key="closed")
            self._turn = TWO_PI * laps
        super().__init__(name, bool(closed), 0.0, s0)

    @classmethod
    def _piece_row(cls, s0, p0, psi0, k0, kk) -> np.ndarray:
        """Parameter-table row of a piece starting at arc length s0, point p0, heading psi0."""
        r = np.zeros(cls.PIECE.size)
        c0, sn0 = math.cos(psi0), math.sin(psi0)
        r[[cls._S0, cls._K0, cls._HK, cls._KK, cls._PSI0]] = s0, k0, 0.5 * kk, kk, psi0
        r[[cls._AX, cls._AY, cls._UX, cls._UY]] = p0[0], p0[1], c0, sn0
        if kk != 0.0:                                            # clothoid
            a = math.sqrt(math.pi / abs(kk))
            t0 = (k0 / kk) / a
            S0, C0 = fresnel(t0)
            phi = psi0 - 0.5 * k0 * k0 / kk                      # heading at the inflection point
            r[[cls._F, cls._FA, cls._FT0, cls._FSG, cls._FC0, cls._FS0, cls._FCP, cls._FSP]] = (
                1.0, a, t0, math.copysign(1.0, kk), C0, S0, math.cos(phi), math.sin(phi))
        elif k0 != 0.0:                                          # arc: anchor at the centre
            R = 1.0 / k0
            r[[cls._AX, cls._AY, cls._RR]] = p0[0] - R * sn0, p0[1] + R * c0, R
        else:                                                    # line
            r[cls._B] = 1.0
        return r

    @classmethod
    def _positions(cls, r, sig, psi=None):
        """Positions ``(..., 2)`` [m] from table rows ``r`` at offsets ``sig`` into the pieces."""
        if psi is None:
            psi = r[..., cls._PSI0] + sig * (r[..., cls._K0] + r[..., cls._HK] * sig)
        bs, rr = r[..., cls._B] * sig, r[..., cls._RR]
        px = r[..., cls._AX] + bs * r[..., cls._UX] + rr * np.sin(psi)
        py = r[..., cls._AY] + bs * r[..., cls._UY] - rr * np.cos(psi)
        f = r[..., cls._F]
        if f.any():
            a = np.where(f > 0.0, r[..., cls._FA], 1.0)          # a = 0 off clothoids: masked by f
            S, C = fresnel(r[..., cls._FT0] + sig / a)
            dC = C - r[..., cls._FC0]
            dS = r[..., cls._FSG] * (S - r[..., cls._FS0])
            fa, cp, sp = f * a, r[..., cls._FCP], r[..., cls._FSP]
            px = px + fa * (cp * dC - sp * dS)
            py = py + fa * (sp * dC + cp * dS)
        return np.stack([px, py], axis=-1)

    def _state(self, s):
        """Table rows, offset into the piece, ψ, κ and dκ/ds at arc length ``s`` (inside the path)."""
        r = self._rows[np.searchsorted(self._s_inner, s, side="right")]
        sig = s - r[..., self._S0]
        k0, kk = r[..., self._K0], r[..., self._KK]
        psi = r[..., self._PSI0] + sig * (k0 + r[..., self._HK] * sig)
        return r, sig, psi, k0 + kk * sig, kk

    @property
    def length(self) -> float:
        return self.theta_end

    def _laps(self, theta):
        """(laps, θ within the first lap) of a closed curve; (0, θ) for an open one."""
        if not self.closed:
            return 0.0, theta
        k = np.floor(theta / self.theta_end)
        return k, np.clip(theta - k * self.theta_end, 0.0, self.theta_end)

    def _derivatives(self, theta):
        theta = self._laps(theta)[1]
        r, sig, psi, kappa, kk = self._state(theta)
        c, s = np.cos(psi), np.sin(psi)
        pos = self._positions(r, sig, psi)
        k2 = kappa * kappa
        out = np.empty((4,) + theta.shape + (2,))
        out[0] = pos
        out[1, ..., 0], out[1, ..., 1] = c, s                       # t = (cos ψ, sin ψ)
        out[2, ..., 0], out[2, ..., 1] = -kappa * s, kappa * c      # κ n
        out[3, ..., 0], out[3, ..., 1] = -kk * s - k2 * c, kk * c - k2 * s   # κ′ n − κ² t
        return out[0], out[1], out[2], out[3]

    def evaluate(self, theta) -> PathPoint:
        """Closed-form :meth:`Path.evaluate` (θ = s): ψ_F, c_c and dc_c/ds from the curvature profile."""
        theta = np.asarray(theta, dtype=float)
        if self.closed:
            laps, tc = self._laps(theta)
            r, sig, psi, kappa, kk = self._state(tc)
            pos = self._positions(r, sig, psi)
            return PathPoint(pos[..., 0], pos[..., 1], psi + laps * self._turn, kappa, kk, np.ones_like(theta))
        tc = np.minimum(np.maximum(theta, 0.0), self.theta_end)
        r, sig, psi, kappa, kk = self._state(tc)
        pos = self._positions(r, sig, psi)
        x, y = pos[..., 0], pos[..., 1]
        dt = theta - tc
        if dt.any():                                             # straight extension
            x, y = x + dt * np.cos(psi), y + dt * np.sin(psi)
            out = dt != 0.0
            kappa, kk = np.where(out, 0.0, kappa), np.where(out, 0.0, kk)
        return PathPoint(x, y, psi, kappa, kk, np.ones_like(theta))

    def _tangent_angle(self, tc, d1):
        laps, tc = self._laps(tc)
        return self._state(tc)[2] + laps * self._turn

    def arc_length(self, theta):
        return np.asarray(theta, dtype=float) + 0.0

    def theta_at(self, s):
        return np.asarray(s, dtype=float) + 0.0

    def _end_speed(self, end):
        return 1.0


class BulbTurn(ClothoidPath):
    """Bulb turn: straight leg, a left lobe of ``turn`` radians, return leg.

    An intrinsic curve (θ = s [m]) with continuous curvature, from the start
    ``start`` heading ``heading``:

    1. line, ``leg_length`` (κ = 0);
    2. clothoid, ``clothoid_length``: κ ramps 0 → 1/R (turns L_c/(2R));
    3. circular arc of radius R: κ = 1/R, length R·turn − L_c;
    4. clothoid, ``clothoid_length``: κ ramps 1/R → 0;
    5. line, ``return_length``.

    With the defaults (60 m legs, R = 40 m, 20 m clothoids, 270° turn) the
    path starts at the origin heading +x, loops up and back counter-clockwise
    and leaves heading −y, its return leg crossing the entry leg at a right
    angle at (29.56, 0), 30.44 m into the return leg; the lobe reaches
    x ≈ 110.0 m and y ≈ 80.4 m; length 328.50 m, max c_c = 1/40 1/m.  dc_c/ds is
    ±1/(R L_c) on the clothoids and 0 elsewhere; it jumps at the joints
    (:attr:`knots`).

    Parameters
    ----------
    leg_length : float
        Entry leg [m], ≥ 0.
    radius : float
        Arc radius R [m], > 0.
    clothoid_length : float
        Length of each clothoid L_c [m], ≥ 0 (0 gives a C¹ line–arc–line path
        with curvature jumps).
    turn : float
        Total left turning [rad], ≥ L_c/R.
    return_length : float
        Return leg [m], ≥ 0.
    start, heading, name
        As for :class:`ClothoidPath`.
    """

    def __init__(
        self,
        leg_length: float = BULB_LEG_LENGTH,
        radius: float = BULB_RADIUS,
        clothoid_length: float = BULB_CLOTHOID_LENGTH,
        turn: float = BULB_TURN,
        return_length: float = BULB_RETURN_LENGTH,
        start=(0.0, 0.0),
        heading: float = 0.0,
        *,
        name: str = "bulb-turn",
    ):
        self.leg_length = _real(leg_length, "leg_length", ge=0.0)
        self.radius = _real(radius, "radius", gt=0.0)
        self.clothoid_length = _real(clothoid_length, "clothoid_length", ge=0.0)
        self.return_length = _real(return_length, "return_length", ge=0.0)
        self.turn = _real(turn, "turn", gt=0.0)
        min_turn = self.clothoid_length / self.radius
        if self.turn < min_turn:
            raise ConfigError(
                f"must be >= clothoid_length/radius = {min_turn:.6g} rad (got {self.turn!r})", key="turn"
            )
        R, Lc = self.radius, self.clothoid_length
        arc = R * self.turn - Lc
        super().__init__(
            [self.leg_length, Lc, arc, Lc, self.return_length],
            [0.0, 0.0, 1.0 / R, 1.0 / R, 0.0, 0.0],
            start,
            heading,
            name=name,
        )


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


# --------------------------------------------------------------------------- #
# Built-in paths and configuration
# --------------------------------------------------------------------------- #
def _paper_ellipse() -> Path:
    """The paper's "circular" path, typo-corrected: Ellipse a = 80 m, b = 50 m."""
    return Ellipse(PAPER_ELLIPSE_A, PAPER_ELLIPSE_B, name="paper-ellipse")


def _circle(*, radius: float = CIRCLE_RADIUS) -> Path:
    """Circle through the origin, heading +x, CCW; default R = 50 m."""
    return Circle(radius, name="circle")


def _sinusoid(
    *, amplitude: float = SINUSOID_AMPLITUDE, wavelength: float = SINUSOID_WAVELENGTH,
    x_length: float = SINUSOID_X_LENGTH,
) -> Path:
    """Sinusoid y = A sin(2πx/λ); defaults A = 20 m, λ = 200 m, 800 m along x."""
    return Sinusoid(amplitude, wavelength, x_length, name="sinusoid")


def _bulb_turn(
    *, leg_length: float = BULB_LEG_LENGTH, radius: float = BULB_RADIUS,
    clothoid_length: float = BULB_CLOTHOID_LENGTH, turn: float = BULB_TURN,
    return_length: float = BULB_RETURN_LENGTH,
) -> Path:
    """Bulb turn (line, clothoid, 270° arc, clothoid, line); see :class:`BulbTurn`."""
    return BulbTurn(leg_length, radius, clothoid_length, turn, return_length, name="bulb-turn")


def _twisted() -> Path:
    """Natural cubic spline through :data:`TWISTED_WAYPOINTS` (the paper's HIL path is unspecified)."""
    return WaypointSpline(TWISTED_WAYPOINTS, name="twisted")


def _paper_line(*, length: float = PAPER_LINE_LENGTH) -> Path:
    """The paper's *literal* reference x_d = 80 sin(0.01t), y_d = 50 sin(0.01t).

    Both coordinates share sin(0.01t), so y_d = (5/8) x_d: the "circular"
    reference of the paper (docs/model.md §3.8 item 19) literally
    traces a straight segment through the origin at heading atan2(50, 80) ≈
    32.0°, back and forth.  Modelled as a :class:`Line` from the origin at
    that heading, 800 m long by default, traversed once.
    """
    return Line((0.0, 0.0), PAPER_LINE_HEADING, length, name="paper-line")


def _line(*, heading: float, length: float, start=(0.0, 0.0)) -> Path:
    """Straight line (heading [rad] and length [m] required; start defaults to the origin)."""
    return Line(start, heading, length, name="line")


def _ellipse(*, a: float, b: float) -> Path:
    """Ellipse x = a sin θ, y = b (1 − cos θ) (semi-axes a, b [m] required)."""
    return Ellipse(a, b, name="ellipse")


SPLINE_TOLERANCE = 1.0   # [m] a spline through waypoints farther than this from their legs is warned about
SHAPES = ("legs", "spline")


def _waypoints(*, points, closed: bool = False, shape: str = "legs", turn_radius: float | None = None,
               clothoid_length: float | None = None, spline_tolerance: float = SPLINE_TOLERANCE) -> Path:
    """A path through ``points`` (required, (N, 2) [m]); ``closed`` for a loop.

    ``shape = "legs"`` (default): straight legs joined by clothoid–arc–clothoid turns of radius
    ``turn_radius`` [m] (default 10 m) and clothoid length ``clothoid_length`` [m] (default R/2;
    0 for circular arcs), see :class:`auv_mj.guidance.legs.WaypointLegs`. ``shape = "spline"``: the
    C² cubic spline through the points (:class:`WaypointSpline`), with a warning
    (`auv_mj.errors.ConfigWarning`) when it strays more than ``spline_tolerance`` [m] from the legs.
    """
    from auv_mj.guidance import legs

    if shape not in SHAPES:
        raise ConfigError(f"must be one of {', '.join(SHAPES)} (got {shape!r})", key="shape")
    tol = _real(spline_tolerance, "spline_tolerance", gt=0.0)
    if shape == "legs":
        R = legs.DEFAULT_TURN_RADIUS if turn_radius is None else turn_radius
        return legs.WaypointLegs(points, R, clothoid_length, closed, name="waypoints")
    for key, value in (("turn_radius", turn_radius), ("clothoid_length", clothoid_length)):
        if value is not None:
            raise ConfigError('applies to shape = "legs" only (the spline has no turns to size)', key=key)
    spline = WaypointSpline(points, closed, name="waypoints")
    gap = legs.distance_from_legs(spline, closed)
    if gap > tol:
        import warnings

        from auv_mj.errors import ConfigWarning

        warnings.warn(f'path: the spline through the waypoints strays up to {gap:.3g} m from the legs between '
                      f'them (tolerance spline_tolerance = {tol:g} m); shape = "legs" keeps the legs straight',
                      ConfigWarning, stacklevel=2)
    return spline


def _lawnmower(*, length: float = 100.0, width: float = 60.0, spacing: float = 20.0, orientation: float = 0.0,
               start=(0.0, 0.0), first_turn: str = "left", turn_radius: float = 7.5,
               clothoid_length: float | None = None) -> Path:
    """Lawnmower survey (:func:`auv_mj.guidance.legs.lawnmower_waypoints`) flown as legs and turns.

    Defaults: 100 m lines along +x, 20 m apart over 60 m (4 lines), turning left first, R = 7.5 m.
    """
    from auv_mj.guidance import legs

    pts = legs.lawnmower_waypoints(length, width, spacing, orientation, start, first_turn)
    return legs.WaypointLegs(pts, turn_radius, clothoid_length, False, name="lawnmower")


def _racetrack(*, length: float = 150.0, width: float = 40.0, orientation: float = 0.0, start=(0.0, 0.0),
               direction: str = "left", turn_radius: float = 15.0, clothoid_length: float | None = None) -> Path:
    """Closed racetrack (:func:`auv_mj.guidance.legs.racetrack_waypoints`) flown as legs and turns.

    Defaults: 150 m straights 40 m apart, counter-clockwise, R = 15 m, starting mid-straight at the
    origin heading +x.
    """
    from auv_mj.guidance import legs

    pts = legs.racetrack_waypoints(length, width, orientation, start, direction)
    return legs.WaypointLegs(pts, turn_radius, clothoid_length, True, name="racetrack")


#: Built-in path factories by name; each takes keyword parameters only.
PATHS: dict[str, Callable[..., Path]] = {
    "paper-ellipse": _paper_ellipse,
    "circle": _circle,
    "sinusoid": _sinusoid,
    "bulb-turn": _bulb_turn,
    "twisted": _twisted,
    "paper-line": _paper_line,
    "line": _line,
    "ellipse": _ellipse,
    "waypoints": _waypoints,
    "lawnmower": _lawnmower,
    "racetrack": _racetrack,
}


def _signature(factory):
    params = inspect.signature(factory).parameters.values()
    allowed = [p.name for p in params]
    required = [p.name for p in params if p.default is inspect.Parameter.empty]
    return allowed, required


def make_path(name: str, **params) -> Path:
    """Build a built-in path by name.

    Parameters
    ----------
    name : str
        One of :data:`PATHS`: ``paper-ellipse``, ``circle`` (radius),
        ``sinusoid`` (amplitude, wavelength, x_length), ``bulb-turn``
        (leg_length, radius, clothoid_length, turn, return_length),
        ``twisted``, ``paper-line`` (length), ``line`` (heading, length
        required; start), ``ellipse`` (a, b required), ``waypoints`` (points
        required; closed).
    **params
        Parameters of that path, SI units.

    Returns
    -------
    Path

    Raises
    ------
    ConfigError
        Unknown name, unknown or missing parameter, or a value out of range
        (the message names the parameter and the allowed range).
    """
    factory = PATHS.get(name) if isinstance(name, str) else None
    if factory is None:
        raise ConfigError(f"unknown path {name!r} (choose from: {', '.join(PATHS)})", key="type")
    allowed, required = _signature(factory)
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ConfigError(
            f"unknown parameter {unknown[0]!r} for path {name!r} (allowed: {', '.join(allowed) or 'none'})"
        )
    missing = [p for p in required if p not in params]
    if missing:
        raise ConfigError(f"path {name!r} requires parameter {missing[0]!r}")
    return factory(**params)


def path_from_config(config: Mapping, base_dir=None, *, source: str | None = None) -> Path:
    """Build a path from a configuration mapping.

    Examples: ``{"type": "circle", "radius": 30}``,
    ``{"type": "waypoints", "points": [[0, 0], [10, 0], [20, 5]]}``,
    ``{"type": "waypoints", "csv": "track.csv", "closed": False}``.

    Parameters
    ----------
    config : Mapping
        ``type`` (a :data:`PATHS` name) plus that path's parameters; for
        ``waypoints``, either ``points`` or ``csv`` (a file path).
    base_dir : str or os.PathLike, optional
        Directory against which a relative ``csv`` path is resolved (e.g. the
        directory of the configuration file); default: the working directory.
    source : str, optional
        Name of the file the mapping came from, prefixed to error messages.

    Returns
    -------
    Path

    Raises
    ------
    ConfigError
        Missing or unknown ``type``, unknown keys, bad values, or a bad CSV.
    """
    if not isinstance(config, Mapping):
        raise ConfigError(f"path config must be a mapping with a 'type' key (got {type(config).__name__})",
                          source=source)
    params = dict(config)
    if "type" not in params:
        raise ConfigError(f"missing key 'type' (choose from: {', '.join(PATHS)})", source=source)
    name = params.pop("type")
    try:
        if name == "waypoints" and "csv" in params:
            if "points" in params:
                raise ConfigError("give either 'points' or 'csv', not both", key="csv")
            csv_path = params.pop("csv")
            if not isinstance(csv_path, (str, os.PathLike)):
                raise ConfigError(f"must be a file path (got {csv_path!r})", key="csv")
            csv_path = os.fspath(csv_path)
            if base_dir is not None and not os.path.isabs(csv_path):
                csv_path = os.path.join(os.fspath(base_dir), csv_path)
            params["points"] = load_waypoints_csv(csv_path)
            try:
                return make_path(name, **params)
            except ConfigError as exc:
                if exc.source is None and exc.key in (None, "points", "waypoints"):   # the file's data is wrong
                    raise ConfigError(exc.reason, source=csv_path, key=exc.key) from None
                raise
        return make_path(name, **params)
    except ConfigError as exc:
        if source is not None and exc.source is None:
            raise ConfigError(exc.reason, source=source, key=exc.key) from None
        raise
