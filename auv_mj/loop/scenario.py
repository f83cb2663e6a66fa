"""Scenarios: vehicle + path + guidance + controller + disturbance + timing, as TOML data.

A scenario file (or a built-in one, ``auv_mj/scenarios/<name>.toml``)::

    name = "paper-ellipse"
    description = "..."
    vehicle = "flatfish-185"        # built-in name or a .toml path (relative to the scenario file)
    duration = 630.0                # [s]
    dt = 0.01                       # physics step [s]
    control_period = 0.05           # controller period [s] (zero-order hold), a multiple of dt
    seed = 0
    integrator = "RK4"
    initial_state = [0, 0, 0, 0, 0, 0]   # x, y, psi, u, v, r (the paper's: at rest at the origin)
    # or, relative to the path's start (a reaching case), instead of initial_state:
    # [start]  cross_track = 10.0 (m, + = left of the path), heading_error_deg = 45.0, speed = 0.0

    path = "paper-ellipse"          # a built-in path name, or a table:
    # [path]  type = "circle"  radius = 30      |  type = "waypoints"  points = [[0,0], ...] or csv = "f.csv"

    [guidance]     law, speed, k_s, approach_angle, k_delta, lookahead, ...   (auv_mj.guidance.laws)
    [controller]   name = "pd", allocation = "yaw-priority"
    [controller.gains]   the law's gains (controllers/<name>.py); missing ones take their defaults
    [controller.surge]   k_p, k_i
    [disturbance]  preset, uncertainty, bias, random_amplitude, current, ... (auv_mj.loop.disturbances)
    [disturbance.noise]  position, heading, velocity, yaw_rate
    [metrics]      transient, settling_band, divergence_distance
    [navigation]   filter = "ekf" | "none" and the sensors (auv_mj.navigation.config)

Unknown keys and bad values are `ConfigError`s naming the file (or the ``--set`` option) and the
key. ``--set KEY=VALUE`` overrides use dotted keys, e.g. ``--set controller.gains.k_p=80``.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import auv_mj.controllers as controllers
from auv_mj import config as cfg
from auv_mj.config import check_range
from auv_mj.controllers.base import SurgeConfig
from auv_mj.errors import ConfigError
from auv_mj.guidance import paths
from auv_mj.guidance.laws import GuidanceConfig
from auv_mj.loop import allocation
from auv_mj.loop.disturbances import DisturbanceConfig
from auv_mj.loop.metrics import MetricsConfig
from auv_mj.navigation.config import NavigationConfig
from auv_mj.physics.model import INTEGRATORS

__all__ = ["Scenario", "ControllerConfig", "StartConfig", "load_scenario", "builtin_scenarios", "describe_builtin",
           "SCENARIO_DIR", "resolve_path", "batch_key"]

SCENARIO_DIR = Path(__file__).parent.parent / "scenarios"


@dataclass(frozen=True)
class ControllerConfig:
    """``[controller]``: the heading law, its gains, the surge loop and the allocation."""

    name: str = "pd"
    gains: dict = field(default_factory=dict)
    surge: Any = None
    allocation: str = "yaw-priority"

    def __post_init__(self):
        law = controllers.get_law(self.name)
        object.__setattr__(self, "gains", law.validate_gains(self.gains))
        surge = self.surge
        if surge is None:
            surge = SurgeConfig()
        elif isinstance(surge, dict):
            surge = cfg.build(SurgeConfig, surge, prefix="controller.surge")
        object.__setattr__(self, "surge", surge)
        if self.allocation not in allocation.MODES:
            raise ConfigError(f"must be one of {', '.join(allocation.MODES)} (got {self.allocation!r})",
                              key="controller.allocation")


@dataclass(frozen=True)
class StartConfig:
    """``[start]``: the initial state relative to the path's start (a reaching phase).

    The vehicle starts at ``p(0) + cross_track * n(0)`` (n the path's left normal, so + = left of
    the path), with heading ``psi_F(0) + heading_error`` and surge speed `speed` (sway and yaw
    rate zero).
    """

    cross_track: float = 0.0          # [m]
    heading_error_deg: float = 0.0    # [deg]
    speed: float = 0.0                # [m/s]

    def __post_init__(self):
        check_range("start.cross_track", self.cross_track, -1e4, 1e4, unit="m")
        check_range("start.heading_error_deg", self.heading_error_deg, -180.0, 180.0, unit="deg")
        check_range("start.speed", self.speed, 0.0, 5.0, unit="m/s")

    def state(self, path) -> tuple[float, ...]:
        p = path.at_arc_length(0.0)
        x0, y0, psi0 = float(p.x), float(p.y), float(p.psi)
        return (x0 - self.cross_track * math.sin(psi0), y0 + self.cross_track * math.cos(psi0),
                psi0 + math.radians(self.heading_error_deg), self.speed, 0.0, 0.0)


@dataclass(frozen=True)
class Scenario:
    """A complete, validated closed-loop experiment (see the module docstring)."""

    name: str
    description: str = ""
    vehicle: str = "flatfish-185"
    path: Any = "paper-ellipse"
    duration: float = 630.0
    dt: float = 0.01
    control_period: float = 0.05
    seed: int = 0
    integrator: str = "RK4"
    initial_state: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    start: StartConfig | None = None
    guidance: GuidanceConfig = field(default_factory=GuidanceConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    base_dir: str = ""   # folder of the scenario file (relative vehicle and CSV paths); not a TOML key

    def __post_init__(self):
        check_range("duration", self.duration, 0.0, 1e6, lo_open=True, unit="s")
        check_range("dt", self.dt, 1e-4, 0.5, unit="s")
        check_range("control_period", self.control_period, 1e-4, 10.0, unit="s")
        ratio = self.control_period / self.dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ConfigError(f"must be a whole multiple of dt = {self.dt} (got {self.control_period})",
                              key="control_period")
        if self.updates < 1:
            raise ConfigError(f"must be at least one control period ({self.control_period:g} s) (got "
                              f"{self.duration:g})", key="duration")
        if self.guidance.derivative_filter < self.control_period:
            raise ConfigError(f"must be >= control_period = {self.control_period} s for a stable filter "
                              f"(got {self.guidance.derivative_filter})", key="guidance.derivative_filter")
        if self.integrator not in INTEGRATORS:
            raise ConfigError(f"must be one of {', '.join(INTEGRATORS)} (got {self.integrator!r})", key="integrator")
        if not 0 <= self.seed < 2**63:
            raise ConfigError(f"must be in [0, 2^63) (got {self.seed})", key="seed")
        for i, v in enumerate(self.initial_state):
            check_range(f"initial_state[{i}]", v, -1e6, 1e6)
        if self.start is not None and any(self.initial_state):
            raise ConfigError("give either initial_state or a [start] table, not both", key="start")
        if not isinstance(self.path, (str, dict)):
            raise ConfigError("must be a built-in path name or a table with a 'type' key", key="path")
        # the filter follows the disturbance preset unless given (robust: "ekf"); docs/model.md §8
        object.__setattr__(self, "navigation", self.navigation.resolved(self.disturbance.preset))
        if self.navigation.on:
            self.navigation.check_timing(self.control_period)

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return int(round(self.control_period / self.dt))

    @property
    def updates(self) -> int:
        """Control updates in the run."""
        return int(math.floor(self.duration / self.control_period + 1e-9))

    def initial(self) -> tuple[float, ...]:
        """The initial state (x, y, psi, u, v, r): `start` relative to the path if given, else
        `initial_state`."""
        if self.start is None:
            return tuple(self.initial_state)
        return self.start.state(self.make_path())

    def to_dict(self) -> dict:
        d = cfg.to_dict(self)
        d.pop("base_dir")
        return d

    def vehicle_params(self):
        from auv_mj.physics.vehicle import load_vehicle

        v = self.vehicle
        if v.endswith(".toml") and not Path(v).is_absolute() and self.base_dir:
            v = str(Path(self.base_dir) / v)
        return load_vehicle(v)

    def path_spec(self):
        """The ``path`` entry as built: a random path (docs/model.md §2.6) gets the scenario's seed
        and a ``min_radius`` from the vehicle's turning ability unless its table gives them (one
        given below the vehicle's steady turning radius is an error)."""
        p = self.path
        if not (isinstance(p, dict) and p.get("type") == "random"):
            return p
        from auv_mj.guidance import random_path

        extra: dict[str, Any] = {}
        if "seed" not in p:
            extra["seed"] = self.seed
        if "min_radius" in p:
            random_path.check_min_radius(p["min_radius"], self.vehicle, self.base_dir, self.guidance.speed)
        else:
            extra["min_radius"] = random_path.vehicle_min_radius(self.vehicle, self.base_dir, self.guidance.speed)
        return {**p, **extra}

    def make_path(self):
        return resolve_path(_freeze(self.path_spec()), self.base_dir)


