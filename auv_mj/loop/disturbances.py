"""Disturbances, parameter uncertainty, thruster faults and measurement noise, seeded per run.

Each run draws from its own seeded generators, ``numpy.random.SeedSequence(seed).spawn(6)``: one
stream each for the random force, the Gauss-Markov current, the noise, the true parameters, the
current vector and the thruster fault. A run's numbers therefore depend only on its seed and its
configuration (not on which other runs share its batch, nor on the controller: runs of different
controllers on one seed meet the same plant, current, fault and noise, which is what makes paired
comparisons possible), and switching one source on does not change the others' draws. Time series
are drawn in blocks of `BLOCK` control periods per run (not per step), which keeps a batch fast
without changing the sequences. `draw` makes a run's once-per-run draws (`Draws`), which
``metrics.json`` records under ``draws``.

Sources (a scenario's ``[disturbance]`` table; all default to off; each switchable on its own):

uncertainty, uncertainty_distribution, uncertainty_thrust
    The true plant differs from the controllers' nominal model. ``"fixed"`` (the paper's "+20 %"):
    every inertia and damping coefficient times ``1 + uncertainty``. ``"uniform"``: each of the 11
    coefficients m, I_z, X_udot, Y_vdot, N_rdot, X_u, X_uu, Y_v, Y_vv, N_r, N_rr times its own
    factor ``U(1 - w, 1 + w)``, w = `uncertainty`; ``"normal"``: ``N(1, w)`` clipped to
    ``[1 - 3w, 1 + 3w]`` (and to >= 0.05). With `uncertainty_thrust` (random distributions only)
    each thruster's effectiveness (delivered / commanded thrust) is drawn the same way; the
    delivered thrust stays within the thruster's limits (`effective_thrust`).
bias, random_amplitude, random_frequency, random_distribution
    Body-frame forces of the paper (§4; docs/model.md §3.8 item 22):
    ``tau_E,i = bias * m_ii,true + delta_d(t) sin(random_frequency * t)`` for surge, sway and yaw,
    with ``delta_d ~ U(0, random_amplitude)`` drawn once per control period and shared by the three
    axes (MATLAB's ``0.0707*rand(1, length(t))``, which the paper calls Gaussian; ``"gaussian"``
    draws ``|N(0, random_amplitude)|`` instead). The paper's values: bias = 0.1 m/s^2 (a 25.8 N
    surge, 31.8 N sway and 9.6 N m yaw bias on the +20 % plant), random_amplitude = 0.0707 N.
current, current_max, current_sigma, current_tau
    Inertial-frame ocean current: the constant `current` (V_x, V_y), plus a constant of random
    direction ``U(0, 2 pi)`` and magnitude ``U(0, current_max)`` drawn per run, plus, per
    component, a first-order Gauss-Markov process with stationary standard deviation
    `current_sigma` and correlation time `current_tau`, sampled exactly at the control period:
    ``w_{k+1} = a w_k + current_sigma sqrt(1 - a^2) n_k``, ``a = exp(-T / current_tau)``.
fault_fraction, fault_window
    Partial thruster failure: one thruster (port or starboard, equally likely) loses a fraction
    ``U(0, fault_fraction)`` of its effectiveness from a time ``U(t0, t1)``, with (t0, t1) =
    `fault_window` times the run's duration; from the first control update at or after that time
    the applied thrust of that thruster is the commanded one times ``1 - fraction`` (both plants).
noise
    Zero-mean Gaussian noise on what the controller measures, per state: position [m], heading
    [rad], velocity (u, v) [m/s] and yaw_rate [rad/s], drawn once per control period.

Presets (explicitly given fields win; ``[disturbance.noise]`` fields likewise):

``paper``
    Exactly the paper's set (Tables 1-2): uncertainty 0.2 "fixed", bias 0.1, random_amplitude
    0.0707; no current, noise or fault.
``robust``
    Everything at once, drawn per seed: uncertainty 0.2 "uniform" including the thrust
    effectiveness, the paper's bias and delta_d, a current of random direction up to 0.3 m/s plus
    Gauss-Markov variation (0.05 m/s, 300 s), a thruster losing up to 30 % at a random time, and
    the navigation filter (docs/model.md §8; its sensors replace the noise); with
    ``navigation.filter = "none"`` sensor noise at the levels of `ROBUST_NOISE`: compass/AHRS heading
    0.5 deg, DVL velocity 0.01 m/s, gyro yaw rate 0.1 deg/s, position fixes (a navigation
    solution) 0.1 m, per 20 Hz sample.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit

from auv_mj.config import check_range
from auv_mj.errors import ConfigError
from auv_mj.physics.vehicle import VehicleParams

__all__ = ["NoiseConfig", "DisturbanceConfig", "Disturbances", "Draws", "draw", "effective_thrust",
           "PRESETS", "PAPER", "ROBUST", "ROBUST_NOISE", "BLOCK", "COEFFICIENTS", "THRUSTERS"]

BLOCK = 512  # control periods drawn at a time per run and stream
#: the coefficients that parameter uncertainty varies (VehicleParams field names)
COEFFICIENTS = ("mass", "inertia_z", "X_udot", "Y_vdot", "N_rdot", "X_u", "X_uu", "Y_v", "Y_vv", "N_r", "N_rr")
THRUSTERS = ("port", "stbd")
DISTRIBUTIONS = ("fixed", "uniform", "normal")
#: stream numbers of SeedSequence(seed).spawn(N_STREAMS)
FORCE, CURRENT_GM, NOISE, PARAMETERS, CURRENT, FAULT = range(6)
N_STREAMS = 6

_OFF = {"uncertainty": 0.0, "uncertainty_distribution": "fixed", "uncertainty_thrust": False, "bias": 0.0,
        "random_amplitude": 0.0, "current_max": 0.0, "current_sigma": 0.0, "fault_fraction": 0.0}
PAPER = {**_OFF, "uncertainty": 0.2, "bias": 0.1, "random_amplitude": 0.0707}
ROBUST_NOISE = {"position": 0.1, "heading": math.radians(0.5), "velocity": 0.01, "yaw_rate": math.radians(0.1)}
ROBUST = {**PAPER, "uncertainty_distribution": "uniform", "uncertainty_thrust": True, "current_max": 0.3,
          "current_sigma": 0.05, "fault_fraction": 0.3}
PRESETS = {"none": (_OFF, {}), "paper": (PAPER, {}), "robust": (ROBUST, ROBUST_NOISE)}


@dataclass(frozen=True)
class NoiseConfig:
    """Standard deviations of the measurement noise (0 = exact measurement; None = the preset's)."""

    position: float | None = None   # [m], on x and y
    heading: float | None = None    # [rad]
    velocity: float | None = None   # [m/s], on u and v
    yaw_rate: float | None = None   # [rad/s]

    def __post_init__(self):
        for name, hi in (("position", 100.0), ("heading", 1.0), ("velocity", 10.0), ("yaw_rate", 10.0)):
            if getattr(self, name) is not None:
                check_range(f"disturbance.noise.{name}", getattr(self, name), 0.0, hi)

    def resolved(self, defaults: dict) -> NoiseConfig:
        return replace(self, **{k: defaults.get(k, 0.0) for k in ("position", "heading", "velocity", "yaw_rate")
                                if getattr(self, k) is None})

    @property
    def sigmas(self) -> np.ndarray:
        return np.array([self.position, self.position, self.heading, self.velocity, self.velocity,
                         self.yaw_rate], dtype=float)


@dataclass(frozen=True)
class DisturbanceConfig:
    """See the module docstring for each field's meaning and units (None = the preset's value)."""

    preset: str = "none"
    uncertainty: float | None = None          # relative width of the true plant's variation [-]
    uncertainty_distribution: str | None = None   # "fixed" | "uniform" | "normal"
    uncertainty_thrust: bool | None = None    # also draw the thrust effectiveness
    bias: float | None = None                 # bias acceleration [m/s^2]
    random_amplitude: float | None = None     # delta_d upper bound [N] / std for gaussian
    random_frequency: float = 0.01            # [rad/s]
    random_distribution: str = "uniform"
    current: tuple[float, float] = (0.0, 0.0)  # [m/s], inertial frame
    current_max: float | None = None          # [m/s] largest magnitude of the random constant current
    current_sigma: float | None = None        # [m/s]
    current_tau: float = 300.0                # [s]
    fault_fraction: float | None = None       # largest fractional loss of one thruster [-]
    fault_window: tuple[float, float] = (0.0, 1.0)  # fault time window, fractions of the duration
    noise: NoiseConfig = field(default_factory=NoiseConfig)

    def __post_init__(self):
        if self.preset not in PRESETS:
            raise ConfigError(f"must be one of {', '.join(PRESETS)} (got {self.preset!r})", key="disturbance.preset")
        base, noise = PRESETS[self.preset]
        for name, value in base.items():  # resolve the preset into explicit values
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)
        object.__setattr__(self, "noise", self.noise.resolved(noise))
        lo = -0.9 if self.uncertainty_distribution == "fixed" else 0.0
        hi = 5.0 if self.uncertainty_distribution == "fixed" else (0.9 if self.uncertainty_distribution == "uniform"
                                                                   else 0.3)
        if self.uncertainty_distribution not in DISTRIBUTIONS:
            raise ConfigError(f"must be one of {', '.join(DISTRIBUTIONS)} (got {self.uncertainty_distribution!r})",
                              key="disturbance.uncertainty_distribution")
        check_range("disturbance.uncertainty", self.uncertainty, lo, hi)
        check_range("disturbance.bias", self.bias, -2.0, 2.0, unit="m/s^2")
        check_range("disturbance.random_amplitude", self.random_amplitude, 0.0, 1e4, unit="N")
        check_range("disturbance.random_frequency", self.random_frequency, 0.0, 1e3, unit="rad/s")
        if self.random_distribution not in ("uniform", "gaussian"):
            raise ConfigError(f"must be 'uniform' or 'gaussian' (got {self.random_distribution!r})",
                              key="disturbance.random_distribution")
        for i, c in enumerate(self.current):
            check_range(f"disturbance.current[{i}]", c, -5.0, 5.0, unit="m/s")
        check_range("disturbance.current_max", self.current_max, 0.0, 5.0, unit="m/s")
        check_range("disturbance.current_sigma", self.current_sigma, 0.0, 5.0, unit="m/s")
        check_range("disturbance.current_tau", self.current_tau, 0.0, 1e6, lo_open=True, unit="s")
        check_range("disturbance.fault_fraction", self.fault_fraction, 0.0, 1.0)
        for i, w in enumerate(self.fault_window):
            check_range(f"disturbance.fault_window[{i}]", w, 0.0, 1.0)
        if self.fault_window[0] > self.fault_window[1]:
            raise ConfigError(f"must be [t0, t1] with t0 <= t1 (got {list(self.fault_window)})",
                              key="disturbance.fault_window")

    def true_params(self, nominal: VehicleParams, seed: int = 0) -> VehicleParams:
        """The plant the run simulates: the nominal vehicle with the uncertainty applied."""
        return draw(self, seed, nominal, 1.0).true_params


