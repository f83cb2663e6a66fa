"""The catalogue of built-in paths: each by name (:data:`PATHS`, :func:`make_path`), or from a
scenario file's ``[path]`` table (:func:`path_from_config`).

The kinds of path are `auv_mj.guidance.path_base` (the base class and its geometry, docs/model.md
§2.3), `auv_mj.guidance.analytic_paths`, `auv_mj.guidance.clothoid_paths`,
`auv_mj.guidance.waypoint_paths` and `auv_mj.guidance.legs`.
"""

from __future__ import annotations

import inspect
import os
import warnings
from collections.abc import Callable, Mapping

from auv_mj.errors import ConfigError, ConfigWarning
from auv_mj.guidance import legs
from auv_mj.guidance.analytic_paths import (
    CIRCLE_RADIUS,
    PAPER_ELLIPSE_A,
    PAPER_ELLIPSE_B,
    PAPER_LINE_HEADING,
    PAPER_LINE_LENGTH,
    SINUSOID_AMPLITUDE,
    SINUSOID_WAVELENGTH,
    SINUSOID_X_LENGTH,
    Circle,
    Ellipse,
    Line,
    Sinusoid,
)
from auv_mj.guidance.clothoid_paths import (
    BULB_CLOTHOID_LENGTH,
    BULB_LEG_LENGTH,
    BULB_RADIUS,
    BULB_RETURN_LENGTH,
    BULB_TURN,
    BulbTurn,
)
from auv_mj.guidance.path_base import Path, _real
from auv_mj.guidance.random_path import random_path
from auv_mj.guidance.waypoint_paths import WaypointSpline, load_waypoints_csv

__all__ = ["PATHS", "make_path", "path_from_config", "TWISTED_WAYPOINTS", "SPLINE_TOLERANCE", "SHAPES"]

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
    pts = legs.lawnmower_waypoints(length, width, spacing, orientation, start, first_turn)
    return legs.WaypointLegs(pts, turn_radius, clothoid_length, False, name="lawnmower")


def _racetrack(*, length: float = 150.0, width: float = 40.0, orientation: float = 0.0, start=(0.0, 0.0),
               direction: str = "left", turn_radius: float = 15.0, clothoid_length: float | None = None) -> Path:
    """Closed racetrack (:func:`auv_mj.guidance.legs.racetrack_waypoints`) flown as legs and turns.

    Defaults: 150 m straights 40 m apart, counter-clockwise, R = 15 m, starting mid-straight at the
    origin heading +x.
    """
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
    "random": random_path,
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