def _freeze(obj):
    return json.dumps(obj, sort_keys=True) if isinstance(obj, dict) else obj


@functools.lru_cache(maxsize=32)
def resolve_path(path_spec: str, base_dir: str = ""):
    """Build (and cache) the Path object of a scenario's ``path`` entry."""
    if path_spec.startswith("{"):
        return paths.path_from_config(json.loads(path_spec), base_dir or None)
    return paths.make_path(path_spec)


def batch_key(s: Scenario) -> tuple:
    """Runs with equal keys can be stepped together in one batch: same structure and timing;
    they may differ in gains, seeds, disturbances, uncertainty and initial state."""
    return (s.vehicle, s.base_dir, _freeze(s.path_spec()), s.duration, s.dt, s.control_period, s.integrator,
            s.guidance, s.controller.name, s.controller.allocation, s.metrics, s.navigation.filter)


# -- loading ---------------------------------------------------------------------------------------

def builtin_scenarios() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def describe_builtin() -> dict[str, str]:
    out = {}
    for name in builtin_scenarios():
        out[name] = cfg.read_toml(SCENARIO_DIR / f"{name}.toml").get("description", "")
    return out


def _read(name_or_path: str) -> tuple[dict, str, str]:
    path, builtin = cfg.named_file(name_or_path, SCENARIO_DIR, "scenario", "SCENARIO")
    return cfg.read_toml(path), str(path), "" if builtin else str(path.resolve().parent)