@dataclass(frozen=True)
class Draws:
    """A run's once-per-run random draws (recorded in ``metrics.json`` under ``draws``).

    Attributes
    ----------
    factors : dict
        True / nominal value of each coefficient of `COEFFICIENTS`.
    true_params : VehicleParams
        The true plant (the nominal one with `factors` applied).
    thrust_gain : (2,) array
        Effectiveness of the (port, starboard) thruster: delivered / commanded thrust.
    current : (2,) array
        The constant part of the current (V_x, V_y) [m/s] (fixed + random).
    fault_thruster : int
        0 port, 1 starboard, -1 no fault.
    fault_time : float
        Time from which the fault acts [s] (inf: no fault).
    fault_fraction : float
        Fraction of the thruster's effectiveness lost.
    """

    factors: dict
    true_params: VehicleParams
    thrust_gain: np.ndarray
    current: np.ndarray
    fault_thruster: int = -1
    fault_time: float = math.inf
    fault_fraction: float = 0.0

    def to_dict(self) -> dict:
        p = self.true_params
        return {"parameter_factors": {k: float(v) for k, v in self.factors.items()},
                "true_parameters": {k: float(getattr(p, k)) for k in COEFFICIENTS},
                "thrust_effectiveness": {t: float(g) for t, g in zip(THRUSTERS, self.thrust_gain, strict=False)},
                "current": [float(c) for c in self.current],
                "current_speed": float(np.hypot(*self.current)),
                "fault": None if self.fault_thruster < 0 else {
                    "thruster": THRUSTERS[self.fault_thruster], "time": float(self.fault_time),
                    "fraction": float(self.fault_fraction)}}


