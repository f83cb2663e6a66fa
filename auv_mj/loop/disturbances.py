"""Disturbances, parameter uncertainty and measurement noise, seeded and composable.

Each run draws from its own seeded generators (``numpy.random.SeedSequence(seed).spawn(3)``: one
stream each for the random force, the current and the noise), so a run's numbers do not depend on
which other runs share its batch, and switching one source on does not change the others' draws.
Draws are made in blocks of `BLOCK` control periods per run (not per step), which keeps a batch
fast without changing the sequences.

Sources (a scenario's ``[disturbance]`` table; all default to off):

uncertainty
    The true plant's inertias and damping are the nominal ones times ``1 + uncertainty`` (the paper's
    "+20 %" is 0.2); the controllers keep the nominal model (`VehicleParams.scaled`).
bias, random_amplitude, random_frequency, random_distribution
    Body-frame forces of the paper (§4; docs/model.md §3.8 item 22):
    ``tau_E,i = bias * m_ii,true + delta_d(t) sin(random_frequency * t)`` for surge, sway and yaw,
    with ``delta_d ~ U(0, random_amplitude)`` drawn once per control period and shared by the three
    axes (MATLAB's ``0.0707*rand(1, length(t))``, which the paper calls Gaussian; ``"gaussian"``
    draws ``|N(0, random_amplitude)|`` instead). The paper's values: bias = 0.1 m/s^2 (a 25.8 N
    surge, 31.8 N sway and 9.6 N m yaw bias on the +20 % plant), random_amplitude = 0.0707 N.
current, current_sigma, current_tau
    Inertial-frame ocean current: a constant (V_x, V_y) plus, per component, a first-order
    Gauss-Markov process with stationary standard deviation `current_sigma` and correlation time
    `current_tau`, sampled exactly at the control period:
    ``w_{k+1} = a w_k + current_sigma sqrt(1 - a^2) n_k``, ``a = exp(-T / current_tau)``.
noise
    Zero-mean Gaussian noise on what the controller measures, per state: position [m], heading
    [rad], velocity (u, v) [m/s] and yaw_rate [rad/s], drawn once per control period.
preset = "paper"
    Shorthand for the paper's set: uncertainty 0.2, bias 0.1, random_amplitude 0.0707 (fields
    given explicitly win).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from auv_mj.config import check_range
from auv_mj.errors import ConfigError
from auv_mj.physics.vehicle import VehicleParams

__all__ = ["NoiseConfig", "DisturbanceConfig", "Disturbances", "PAPER", "BLOCK"]

BLOCK = 512  # control periods drawn at a time per run and stream
PAPER = {"uncertainty": 0.2, "bias": 0.1, "random_amplitude": 0.0707}


@dataclass(frozen=True)
class NoiseConfig:
    """Standard deviations of the measurement noise (0 = exact measurement)."""

    position: float = 0.0   # [m], on x and y
    heading: float = 0.0    # [rad]
    velocity: float = 0.0   # [m/s], on u and v
    yaw_rate: float = 0.0   # [rad/s]

    def __post_init__(self):
        for name, hi in (("position", 100.0), ("heading", 1.0), ("velocity", 10.0), ("yaw_rate", 10.0)):
            check_range(f"disturbance.noise.{name}", getattr(self, name), 0.0, hi)

    @property
    def sigmas(self) -> np.ndarray:
        return np.array([self.position, self.position, self.heading, self.velocity, self.velocity, self.yaw_rate])


@dataclass(frozen=True)
class DisturbanceConfig:
    """See the module docstring for each field's meaning and units."""

    preset: str = "none"
    uncertainty: float | None = None          # relative change of the true plant [-]
    bias: float | None = None                 # bias acceleration [m/s^2]
    random_amplitude: float | None = None     # delta_d upper bound [N] / std for gaussian
    random_frequency: float = 0.01            # [rad/s]
    random_distribution: str = "uniform"
    current: tuple[float, float] = (0.0, 0.0)  # [m/s], inertial frame
    current_sigma: float = 0.0                # [m/s]
    current_tau: float = 300.0                # [s]
    noise: NoiseConfig = field(default_factory=NoiseConfig)

    def __post_init__(self):
        if self.preset not in ("none", "paper"):
            raise ConfigError(f"must be 'none' or 'paper' (got {self.preset!r})", key="disturbance.preset")
        base = PAPER if self.preset == "paper" else {"uncertainty": 0.0, "bias": 0.0, "random_amplitude": 0.0}
        for name, value in base.items():  # resolve the preset into explicit numbers
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)
        check_range("disturbance.uncertainty", self.uncertainty, -0.9, 5.0)
        check_range("disturbance.bias", self.bias, -2.0, 2.0, unit="m/s^2")
        check_range("disturbance.random_amplitude", self.random_amplitude, 0.0, 1e4, unit="N")
        check_range("disturbance.random_frequency", self.random_frequency, 0.0, 1e3, unit="rad/s")
        if self.random_distribution not in ("uniform", "gaussian"):
            raise ConfigError(f"must be 'uniform' or 'gaussian' (got {self.random_distribution!r})",
                              key="disturbance.random_distribution")
        for i, c in enumerate(self.current):
            check_range(f"disturbance.current[{i}]", c, -5.0, 5.0, unit="m/s")
        check_range("disturbance.current_sigma", self.current_sigma, 0.0, 5.0, unit="m/s")
        check_range("disturbance.current_tau", self.current_tau, 0.0, 1e6, lo_open=True, unit="s")

    def true_params(self, nominal: VehicleParams) -> VehicleParams:
        """The plant the run simulates: the nominal vehicle with the uncertainty applied."""
        return nominal if self.uncertainty == 0 else nominal.scaled(1.0 + self.uncertainty)


