"""Random paths (``[path] type = "random"``): smooth, bounded curvature, drawn per seed.

A random path is an intrinsic curve with continuous, piecewise-linear curvature
(:class:`auv_mj.guidance.clothoid_paths.ClothoidPath`, θ = s [m]), docs/model.md §2.6:

* ``n = ceil(length / segment)`` pieces of equal length ``length / n`` [m], so the
  path is exactly ``length`` long;
* the curvature at the ``n + 1`` knots is drawn i.i.d. from U(−κ_max, κ_max) by a
  ``numpy.random.Generator`` seeded with ``seed`` (the scenario's seed unless the
  table gives one), with κ = 0 at both ends (the path starts and ends straight, so
  its straight extension is continuous in curvature);
* between knots κ is linear in s, so ``|κ(s)| ≤ κ_max`` everywhere (a convex
  combination of bounded knot values) and κ is continuous (the path is G²;
  dκ/ds is piecewise constant, ``|dκ/ds| ≤ 2 κ_max / (length / n)``).

``κ_max = 1 / min_radius``. A scenario derives ``min_radius`` from the vehicle's
turning ability when the table does not give it: ``RADIUS_MARGIN`` times the steady
turning radius at the commanded speed (`auv_mj.physics.maneuvers.steady_turning_radius`,
the turning circle at full differential thrust), and refuses a ``min_radius`` below
that radius (`vehicle_min_radius`, `check_min_radius`).

The same seed gives the same path (the draw uses nothing but the seed and the
parameters); the path starts at ``start`` with tangent angle ``heading``.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from auv_mj.errors import ConfigError
from auv_mj.guidance.clothoid_paths import ClothoidPath

__all__ = ["RandomPath", "random_path", "RADIUS_MARGIN", "DEFAULT_LENGTH", "DEFAULT_SEGMENT",
           "DEFAULT_MIN_RADIUS", "vehicle_min_radius", "check_min_radius"]

RADIUS_MARGIN = 10.0        # min_radius = this x the vehicle's steady turning radius (full differential thrust)
DEFAULT_LENGTH = 300.0      # [m] a 300 s mission at 1 m/s
DEFAULT_SEGMENT = 25.0      # [m] knot spacing of the curvature profile
DEFAULT_MIN_RADIUS = 16.0   # [m] without a vehicle (10 x the 1.61 m turning radius of flatfish-185 at 1 m/s)
MAX_LENGTH = 1e5            # [m]
MAX_PIECES = 10_000


def _number(value, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"must be a finite number (got {value!r})", key=key)
    return float(value)


class RandomPath(ClothoidPath):
    """A random smooth path (see the module docstring).

    Parameters
    ----------
    seed : int
        Seed of the draw, in [0, 2^63).
    length : float
        Arc length [m], in (0, 1e5].
    min_radius : float
        Smallest radius of curvature [m], > 0 (κ_max = 1 / min_radius).
    segment : float
        Knot spacing of the curvature profile [m], in (0, length] (at most 10 000 pieces).
    start : (float, float)
        Start point [m].
    heading : float
        Initial tangent angle [rad].
    """

    def __init__(self, seed: int = 0, length: float = DEFAULT_LENGTH, min_radius: float = DEFAULT_MIN_RADIUS,
                 segment: float = DEFAULT_SEGMENT, start=(0.0, 0.0), heading: float = 0.0, *,
                 name: str = "random"):
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**63:
            raise ConfigError(f"must be an integer in [0, 2^63) (got {seed!r})", key="seed")
        length = _number(length, "length")
        if not 0.0 < length <= MAX_LENGTH:
            raise ConfigError(f"must be in (0, {MAX_LENGTH:g}] m (got {length!r})", key="length")
        min_radius = _number(min_radius, "min_radius")
        if not min_radius > 0.0:
            raise ConfigError(f"must be > 0 m (got {min_radius!r})", key="min_radius")
        segment = _number(segment, "segment")
        if not 0.0 < segment <= length:
            raise ConfigError(f"must be in (0, length = {length:g}] m (got {segment!r})", key="segment")
        n = math.ceil(length / segment - 1e-12)
        if n > MAX_PIECES:
            raise ConfigError(f"gives {n} pieces (at most {MAX_PIECES}: segment >= length / {MAX_PIECES} = "
                              f"{length / MAX_PIECES:g} m) (got {segment!r})", key="segment")
        self.seed, self.min_radius, self.segment = int(seed), min_radius, segment
        self.max_curvature = 1.0 / min_radius
        rng = np.random.default_rng(self.seed)
        kappas = rng.uniform(-self.max_curvature, self.max_curvature, n + 1)
        kappas[0] = kappas[-1] = 0.0
        # a nearly flat clothoid piece (|dκ| tiny) has a huge Fresnel scale; make it an exact arc instead
        for j in range(n):
            if abs(kappas[j + 1] - kappas[j]) < 1e-9 * self.max_curvature:
                kappas[j + 1] = kappas[j]
        piece = length / n
        lengths = [piece] * (n - 1) + [length - piece * (n - 1)]
        super().__init__(lengths, kappas.tolist(), start, heading, name=name)


def random_path(*, seed: int = 0, length: float = DEFAULT_LENGTH, min_radius: float = DEFAULT_MIN_RADIUS,
                segment: float = DEFAULT_SEGMENT, start=(0.0, 0.0), heading: float = 0.0) -> ClothoidPath:
    """Random smooth path (seed, length [m], min_radius [m], segment [m], start, heading); see the module."""
    return RandomPath(seed, length, min_radius, segment, start, heading)


@functools.lru_cache(maxsize=64)
def _turning_radius(vehicle: str, base_dir: str, speed: float) -> float:
    from pathlib import Path

    from auv_mj.physics.maneuvers import steady_turning_radius
    from auv_mj.physics.vehicle import load_vehicle

    v = vehicle
    if v.endswith(".toml") and not Path(v).is_absolute() and base_dir:
        v = str(Path(base_dir) / v)
    return steady_turning_radius(load_vehicle(v), speed)


def vehicle_min_radius(vehicle: str, base_dir: str, speed: float) -> float:
    """`RADIUS_MARGIN` x the vehicle's steady turning radius at `speed` [m] (the default min_radius)."""
    return RADIUS_MARGIN * _turning_radius(vehicle, base_dir, float(speed))


def check_min_radius(min_radius, vehicle: str, base_dir: str, speed: float) -> None:
    """A ``min_radius`` below the vehicle's steady turning radius is beyond its turning ability."""
    r = _turning_radius(vehicle, base_dir, float(speed))
    value = _number(min_radius, "min_radius")
    if value < r:
        raise ConfigError(f"must be >= {r:.4g} m, the steady turning radius of {vehicle} at {speed:g} m/s "
                          f"(got {value!r})", key="min_radius")
