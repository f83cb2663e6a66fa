"""The ``[navigation]`` table: which filter the autopilot's state comes from, and the sensors.

``[navigation]``::

    filter = "ekf"            # "ekf" | "none"; default: "ekf" under disturbance.preset = "robust", else "none"
    gate_probability = 0.999  # chi-square gate of every measurement's NIS (docs/model.md §8.4)
    initial_position_sd = 2.0 # [m]     1-sigma of the initial estimate's error (drawn per seed)
    initial_heading_sd_deg = 2.0
    initial_velocity_sd = 0.05  # [m/s]
    initial_yaw_rate_sd_deg = 0.5
    initial_current_sd = 0.2  # [m/s]   prior of each current component (the estimate starts at 0)
    initial_error = [dx, dy, dpsi_deg]  # optional: this initial error of (x, y, psi) instead of a drawn one
    q_position = 0.01         # process-noise densities of the filter's model (docs/model.md §8.5)
    q_heading_deg = 0.01      # [deg/sqrt(s)]
    q_velocity = 0.03         # [m/s/sqrt(s)]
    q_yaw_rate_deg = 0.15     # [deg/s/sqrt(s)]
    q_current = 0.005         # [m/s/sqrt(s)]

``[navigation.sensors.compass | gyro | dvl | fix]``: each sensor's rate, noise, bias, latency and
dropouts (`CompassConfig`, `GyroConfig`, `DvlConfig`, `FixConfig`; defaults and their sources in
docs/model.md §8.1).

With the filter on, the sensors replace ``[disturbance.noise]``: the autopilot sees the filter's
estimate, never the true state plus white noise. With ``filter = "none"`` the autopilot sees the
true state plus ``[disturbance.noise]`` as before (the sensors are not simulated).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from auv_mj.config import check_range
from auv_mj.errors import ConfigError

__all__ = ["NavigationConfig", "SensorsConfig", "CompassConfig", "GyroConfig", "DvlConfig", "FixConfig",
           "FILTERS", "updates_per_sample"]

FILTERS = ("ekf", "none")


def _prob(key: str, value: float) -> None:
    check_range(key, value, 0.0, 1.0, hi_open=True)


@dataclass(frozen=True)
class CompassConfig:
    """AHRS / magnetic compass heading: psi + b_c + n, n ~ N(0, sigma), b_c ~ N(0, bias_deg) per seed."""

    rate: float = 10.0        # [Hz]
    sigma_deg: float = 0.5    # [deg] white noise per sample
    bias_deg: float = 0.0     # [deg] 1-sigma of a constant per-seed bias (not estimated by the filter)
    dropout: float = 0.0      # probability that a sample is lost

    def __post_init__(self):
        check_range("navigation.sensors.compass.rate", self.rate, 0.0, 1000.0, lo_open=True, unit="Hz")
        check_range("navigation.sensors.compass.sigma_deg", self.sigma_deg, 0.0, 45.0, lo_open=True, unit="deg")
        check_range("navigation.sensors.compass.bias_deg", self.bias_deg, 0.0, 45.0, unit="deg")
        _prob("navigation.sensors.compass.dropout", self.dropout)


@dataclass(frozen=True)
class GyroConfig:
    """Yaw-rate gyro: r + b_g + n, b_g = b_0 + random walk (b_0 ~ N(0, bias_deg_s) per seed)."""

    rate: float = 20.0            # [Hz]
    sigma_deg_s: float = 0.05     # [deg/s] white noise per sample
    bias_deg_s: float = 0.05      # [deg/s] 1-sigma of the turn-on bias b_0
    bias_walk: float = 2e-4       # [deg/s/sqrt(s)] bias random-walk density
    dropout: float = 0.0

    def __post_init__(self):
        check_range("navigation.sensors.gyro.rate", self.rate, 0.0, 1000.0, lo_open=True, unit="Hz")
        check_range("navigation.sensors.gyro.sigma_deg_s", self.sigma_deg_s, 0.0, 100.0, lo_open=True, unit="deg/s")
        check_range("navigation.sensors.gyro.bias_deg_s", self.bias_deg_s, 0.0, 100.0, unit="deg/s")
        check_range("navigation.sensors.gyro.bias_walk", self.bias_walk, 0.0, 10.0, unit="deg/s/sqrt(s)")
        _prob("navigation.sensors.gyro.dropout", self.dropout)


@dataclass(frozen=True)
class DvlConfig:
    """DVL bottom-track body velocity (u, v): n ~ N(0, sigma_fraction |U| + sigma_floor) per axis;
    i.i.d. lost samples (`dropout`) and bottom-lock outages (Poisson starts, exponential lengths)."""

    rate: float = 5.0             # [Hz]
    sigma_fraction: float = 0.01  # of the speed over ground
    sigma_floor: float = 0.001    # [m/s]
    dropout: float = 0.0
    outage_rate: float = 1.0 / 300.0   # [1/s] mean number of bottom-lock losses per second
    outage_duration: float = 10.0      # [s] mean length of an outage

    def __post_init__(self):
        check_range("navigation.sensors.dvl.rate", self.rate, 0.0, 1000.0, lo_open=True, unit="Hz")
        check_range("navigation.sensors.dvl.sigma_fraction", self.sigma_fraction, 0.0, 1.0)
        check_range("navigation.sensors.dvl.sigma_floor", self.sigma_floor, 0.0, 10.0, lo_open=True, unit="m/s")
        _prob("navigation.sensors.dvl.dropout", self.dropout)
        check_range("navigation.sensors.dvl.outage_rate", self.outage_rate, 0.0, 10.0, unit="1/s")
        check_range("navigation.sensors.dvl.outage_duration", self.outage_duration, 0.0, 1e5, unit="s")


@dataclass(frozen=True)
class FixConfig:
    """USBL-like position fix of the position at its ping time, arriving `latency` later:
    n ~ N(0, sigma) per axis; with probability `outlier_probability` a gross error N(0, outlier_sigma)
    is added; `dropout` fixes are lost; ``enabled = false`` (or an `off_window`) switches fixes off."""

    rate: float = 0.2             # [Hz] (one fix every 5 s)
    sigma: float = 2.0            # [m]
    latency: float = 1.0          # [s] ping to arrival
    dropout: float = 0.05
    outlier_probability: float = 0.02
    outlier_sigma: float = 30.0   # [m]
    enabled: bool = True
    off_window: tuple[float, float] = (0.0, 0.0)   # [s] no fixes pinged in [t0, t1) (t0 = t1: none off)

    def __post_init__(self):
        check_range("navigation.sensors.fix.rate", self.rate, 0.0, 100.0, lo_open=True, unit="Hz")
        check_range("navigation.sensors.fix.sigma", self.sigma, 0.0, 1e3, lo_open=True, unit="m")
        check_range("navigation.sensors.fix.latency", self.latency, 0.0, 1.0 / self.rate, hi_open=True, unit="s")
        _prob("navigation.sensors.fix.dropout", self.dropout)
        _prob("navigation.sensors.fix.outlier_probability", self.outlier_probability)
        check_range("navigation.sensors.fix.outlier_sigma", self.outlier_sigma, 0.0, 1e5, unit="m")
        for i, v in enumerate(self.off_window):
            check_range(f"navigation.sensors.fix.off_window[{i}]", v, 0.0, 1e7, unit="s")
        if self.off_window[1] < self.off_window[0]:
            raise ConfigError(f"must be [t0, t1] with t0 <= t1 (got {list(self.off_window)})",
                              key="navigation.sensors.fix.off_window")


@dataclass(frozen=True)
class SensorsConfig:
    compass: CompassConfig = field(default_factory=CompassConfig)
    gyro: GyroConfig = field(default_factory=GyroConfig)
    dvl: DvlConfig = field(default_factory=DvlConfig)
    fix: FixConfig = field(default_factory=FixConfig)


@dataclass(frozen=True)
class NavigationConfig:
    """A scenario's ``[navigation]`` table (module docstring); `filter` None = the preset's choice."""

    filter: str | None = None
    gate_probability: float = 0.999
    initial_position_sd: float = 2.0
    initial_heading_sd_deg: float = 2.0
    initial_velocity_sd: float = 0.05
    initial_yaw_rate_sd_deg: float = 0.5
    initial_current_sd: float = 0.2
    initial_error: tuple[float, float, float] | None = None
    q_position: float = 0.01
    q_heading_deg: float = 0.01
    q_velocity: float = 0.03
    q_yaw_rate_deg: float = 0.15
    q_current: float = 0.005
    sensors: SensorsConfig = field(default_factory=SensorsConfig)

    def __post_init__(self):
        if self.filter is not None and self.filter not in FILTERS:
            raise ConfigError(f"must be one of {', '.join(FILTERS)} (got {self.filter!r})", key="navigation.filter")
        check_range("navigation.gate_probability", self.gate_probability, 0.5, 1.0, hi_open=True)
        for name, hi in (("initial_position_sd", 1e4), ("initial_heading_sd_deg", 180.0),
                         ("initial_velocity_sd", 10.0), ("initial_yaw_rate_sd_deg", 100.0),
                         ("initial_current_sd", 5.0)):
            check_range(f"navigation.{name}", getattr(self, name), 0.0, hi, lo_open=True)
        for i, (v, hi) in enumerate(zip(self.initial_error or (), (1e4, 1e4, 180.0), strict=False)):
            check_range(f"navigation.initial_error[{i}]", v, -hi, hi)
        for name in ("q_position", "q_heading_deg", "q_velocity", "q_yaw_rate_deg", "q_current"):
            check_range(f"navigation.{name}", getattr(self, name), 0.0, 1e3)

    def resolved(self, preset: str) -> NavigationConfig:
        """With `filter` chosen by the disturbance preset when not given (robust: "ekf")."""
        if self.filter is not None:
            return self
        return replace(self, filter="ekf" if preset == "robust" else "none")

    @property
    def on(self) -> bool:
        return self.filter == "ekf"

    def check_timing(self, control_period: float) -> None:
        """Each sensor's sample period must be a whole number (>= 1) of control periods."""
        s = self.sensors
        for name, rate in (("compass", s.compass.rate), ("gyro", s.gyro.rate), ("dvl", s.dvl.rate),
                           ("fix", s.fix.rate)):
            updates_per_sample(rate, control_period, f"navigation.sensors.{name}.rate")


def updates_per_sample(rate: float, period: float, key: str = "rate") -> int:
    """Control updates between two samples of a sensor at `rate` [Hz] (a whole number >= 1)."""
    ratio = 1.0 / (rate * period)
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-6 * ratio:
        raise ConfigError(f"must give a sample period that is a whole multiple of the control period "
                          f"{period:g} s, i.e. {1.0 / period:g} Hz divided by an integer (got {rate:g} Hz)", key=key)
    return int(n)


def deg(x: float) -> float:
    return math.radians(x)
