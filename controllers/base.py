"""The controller interface: a heading law behind a shared surge loop (docs/model.md §3.7).

The twin-thruster hull has two inputs, the surge force F_u and the yaw moment N; sway is reached
only through heading. Every controller therefore has the same structure, and only the heading law
differs:

    surge (shared, feedback linearisation + PI)     F_u = m11 (u_d_dot - k_p e_u - k_i int e_u - f_u_hat)
    heading (PD, SMC, TSMC, STA-SOSMC, ...)          N   = heading_law(e, e_dot, references)

with the heading error ``e = wrap(psi - psi_d)`` (actual minus desired, docs/conventions.md),
``e_dot = r - r_d`` and ``e_u = u - u_d``. The "hats" are the controller's *nominal* model, which
differs from the simulated plant under parameter uncertainty:

    f_u_hat = (m22 v r - X_u u - X_uu u|u|) / m11              surge:  u_dot = f_u + F_u / m11
    f_r_hat = ((m11 - m22) u v - N_r r - N_rr r|r|) / m33      yaw:    r_dot = f_r + N / m33

Everything is vectorised over ``n`` runs: gains are ``(n,)`` columns, so one batch can hold many
gain sets (tuning) or seeds (Monte Carlo). The laws' arithmetic is compiled with Numba (a kernel per
law, written per run as scalar formulas).

Each law keeps its own states (integrators) and updates them in two phases, so that they can be
frozen while a thruster saturates (anti-windup by conditional integration):

    N, sigma = law.output(...)      # from the current states; stores the state derivatives
    law.commit(frozen)              # states += T * derivatives, except where `frozen`
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from auv_mj.config import check_range
from auv_mj.errors import ConfigError
from auv_mj.guidance.laws import GuidanceOutput, wrap
from auv_mj.physics.vehicle import VehicleParams

__all__ = ["Gain", "HeadingLaw", "SurgeConfig", "SurgeLoop", "Controller", "nominal_vector", "sig", "switching"]

# nominal-model vector read by the kernels
NOMINAL = ("m11", "m22", "m33", "X_u", "X_uu", "Y_v", "Y_vv", "N_r", "N_rr")


def nominal_vector(p: VehicleParams) -> np.ndarray:
    return np.array([getattr(p, k) for k in NOMINAL], dtype=float)


@dataclass(frozen=True)
class Gain:
    """One gain or option: default value, unit, allowed range [lo, hi] and what it does."""

    default: float
    unit: str
    lo: float
    hi: float
    doc: str


@njit(cache=True)
def sig(x, a):
    """sig^a(x) = |x|^a sign(x), the signed power of sliding-mode laws."""
    return np.sign(x) * np.abs(x) ** a


@njit(cache=True)
def switching(s, phi):
    """sat(s / phi) inside a boundary layer of width phi > 0, sign(s) for phi = 0 (Slotine & Li §7.2)."""
    if phi > 0.0:
        return min(max(s / phi, -1.0), 1.0)
    return math.copysign(1.0, s) if s != 0.0 else 0.0


@njit(cache=True)
def _errors(meas, psi_d, r_d, nom, e, e_dot, f_u, f_r):
    """Heading error (wrapped), its rate, and the nominal f_u_hat, f_r_hat (module docstring)."""
    m11, m22, m33, X_u, X_uu, N_r, N_rr = nom[0], nom[1], nom[2], nom[3], nom[4], nom[7], nom[8]
    for i in range(meas.shape[0]):
        u, v, r = meas[i, 3], meas[i, 4], meas[i, 5]
        e[i] = wrap(meas[i, 2] - psi_d[i])
        e_dot[i] = r - r_d[i]
        f_u[i] = (m22 * v * r - X_u * u - X_uu * u * abs(u)) / m11
        f_r[i] = ((m11 - m22) * u * v - N_r * r - N_rr * r * abs(r)) / m33


@njit(cache=True)
def _commit(states, rates, frozen, period):
    for i in range(states.shape[0]):
        if not frozen[i]:
            for j in range(states.shape[1]):
                states[i, j] += period * rates[i, j]


class HeadingLaw:
    """A heading control law: yaw moment N [N m] from the heading error and the references.

    A subclass sets `name`, `title`, `GAINS` (tuned gains), `OPTIONS` (switches), `STATES`
    (integrator names) and `kernel`, a Numba function

        kernel(e, e_dot, r_d_dot, f_r, m33, gains, states, rates, N, sigma, period)

    that writes N and sigma (NaN where the law has no sliding variable) and the state derivatives
    `rates`, for every run; `gains` is (n, len(GAINS) + len(OPTIONS)) in declaration order, `states`
    and `rates` are (n, len(STATES)).

    Parameters
    ----------
    gains : mapping of gain name -> (n,) array (all of GAINS and OPTIONS)
    nominal : VehicleParams
    n : int
    period : float
        Control period [s].
    """

    name: ClassVar[str]
    title: ClassVar[str]
    GAINS: ClassVar[dict[str, Gain]] = {}
    OPTIONS: ClassVar[dict[str, Gain]] = {}
    STATES: ClassVar[tuple[str, ...]] = ()
    kernel: ClassVar = None

    def __init__(self, gains: Mapping[str, np.ndarray], nominal: VehicleParams, n: int, period: float):
        names = list(self.GAINS) + list(self.OPTIONS)
        missing = set(names) - set(gains)
        if missing:
            raise ValueError(f"{self.name}: missing gains {sorted(missing)}")
        self.n, self.period, self.p = int(n), float(period), nominal
        self.gains = np.ascontiguousarray(
            np.column_stack([np.broadcast_to(np.asarray(gains[k], float), (self.n,)) for k in names]))
        self.reset()

    def reset(self) -> None:
        self.states = np.zeros((self.n, max(len(self.STATES), 1)))
        self.rates = np.zeros_like(self.states)

    def gain(self, name: str) -> np.ndarray:
        return self.gains[:, (list(self.GAINS) + list(self.OPTIONS)).index(name)]

    def state(self, name: str) -> np.ndarray:
        return self.states[:, self.STATES.index(name)]

    @classmethod
    def defaults(cls) -> dict[str, float]:
        return {k: g.default for k, g in {**cls.GAINS, **cls.OPTIONS}.items()}

    @classmethod
    def validate_gains(cls, gains: Mapping[str, float], prefix: str = "controller.gains") -> dict[str, float]:
        """Defaults completed with `gains`; unknown names and out-of-range values are ConfigErrors."""
        spec = {**cls.GAINS, **cls.OPTIONS}
        unknown = sorted(set(gains) - set(spec))
        if unknown:
            raise ConfigError(f"unknown gain{'s' if len(unknown) > 1 else ''} {', '.join(unknown)} for "
                              f"controller '{cls.name}' (allowed: {', '.join(spec)})", key=prefix)
        out = cls.defaults()
        for k, v in gains.items():
            check_range(f"{prefix}.{k}", v, spec[k].lo, spec[k].hi, unit=spec[k].unit)
            out[k] = float(v)
        return out

    def output(self, e, e_dot, ref: GuidanceOutput, f_r) -> tuple[np.ndarray, np.ndarray]:
        N = np.empty(self.n)
        sigma = np.empty(self.n)
        type(self).kernel(e, e_dot, ref.r_d_dot, f_r, self.p.m33, self.gains, self.states, self.rates,
                          N, sigma, self.period)
        return N, sigma

    def commit(self, frozen: np.ndarray) -> None:
        _commit(self.states, self.rates, frozen, self.period)


@dataclass(frozen=True)
class SurgeConfig:
    """Gains of the shared surge loop (a scenario's ``[controller.surge]`` table).

    F_u = m11 (u_d_dot - k_p e_u - k_i int e_u) - m11 f_u_hat,  e_u = u - u_d: feedback
    linearisation with the nominal model plus PI on the speed error (first-order error dynamics of
    rate k_p, integral action against unmodelled surge forces).
    """

    k_p: float = 1.0   # [1/s]
    k_i: float = 0.1   # [1/s^2]

    def __post_init__(self):
        check_range("controller.surge.k_p", self.k_p, 0.0, 100.0, unit="1/s")
        check_range("controller.surge.k_i", self.k_i, 0.0, 100.0, unit="1/s^2")


@njit(cache=True)
def _surge_kernel(u, u_d, u_d_dot, f_u, m11, k_p, k_i, integ, rate, F_u):
    for i in range(u.shape[0]):
        e_u = u[i] - u_d[i]
        rate[i, 0] = e_u
        F_u[i] = m11 * (u_d_dot[i] - k_p[i] * e_u - k_i[i] * integ[i, 0] - f_u[i])


class SurgeLoop:
    """The surge-speed loop shared by all controllers (see `SurgeConfig`)."""

    def __init__(self, config: SurgeConfig | list[SurgeConfig], nominal: VehicleParams, n: int, period: float):
        cfgs = config if isinstance(config, list) else [config] * n
        self.k_p = np.array([c.k_p for c in cfgs], dtype=float)
        self.k_i = np.array([c.k_i for c in cfgs], dtype=float)
        self.n, self.period, self.p = int(n), float(period), nominal
        self.reset()

    def reset(self) -> None:
        self.states = np.zeros((self.n, 1))   # int e_u [m]
        self.rates = np.zeros((self.n, 1))

    def output(self, u, u_d, u_d_dot, f_u) -> np.ndarray:
        F_u = np.empty(self.n)
        _surge_kernel(u, u_d, u_d_dot, f_u, self.p.m11, self.k_p, self.k_i, self.states, self.rates, F_u)
        return F_u

    def commit(self, frozen: np.ndarray) -> None:
        _commit(self.states, self.rates, frozen, self.period)


class Controller:
    """A complete controller: the shared surge loop plus one heading law."""

    def __init__(self, law: HeadingLaw, surge: SurgeLoop):
        self.law, self.surge = law, surge
        self._nom = nominal_vector(law.p)
        n = law.n
        self._e, self._e_dot, self._f_u, self._f_r = (np.empty(n) for _ in range(4))

    @property
    def name(self) -> str:
        return self.law.name

    def reset(self) -> None:
        self.law.reset()
        self.surge.reset()

    def command(self, ref: GuidanceOutput, meas: np.ndarray):
        """(F_u, N, sigma, e) for the guidance output and the measured state (n, 6)."""
        e, e_dot, f_u, f_r = self._e, self._e_dot, self._f_u, self._f_r
        _errors(np.ascontiguousarray(meas), ref.psi_d, ref.r_d, self._nom, e, e_dot, f_u, f_r)
        N, sigma = self.law.output(e, e_dot, ref, f_r)
        F_u = self.surge.output(np.ascontiguousarray(meas[:, 3]), ref.u_d, ref.u_d_dot, f_u)
        return F_u, N, sigma, e.copy()

    def commit(self, saturated: np.ndarray) -> None:
        """Advance the integrators; anti-windup: runs whose thrusters saturated are frozen."""
        self.law.commit(saturated)
        self.surge.commit(saturated)