def _build(data: dict, source: str, base: str) -> Scenario:
    if "base_dir" in data:
        raise ConfigError("unknown key base_dir", source=source)
    if "name" not in data:
        raise ConfigError("missing key", source=source, key="name")
    return cfg.build(Scenario, {**data, "base_dir": base}, source=source)


def load_scenario(name_or_path: str, overrides: list[str] | None = None) -> Scenario:
    """Load a built-in scenario or a scenario file, then apply ``KEY=VALUE`` overrides.

    The file is validated on its own first, so an error names the file when the file is wrong and
    the ``--set`` option when an override is.
    """
    data, source, base = _read(name_or_path)
    scenario = _build(data, source, base)
    _check_vehicle(scenario, source)
    _check_path(scenario, source, warn=not overrides)
    if not overrides:
        return scenario
    # apply the overrides one at a time, so that an error names the option that caused it
    for i, option in enumerate(overrides):
        previous = scenario
        try:
            scenario = _build(cfg.apply_overrides(data, overrides[: i + 1]), source, base)
        except ConfigError as exc:
            raise ConfigError(exc.reason, source=f"--set {option}", key=exc.key) from None
        if scenario.vehicle != previous.vehicle:
            _check_vehicle(scenario, f"--set {option}")
        if scenario.path != previous.path:
            _check_path(scenario, f"--set {option}", warn=False)
    _check_path(scenario, "--set")  # the turns of the final scenario (errors were caught above)
    return scenario