@functools.lru_cache(maxsize=4096)
def seed_children(seed: int, count: int) -> tuple[np.random.SeedSequence, ...]:
    """``SeedSequence(seed).spawn(count)``, kept: every batch of a worker asks for the same seeds'
    streams several times, and spawning costs ~70 us (a child only seeds generators, it is never
    mutated; child j is the same for any count > j)."""
    return tuple(np.random.SeedSequence(int(seed)).spawn(count))


def _stream(seed: int, which: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(seed_children(int(seed), N_STREAMS)[which]))


def _factors(g: np.random.Generator, distribution: str, width: float, k: int) -> np.ndarray:
    if distribution == "uniform":
        return g.uniform(1.0 - width, 1.0 + width, k)
    lo = max(1.0 - 3.0 * width, 0.05)
    return np.clip(g.normal(1.0, width, k), lo, 1.0 + 3.0 * width)


def draw(config: DisturbanceConfig, seed: int, nominal: VehicleParams, duration: float) -> Draws:
    """The once-per-run draws of `config` for `seed` (module docstring; duration [s] for the fault)."""
    c = config
    # a resolved configuration (presets applied) has every draw's setting
    assert (c.uncertainty is not None and c.uncertainty_distribution is not None and c.current_max is not None
            and c.fault_fraction is not None)
    k = len(COEFFICIENTS)
    if c.uncertainty == 0:
        factors, gain = np.ones(k), np.ones(2)
    elif c.uncertainty_distribution == "fixed":
        factors, gain = np.full(k, 1.0 + c.uncertainty), np.ones(2)
    else:
        values = _factors(_stream(seed, PARAMETERS), c.uncertainty_distribution, c.uncertainty, k + 2)
        factors, gain = values[:k], (values[k:] if c.uncertainty_thrust else np.ones(2))
    true = nominal
    if not np.all(factors == 1.0):
        scale = dict(zip(COEFFICIENTS, factors, strict=False))
        true = dataclasses.replace(nominal, name=f"{nominal.name}*uncertain",
                                   **{n: getattr(nominal, n) * f for n, f in scale.items()})
        _check_true(true)
    current = np.array(c.current, dtype=float)
    if c.current_max > 0:
        g = _stream(seed, CURRENT)
        speed, direction = g.uniform(0.0, c.current_max), g.uniform(0.0, 2.0 * math.pi)
        current = current + speed * np.array([math.cos(direction), math.sin(direction)])
    fault = (-1, math.inf, 0.0)
    if c.fault_fraction > 0:
        g = _stream(seed, FAULT)
        thruster = int(g.integers(0, 2))
        t0, t1 = c.fault_window
        fault = (thruster, float(g.uniform(t0, t1) * duration), float(g.uniform(0.0, c.fault_fraction)))
    return Draws(dict(zip(COEFFICIENTS, factors, strict=False)), true, gain, current, *fault)


