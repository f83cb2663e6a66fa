"""Survey paths: straight legs between waypoints joined by feasible turns; lawnmower and racetrack.

A :class:`WaypointLegs` path keeps every leg of a waypoint list straight and replaces each corner
by a turn of radius R. The turn is **clothoid – circular arc – clothoid** (curvature ramps
linearly 0 → ±1/R over the clothoid length L_c, stays at ±1/R on the arc, and ramps back), so the
curvature is continuous along the whole path. Why clothoids by default: a line–arc join has a
curvature step, i.e. a step of the reference yaw rate r_d = c_c ṡ that every heading controller
sees as an impulse in ṙ_d, and the guidance's arc-length table (`path_table`) interpolates the
curvature with Hermite cubics that are exact only where c_c is continuous. ``clothoid_length = 0``
gives plain circular arcs (C¹, the classic Dubins-style corner) for users who want them.

Turn geometry (docs/model.md §2.3; the highway "spiral–curve–spiral", e.g. AASHTO's Green Book).
For a corner of deflection φ = π − θ (θ the interior angle between the legs), arc radius R and
clothoid length ``L = min(L_c, R|φ|)`` (short turns shorten their clothoids so that the arc's own
turning ``|φ| − L/R`` stays ≥ 0), a clothoid from its tangent point reaches, in the frame of the
incoming leg,

    X_s = a C(L/a),  Y_s = a S(L/a),   a = sqrt(π R L)   (C, S the Fresnel integrals)

with heading τ = L/(2R). The arc is a circle of radius R whose centre lies on the corner's
bisector; shifted out by ``p = Y_s − R(1 − cos τ)`` and back along the leg by ``k = X_s − R sin τ``,
so

    tangent length      T = (R + p) tan(|φ|/2) + k           (corner to where the turn starts)
    corner distance     E = (R + p) / cos(|φ|/2) − R = (R + p) / sin(θ/2) − R

E is the closest approach of the turn to the corner (at the arc's midpoint, on the bisector); for
circular turns (L = 0, p = k = 0) it is R (1/sin(θ/2) − 1) and T = R tan(|φ|/2). A radius fits
between two corners when their tangent lengths together do not exceed the leg between them
(for an open path the first and last legs have no turn at their outer end).

The path is an intrinsic curve (θ = s, unit speed): a :class:`~auv_mj.guidance.clothoid_paths.ClothoidPath`
with closed-form positions, heading, curvature and dc_c/ds. An open path starts at the first
waypoint heading along the first leg and ends at the last waypoint; a closed one (``closed = true``,
the last leg returning to the first waypoint) starts where the turn at the first waypoint ends
(at the first waypoint itself when that waypoint lies on a straight, as in the racetrack).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import fresnel

from auv_mj.errors import ConfigError
from auv_mj.guidance.clothoid_paths import ClothoidPath
from auv_mj.guidance.path_base import _real
from auv_mj.guidance.waypoint_paths import waypoint_array

__all__ = ["WaypointLegs", "TurnGeometry", "turn_geometry", "lawnmower_waypoints", "racetrack_waypoints",
           "DEFAULT_TURN_RADIUS", "LEG_COLUMNS", "validate_leg_points", "distance_from_legs"]

DEFAULT_TURN_RADIUS = 10.0   # [m] a waypoint list's turn radius when the file gives none
_FIT_RTOL = 1e-9             # relative slack of the "turn fits on the leg" test (rounding)
_STRAIGHT = 1e-12            # |deflection| below this [rad] is no turn at all

#: columns of `WaypointLegs.legs`, one row per leg (the straight part of the leg on the path)
LEG_COLUMNS = ("s_start", "s_end", "x0", "y0", "x1", "y1", "heading", "turn_in", "turn_out")
#: ``turn_in``: deflection of the turn before the leg [rad] (0 if none, > 0 left); ``turn_out``: after it


@dataclass(frozen=True)
class TurnGeometry:
    """One corner's turn (see the module docstring; lengths in m, angles in rad).

    Attributes
    ----------
    deflection : float
        φ, signed (> 0 a left turn), |φ| < π.
    radius : float
        R of the arc.
    clothoid : float
        Length of each of the two clothoids actually used, min(L_c, R|φ|).
    arc : float
        Length of the circular arc, R|φ| − clothoid.
    tangent : float
        T, from the corner back along each leg to where the turn starts or ends.
    corner_distance : float
        E, the turn's closest distance to the corner.
    """

    deflection: float
    radius: float
    clothoid: float
    arc: float
    tangent: float
    corner_distance: float

    @property
    def length(self) -> float:
        """Arc length of the turn [m]."""
        return 2.0 * self.clothoid + self.arc


def turn_geometry(deflection: float, radius: float, clothoid_length: float) -> TurnGeometry:
    """Clothoid–arc–clothoid turn of a corner with the given deflection (module docstring)."""
    phi = abs(float(deflection))
    R = float(radius)
    L = min(float(clothoid_length), R * phi)
    if L > 0.0:
        a = math.sqrt(math.pi * R * L)
        S, C = fresnel(L / a)
        tau = L / (2.0 * R)
        p = a * S - R * (1.0 - math.cos(tau))
        k = a * C - R * math.sin(tau)
    else:
        p = k = 0.0
    half = 0.5 * phi
    T = (R + p) * math.tan(half) + k
    E = (R + p) / math.cos(half) - R
    return TurnGeometry(float(deflection), R, L, R * phi - L, T, E)


def validate_leg_points(points, closed: bool, key: str = "points") -> np.ndarray:
    """Waypoints as a float (N, 2) array: finite, ≥ 2 (≥ 3 closed), no repeated consecutive point."""
    P = waypoint_array(points, key, lambda i: f"waypoint {i}")
    if closed and len(P) > 1 and np.array_equal(P[0], P[-1]):
        P = P[:-1]
    need = 3 if closed else 2
    if len(P) < need:
        raise ConfigError(f"need at least {need} waypoints{' for a closed path' if closed else ''} "
                          f"(got {len(P)})", key=key)
    ring = np.vstack([P, P[:1]]) if closed else P
    same = np.all(ring[1:] == ring[:-1], axis=1)
    if same.any():
        i = int(np.argmax(same)) + 1
        raise ConfigError(f"waypoint {i % len(P)} repeats waypoint {i - 1} ({P[i - 1, 0]:g}, {P[i - 1, 1]:g}); "
                          f"consecutive waypoints must be distinct", key=key)
    return P


class WaypointLegs(ClothoidPath):
    """Straight legs through waypoints, joined by clothoid–arc–clothoid turns of radius R.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Waypoints [m], inertial frame: at least 2 (3 if closed), consecutive ones distinct, no
        leg reversing onto the previous one. For ``closed=True`` a repeated first point at the end
        is dropped.
    turn_radius : float
        R [m], > 0: the radius of every turn's circular arc (the smallest radius of the path).
    clothoid_length : float, optional
        L_c [m], ≥ 0: the length of each transition clothoid; default R/2 (each clothoid turns
        L_c/(2R) = 0.25 rad); 0 gives circular arcs.
    closed : bool
        A loop: the last leg returns to the first waypoint and a turn joins it to the first leg.
    name : str

    Raises
    ------
    ConfigError
        Bad waypoints (key ``points``), a leg reversing the previous one (``points``), or a radius
        that does not fit between two corners (``turn_radius``, with the largest radius that fits).

    Attributes
    ----------
    points : ndarray (N, 2)
        The waypoints.
    turns : list of TurnGeometry
        One per corner that turns, in path order; ``turn_vertex[j]`` is its waypoint index and
        ``turn_s[j]`` = (s where it starts, s where it ends).
    legs : ndarray (n_legs, len(LEG_COLUMNS))
        One row per leg, columns `LEG_COLUMNS`: the arc length where the leg's straight part starts
        and ends on the path, the leg's end waypoints, its heading, and the deflections of the
        turns before and after it.
    """

    def __init__(self, points, turn_radius: float = DEFAULT_TURN_RADIUS, clothoid_length: float | None = None,
                 closed: bool = False, *, name: str = "legs"):
        if not isinstance(closed, (bool, np.bool_)):
            raise ConfigError(f"must be true or false (got {closed!r})", key="closed")
        closed = bool(closed)
        R = _real(turn_radius, "turn_radius", gt=0.0)
        Lc = 0.5 * R if clothoid_length is None else _real(clothoid_length, "clothoid_length", ge=0.0)
        P = validate_leg_points(points, closed)
        n = len(P)
        ring = np.vstack([P, P[:1]]) if closed else P
        d = np.diff(ring, axis=0)
        length = np.hypot(d[:, 0], d[:, 1])               # leg lengths, (n_legs,)
        heading = np.arctan2(d[:, 1], d[:, 0])
        n_legs = len(length)
        # deflection at each vertex, signed (> 0 left); open paths have none at the two ends
        defl = np.zeros(n)
        for i in range(n):
            if not closed and i in (0, n - 1):
                continue
            h_in, h_out = heading[(i - 1) % n_legs], heading[i % n_legs]
            phi = math.remainder(h_out - h_in, 2.0 * math.pi)
            if abs(abs(phi) - math.pi) < 1e-9:
                raise ConfigError(f"the leg from waypoint {i} reverses the leg into it (a 180° corner "
                                  f"has no turn of finite size); add a waypoint to the side", key="points")
            defl[i] = 0.0 if abs(phi) < _STRAIGHT else phi
        geo = [turn_geometry(defl[i], R, Lc) if defl[i] else None for i in range(n)]
        tan_len = np.array([g.tangent if g else 0.0 for g in geo])
        self._check_fit(P, closed, length, defl, R, Lc, tan_len)
        self.points = P
        self.turn_radius, self.clothoid_length = R, Lc
        P.setflags(write=False)

        # pieces in path order: leg j's straight part, then the turn at its end vertex
        lengths, kappas = [], [0.0]
        legs, turns, turn_vertex, turn_s = [], [], [], []
        s = 0.0
        first = 0  # the first leg starts after the turn at vertex 0 (closed) or at waypoint 0 (open)
        for j in range(n_legs):
            a, b = j, (j + 1) % n
            straight = length[j] - tan_len[a] - tan_len[b]
            lengths.append(max(straight, 0.0))
            kappas.append(0.0)
            legs.append((s, s + max(straight, 0.0), *ring[j], *ring[j + 1], heading[j], defl[a], defl[b]))
            s += max(straight, 0.0)
            g = geo[b]
            if g is not None and (closed or b != n - 1):
                k = math.copysign(1.0 / R, g.deflection)
                lengths += [g.clothoid, g.arc, g.clothoid]
                kappas += [k, k, 0.0]
                turns.append(g)
                turn_vertex.append(b)
                turn_s.append((s, s + g.length))
                s += g.length
        start = P[first] + tan_len[first] * np.array([math.cos(heading[0]), math.sin(heading[0])])
        super().__init__(lengths, kappas, start, float(heading[0]), closed=closed, name=name)
        self.turns, self.turn_vertex, self.turn_s = turns, turn_vertex, turn_s
        self.legs = np.array(legs, dtype=float).reshape(-1, len(LEG_COLUMNS))
        self.legs.setflags(write=False)

    @staticmethod
    def _check_fit(P, closed, length, defl, R, Lc, tan_len) -> None:
        n = len(P)
        for j in range(len(length)):
            a, b = j, (j + 1) % n
            need = tan_len[a] + tan_len[b]
            if need > length[j] * (1.0 + _FIT_RTOL):
                # the radius that fits every leg (a later pair may need less than this one)
                r_max = min(_largest_fitting_radius(length[i], defl[i], defl[(i + 1) % n], R, Lc)
                            for i in range(len(length)))
                raise ConfigError(
                    f"{R:g} m does not fit between waypoints {a} and {b}: the turns there need "
                    f"{need:.4g} m of the {length[j]:.4g} m leg (largest radius that fits between all the "
                    f"waypoints: {_floor4(r_max):.4g} m"
                    f"{', with clothoid_length scaled alike' if Lc > 0 else ''})", key="turn_radius")

    def leg_index(self, s: float) -> int:
        """Index of the leg whose straight part holds arc length `s` (one lap), or -1 in a turn."""
        if self.closed:
            s = s % self.length
        j = int(np.searchsorted(self.legs[:, 0], s, side="right")) - 1
        return j if 0 <= j and s <= self.legs[j, 1] else -1


def _floor4(r: float) -> float:
    """`r` rounded down to 4 significant digits (a printed radius that fits)."""
    if not r > 0:
        return 0.0
    k = 3 - math.floor(math.log10(r))
    return math.floor(r * 10.0**k) / 10.0**k


def _largest_fitting_radius(leg: float, phi_a: float, phi_b: float, R: float, Lc: float) -> float:
    """Largest radius (clothoid length scaled with it) whose two tangent lengths fit on `leg`."""
    ratio = Lc / R

    def need(r):
        return sum(turn_geometry(p, r, ratio * r).tangent for p in (phi_a, phi_b) if p)

    lo, hi = 0.0, R
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if need(mid) <= leg else (lo, mid)
    return lo


# -- survey generators ---------------------------------------------------------------------------

def _rotate(local: np.ndarray, start, orientation: float) -> np.ndarray:
    c, s = math.cos(orientation), math.sin(orientation)
    return np.asarray(start, float) + local @ np.array([[c, s], [-s, c]])


def lawnmower_waypoints(length: float, width: float, spacing: float, orientation: float = 0.0,
                        start=(0.0, 0.0), first_turn: str = "left") -> np.ndarray:
    """Waypoints of a boustrophedon (lawnmower) over a `length` × `width` rectangle.

    Lines of `length` [m] along the direction `orientation` [rad, CCW from +x], `spacing` [m]
    apart across it, covering `width` [m] (floor(width/spacing) + 1 lines), alternating in
    direction; the first line starts at `start` and the lines step to its left
    (``first_turn = "left"``) or right.
    """
    length = _real(length, "length", gt=0.0)
    width = _real(width, "width", ge=0.0)
    spacing = _real(spacing, "spacing", gt=0.0)
    orientation = _real(orientation, "orientation")
    if first_turn not in ("left", "right"):
        raise ConfigError(f"must be 'left' or 'right' (got {first_turn!r})", key="first_turn")
    lines = int(math.floor(width / spacing * (1.0 + 1e-12))) + 1
    if lines < 2:
        raise ConfigError(f"width {width:g} m holds one line at spacing {spacing:g} m; need width >= spacing",
                          key="width")
    side = 1.0 if first_turn == "left" else -1.0
    local = []
    for i in range(lines):
        y = side * i * spacing
        xs = (0.0, length) if i % 2 == 0 else (length, 0.0)
        local += [(xs[0], y), (xs[1], y)]
    return _rotate(np.array(local), start, orientation)


def racetrack_waypoints(length: float, width: float, orientation: float = 0.0, start=(0.0, 0.0),
                        direction: str = "left") -> np.ndarray:
    """Closed waypoint loop of a racetrack: two parallel straights `length` [m] long, `width` [m]
    apart, joined at each end by two 90° corners; the loop starts at `start` in the middle of the
    first straight, heading `orientation`, and turns `direction` ("left" = counter-clockwise)."""
    length = _real(length, "length", gt=0.0)
    width = _real(width, "width", gt=0.0)
    orientation = _real(orientation, "orientation")
    if direction not in ("left", "right"):
        raise ConfigError(f"must be 'left' or 'right' (got {direction!r})", key="direction")
    h, w = 0.5 * length, width if direction == "left" else -width
    local = np.array([(0.0, 0.0), (h, 0.0), (h, w), (-h, w), (-h, 0.0)])
    return _rotate(local, start, orientation)


def distance_from_legs(path, closed: bool, ds: float = 0.25) -> float:
    """Largest distance [m] of `path` (sampled every `ds` m) from the polyline of its waypoints
    ``path.points`` (closed: including the closing leg)."""
    P = np.asarray(path.points, float)
    ring = np.vstack([P, P[:1]]) if closed else P
    xy = path.sample(ds=ds)
    best = np.full(len(xy), np.inf)
    for a, b in zip(ring[:-1], ring[1:], strict=False):
        ab = b - a
        t = np.clip(((xy - a) @ ab) / (ab @ ab), 0.0, 1.0)
        best = np.minimum(best, np.hypot(*(xy - (a + t[:, None] * ab)).T))
    return float(best.max())