@functools.lru_cache(maxsize=64)
def _vehicle_checked(vehicle: str, base_dir: str) -> None:
    Scenario(name="-", vehicle=vehicle, base_dir=base_dir).vehicle_params()


def _check_vehicle(scenario: Scenario, source: str) -> None:
    """Load the vehicle now, so that an unknown or missing vehicle names the scenario file."""
    try:
        _vehicle_checked(scenario.vehicle, scenario.base_dir)
    except ConfigError as exc:
        if exc.source is None:  # an unknown built-in name
            raise ConfigError(exc.reason, source=source, key="vehicle") from None
        if exc.reason == "file not found":
            raise ConfigError(f"vehicle file not found ({exc.source})", source=source, key="vehicle") from None
        raise


def _check_path(scenario: Scenario, source: str, warn: bool = True) -> None:
    """Build the path now, so that a bad path is reported before a run starts; warn about turns
    tighter than the vehicle can fly (`check_turns`) if `warn`."""
    try:
        path = scenario.make_path()
    except ConfigError as exc:
        key = "path" + (f".{exc.key}" if exc.key and exc.key != "path" else "")
        raise ConfigError(exc.reason, source=exc.source or source, key=key) from None
    check_switching(scenario, path, source)
    if warn:
        check_turns(scenario, path)


def check_switching(scenario: Scenario, path, source: str) -> None:
    """Waypoint switching needs a waypoint path, and R_switch below its shortest leg (as MSS checks)."""
    if scenario.guidance.switching == "off":
        return
    points = getattr(path, "points", None)
    if points is None:
        raise ConfigError(f"waypoint switching needs a waypoint path (type = waypoints, lawnmower or racetrack; "
                          f"got {path.name!r})", source=source, key="guidance.switching")
    import numpy as np

    ring = np.vstack([points, points[:1]]) if path.closed else np.asarray(points)
    shortest = float(np.min(np.hypot(*np.diff(ring, axis=0).T)))
    if not scenario.guidance.switch_radius < shortest:
        raise ConfigError(f"must be below the shortest leg, {shortest:.4g} m (got {scenario.guidance.switch_radius:g})",
                          source=source, key="guidance.switch_radius")


def path_min_radius(path) -> float:
    """Smallest radius of curvature of `path` [m]: a legs path's turn radius, else 1/max|c_c|
    over samples every 0.25 m (inf for a straight path)."""
    radius = getattr(path, "turn_radius", None)
    if radius is not None and getattr(path, "turns", None):
        return float(radius)
    if radius is not None:
        return math.inf    # legs without a single turn
    n = max(int(math.ceil(path.length / 0.25)), 2) + 1
    import numpy as np

    kmax = float(np.max(np.abs(path.at_arc_length(np.linspace(0.0, path.length, n)).kappa)))
    return 1.0 / kmax if kmax > 0 else math.inf


def check_turns(scenario: Scenario, path) -> None:
    """Warn (`ConfigWarning`) when the path's tightest turn is below the vehicle's steady turning
    radius at the commanded speed, from its turning circle (`maneuvers.steady_turning_radius`)."""
    import warnings

    from auv_mj.errors import ConfigWarning
    from auv_mj.physics.maneuvers import steady_turning_radius

    r_path = path_min_radius(path)
    if not math.isfinite(r_path):
        return
    params = scenario.vehicle_params()
    try:
        r_min = steady_turning_radius(params, scenario.guidance.speed)
    except ConfigError as exc:
        warnings.warn(f"{exc}", ConfigWarning, stacklevel=3)
        return
    if r_path < r_min:
        key = "path.turn_radius" if hasattr(path, "turn_radius") else "path"
        warnings.warn(f"{key}: the path turns on a radius of {r_path:.3g} m, below the {r_min:.3g} m steady "
                      f"turning radius of {params.name} at {scenario.guidance.speed:g} m/s (its turning "
                      f"circle at full differential thrust); it cannot hold the path there",
                      ConfigWarning, stacklevel=3)