def _check_true(p: VehicleParams) -> None:
    if not (p.m11 > 0 and p.m22 > 0 and p.m33 > 0):
        raise ConfigError(f"the drawn true plant has a non-positive inertia (m11, m22, m33 = {p.m11:.4g}, "
                          f"{p.m22:.4g}, {p.m33:.4g}); reduce the width", key="disturbance.uncertainty")


# -- the per-update kernels both engines call (the reference loop through the batched wrappers
#    below, the compiled loop, auv_mj/loop/compiled.py, per run): one implementation of each -----------

@njit(cache=True)
def thrust_effectiveness(j, t, gain, fault_thruster, fault_time, fault_fraction):
    """Delivered / commanded thrust of thruster `j` (0 port, 1 starboard) of one run at time `t`:
    its effectiveness `gain`, times 1 - `fault_fraction` from `fault_time` on if it is the run's
    `fault_thruster` (-1: none)."""
    g = gain
    if j == fault_thruster and t >= fault_time - 1e-9:
        g *= 1.0 - fault_fraction
    return g


@njit(cache=True)
def delivered_thrust(g, thrust, t_min, t_max):
    """`thrust` [N] times the effectiveness `g`, within the thruster limits [t_min, t_max] (a thruster
    cannot deliver more than its rated thrust)."""
    return min(max(g * thrust, t_min), t_max)