class _Blocks:
    """Per-run generators that hand out draws of shape (n, k) for one control period at a time."""

    def __init__(self, generators: list[np.random.Generator], k: int, draw):
        self.gens, self.k, self.draw = generators, k, draw
        self.pos = BLOCK
        self.buf = None

    def block(self) -> np.ndarray:
        """The next `BLOCK` periods at once, (BLOCK, n, k) (the same draws `next` would hand out)."""
        self.pos = BLOCK
        self.next()
        self.pos = BLOCK
        return self.buf

    def next(self) -> np.ndarray:
        if self.pos == BLOCK:
            self.buf = np.stack([self.draw(g, (BLOCK, self.k)) for g in self.gens], axis=1)  # (BLOCK, n, k)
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
    """

    def __init__(self, configs: Sequence[DisturbanceConfig], seeds: Sequence[int],
                 true_params: Sequence[VehicleParams], period: float):
        self.n = len(configs)
        self.period = float(period)
        cfg = list(configs)
        arr = lambda f: np.array([f(c) for c in cfg], dtype=float)  # noqa: E731
        m = np.array([[p.m11, p.m22, p.m33] for p in true_params])
        self.bias = arr(lambda c: c.bias)[:, None] * m                       # (n, 3) [N, N, N m]
        self.amplitude = arr(lambda c: c.random_amplitude)
        self.frequency = arr(lambda c: c.random_frequency)
        self.gaussian = np.array([c.random_distribution == "gaussian" for c in cfg])
        self.current0 = np.array([c.current for c in cfg], dtype=float)      # (n, 2)
        self.current_sigma = arr(lambda c: c.current_sigma)
        self.current_a = np.exp(-self.period / arr(lambda c: c.current_tau))
        self.noise_sigma = np.array([c.noise.sigmas for c in cfg])          # (n, 6)
        streams = [np.random.SeedSequence(int(s)).spawn(3) for s in seeds]
        gens = [[np.random.Generator(np.random.PCG64(ss[j])) for ss in streams] for j in range(3)]
        self._force = _Blocks(gens[0], 1, lambda g, shape: g.random(shape)) if self.amplitude.any() else None
        self._current = (_Blocks(gens[1], 2, lambda g, shape: g.standard_normal(shape))
                         if self.current_sigma.any() else None)
        self._noise = _Blocks(gens[2], 6, lambda g, shape: g.standard_normal(shape)) if self.noise_sigma.any() else None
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
            delta = np.where(self.gaussian, self.amplitude * _half_normal_ppf(u), self.amplitude * u)
            self.last_delta = delta
            tau += (delta * np.sin(self.frequency * t))[:, None]
        return tau

    def current(self) -> np.ndarray:
        """Current for the coming control period, (n, 2) [m/s]; advances the Gauss-Markov state."""
        if self._current is None:
            return self.current0
        n = self._current.next()
        if not self._gm_started:  # start in the stationary distribution
            self._gm = self.current_sigma[:, None] * n
            self._gm_started = True
        else:
            a = self.current_a[:, None]
            self._gm = a * self._gm + self.current_sigma[:, None] * np.sqrt(1.0 - a**2) * n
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


def _half_normal_ppf(u: np.ndarray) -> np.ndarray:
    """Quantile of |N(0, 1)| at u in [0, 1): sqrt(2) erfinv(u)."""
    from scipy.special import erfinv

    return math.sqrt(2.0) * erfinv(np.clip(u, 0.0, 1.0 - 1e-16))