@njit(cache=True)
def gauss_markov_step(x, sigma, a, w, start):
    """The next value of one axis of the Gauss-Markov current (docs/model.md §6): from the stationary
    distribution N(0, sigma^2) when `start`, else x' = a x + sigma sqrt(1 - a^2) w, with `w` a unit
    normal and a = exp(-T / tau) for the control period T."""
    if start:
        return sigma * w
    return a * x + sigma * math.sqrt(1.0 - a * a) * w


@njit(cache=True)
def effective_thrust(thrust, t, gain, fault_thruster, fault_time, fault_fraction, t_min, t_max, out):
    """Delivered thrust (n, 2) of the commanded (saturated) `thrust` (`thrust_effectiveness`,
    `delivered_thrust` of every run and thruster)."""
    for i in range(thrust.shape[0]):
        for j in range(2):
            g = thrust_effectiveness(j, t, gain[i, j], fault_thruster[i], fault_time[i], fault_fraction[i])
            out[i, j] = delivered_thrust(g, thrust[i, j], t_min, t_max)


@njit(cache=True)
def gauss_markov_update(x, sigma, a, w, start):
    """`gauss_markov_step` of every run (n) and axis (2) of `x` (n, 2), in place."""
    for i in range(x.shape[0]):
        for j in range(2):
            x[i, j] = gauss_markov_step(x[i, j], sigma[i], a[i], w[i, j], start)


class _Blocks:
    """Per-run generators that hand out draws of shape (n, k) for one control period at a time."""

    def __init__(self, generators: list[np.random.Generator], k: int, draw):
        self.gens, self.k, self.draw = generators, k, draw
        self.pos = BLOCK
        self.buf = np.empty((0, 0, 0))

    def block(self) -> np.ndarray:
        """The next `BLOCK` periods at once, (BLOCK, n, k) (the same draws `next` would hand out)."""
        self.pos = BLOCK
        self.next()
        self.pos = BLOCK
        return self.buf

    def next(self) -> np.ndarray:
        if self.pos == BLOCK:
            self.buf = np.empty((BLOCK, len(self.gens), self.k))
            for i, g in enumerate(self.gens):
                self.buf[:, i] = self.draw(g, (BLOCK, self.k))
            self.pos = 0
        out = self.buf[self.pos]
        self.pos += 1
        return out


class Disturbances:
    """The disturbances of `n` runs (one config and seed per run), sampled every `period` seconds.

    Parameters
    ----------
    configs : sequence of DisturbanceConfig (one per run)
    seeds : sequence of int (one per run)
    true_params : sequence of VehicleParams
        Each run's true plant (for the bias forces bias * m_ii).
    period : float
        Control period [s].
    draws : sequence of Draws, optional
        Each run's once-per-run draws (`draw`); they give the constant current and the thruster
        effectiveness and fault. Without them: the configured constant current, ideal thrusters.
    noise : bool
        Draw the measurement noise (False where a navigation filter's sensors replace it: `measure`
        then returns the state; `noise_sigma` stays the configured one). The noise has its own
        stream, so the other draws are the same either way.
    """

    def __init__(self, configs: Sequence[DisturbanceConfig], seeds: Sequence[int],
                 true_params: Sequence[VehicleParams], period: float, draws: Sequence[Draws] | None = None,
                 noise: bool = True):
        self.n = len(configs)
        self.period = float(period)
        cfg = list(configs)
        arr = lambda f: np.array([f(c) for c in cfg], dtype=float)  # noqa: E731
        m = np.array([[p.m11, p.m22, p.m33] for p in true_params])
        self.bias = arr(lambda c: c.bias)[:, None] * m                       # (n, 3) [N, N, N m]
        self.amplitude = arr(lambda c: c.random_amplitude)
        self.frequency = arr(lambda c: c.random_frequency)
        self.gaussian = np.array([c.random_distribution == "gaussian" for c in cfg])
        self.any_gaussian = bool(self.gaussian.any())
        if draws is None:
            self.current0 = np.array([c.current for c in cfg], dtype=float)  # (n, 2)
            self.thrust_gain = np.ones((self.n, 2))
            self.fault_thruster = np.full(self.n, -1, dtype=np.int64)
            self.fault_time = np.full(self.n, np.inf)
            self.fault_fraction = np.zeros(self.n)
        else:
            self.current0 = np.array([d.current for d in draws], dtype=float)
            self.thrust_gain = np.array([d.thrust_gain for d in draws], dtype=float)
            self.fault_thruster = np.array([d.fault_thruster for d in draws], dtype=np.int64)
            self.fault_time = np.array([d.fault_time for d in draws], dtype=float)
            self.fault_fraction = np.array([d.fault_fraction for d in draws], dtype=float)
        self.has_thrust_change = bool((self.thrust_gain != 1.0).any() or (self.fault_thruster >= 0).any())
        self.current_sigma = arr(lambda c: c.current_sigma)
        self.current_a = np.exp(-self.period / arr(lambda c: c.current_tau))
        self.noise_sigma = np.array([c.noise.sigmas for c in cfg])          # (n, 6)
        streams = [seed_children(int(s), N_STREAMS) for s in seeds]
        gens = [[np.random.Generator(np.random.PCG64(ss[j])) for ss in streams] for j in range(3)]
        self._force = _Blocks(gens[FORCE], 1, lambda g, shape: g.random(shape)) if self.amplitude.any() else None
        self._current = (_Blocks(gens[CURRENT_GM], 2, lambda g, shape: g.standard_normal(shape))
                         if self.current_sigma.any() else None)
        self._noise = (_Blocks(gens[NOISE], 6, lambda g, shape: g.standard_normal(shape))
                       if noise and self.noise_sigma.any() else None)
        self._gm = np.zeros((self.n, 2))
        self._gm_started = False
        self.last_delta = np.zeros(self.n)

    @property
    def has_current(self) -> bool:
        return bool(self.current0.any() or self.current_sigma.any())

    def forces(self, t: float) -> np.ndarray:
        """Body-frame disturbance (X, Y, N) held over the control period starting at `t`, (n, 3)."""
        tau = self.bias.copy()
        if self._force is not None:
            u = self._force.next()[:, 0]
            # uniform: delta_d = A u, u ~ U(0,1);  gaussian: |N(0, A)| via the inverse normal CDF of u/2+1/2
            delta = self.amplitude * (np.where(self.gaussian, _half_normal_ppf(u), u) if self.any_gaussian else u)
            self.last_delta = delta
            tau += (delta * np.sin(self.frequency * t))[:, None]
        return tau

    def current(self) -> np.ndarray:
        """Current for the coming control period, (n, 2) [m/s]; advances the Gauss-Markov state."""
        if self._current is None:
            return self.current0
        n = self._current.next()
        # starts in the stationary distribution
        gauss_markov_update(self._gm, self.current_sigma, self.current_a, n, not self._gm_started)
        self._gm_started = True
        return self.current0 + self._gm

    def block_draws(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The random inputs of the next `BLOCK` control periods, for the compiled loop: delta_d
        (BLOCK, n) [N], the current's Gauss-Markov innovations (BLOCK, n, 2) and the noise
        innovations (BLOCK, n, 6) (unit normals); empty arrays for the sources that are off. The
        same numbers, in the same order, as `forces`, `current` and `measure` draw."""
        n = self.n
        delta = np.zeros((0, n))
        if self._force is not None:
            u = self._force.block()[:, :, 0]
            delta = np.where(self.gaussian, self.amplitude * _half_normal_ppf(u), self.amplitude * u)
        gm = self._current.block() if self._current is not None else np.zeros((0, n, 2))
        noise = self._noise.block() if self._noise is not None else np.zeros((0, n, 6))
        return np.ascontiguousarray(delta), np.ascontiguousarray(gm), np.ascontiguousarray(noise)

    def measure(self, state: np.ndarray) -> np.ndarray:
        """What the controller sees: `state` (n, 6) plus the configured noise."""
        if self._noise is None:
            return state
        return state + self.noise_sigma * self._noise.next()

    def thrust(self, thrust: np.ndarray, t: float, t_min: float, t_max: float) -> np.ndarray:
        """The thrust the plant delivers for the commanded (saturated) `thrust` (n, 2) at time `t`."""
        if not self.has_thrust_change:
            return thrust
        out = np.empty_like(thrust)
        effective_thrust(thrust, float(t), self.thrust_gain, self.fault_thruster, self.fault_time,
                         self.fault_fraction, float(t_min), float(t_max), out)
        return out


def _half_normal_ppf(u: np.ndarray) -> np.ndarray:
    """Quantile of |N(0, 1)| at u in [0, 1): sqrt(2) erfinv(u)."""
    from scipy.special import erfinv

    return math.sqrt(2.0) * erfinv(np.clip(u, 0.0, 1.0 - 1e-16))

