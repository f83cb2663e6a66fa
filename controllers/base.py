"""The controller interface: a heading law behind a shared surge loop (docs/model.md §3.7).

The twin-thruster hull has two inputs, the surge force F_u and the yaw moment N; sway is reached
only through heading. Every controller therefore has the same structure, and only the heading law
differs:

    surge (shared, feedback linearisation + PI)     F_u = m11 (u_d_dot - k_p e_u - k_i int e_u - f_u_hat)
    heading (PD, SMC, TSMC, STA-SOSMC, ...)          N   = heading_law(LAW_INPUT, gains, states)

with the heading error ``e = wrap(psi - psi_d)`` (actual minus desired, docs/conventions.md),
``e_dot = r - r_d`` and ``e_u = u - u_d``. The "hats" are the controller's *nominal* model
(`auv_mj.physics.dynamics.PARAMS`, the one packed nominal model), which differs from the simulated
plant under parameter uncertainty:

    f_u_hat = (m22 v r - X_u u - X_uu u|u|) / m11              surge:  u_dot = f_u + F_u / m11
    f_r_hat = ((m11 - m22) u v - N_r r - N_rr r|r|) / m33      yaw:    r_dot = f_r + N / m33

**What a heading law receives** is declared once, in `LAW_INPUT`, and computed once, in
`law_inputs`: adding an input for a new law means adding a field there (and its formula in
`law_inputs`); no other kernel changes.

**A heading law** is a `HeadingLaw` subclass (name, gains with ranges, integrator states) and a
per-run Numba kernel

    kernel(inp, g, st, rate) -> (N, sigma)

reading `inp` by `LAW_INPUT` and its gains `g` by its own gain layout (`HeadingLaw.gain_layout`,
declared by its GAINS and OPTIONS dicts), writing the time derivatives of its states `st` into
`rate`; sigma is the law's sliding variable (NaN if none). Laws are registered in
`controllers.registry`.

Each law keeps its states (integrators) and advances them in two phases, so that they can be
frozen while a thruster saturates (anti-windup by conditional integration; the autopilot,
`auv_mj.loop.autopilot`, does this):

    N, sigma = kernel(...)                      # from the current states; writes the derivatives
    st += T * rate   unless saturated           # commit

The states start from `HeadingLaw.initial_states` (zeros unless a law says otherwise).

**What a law shows of itself**: the heading-law columns of ``trajectory.csv`` and of the recording
are declared once, in `LAW_LOG` (units in `auv_mj.io.schema.COLUMNS`); a law maps its states onto
them by name in `HeadingLaw.LOGGED` (state -> column), and a column that no state of the running
law maps to is NaN. The log shows each state as the update used it (before that update's commit).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numba import njit

from auv_mj.config import check_range
from auv_mj.errors import ConfigError
from auv_mj.guidance.laws import OUTPUT, wrap
from auv_mj.layout import Layout
from auv_mj.physics.dynamics import STATE, P

_X = STATE.index   # the measured state (x, y, psi, u, v, r) by name

__all__ = ["Gain", "HeadingLaw", "SurgeConfig", "LAW_INPUT", "LAW_LOG", "SURGE_GAINS", "SURGE_SEARCH", "law_inputs",
           "surge_force", "sig", "switching"]

#: what every heading law's kernel receives (one row per run): heading error e = wrap(psi - psi_d)
#: [rad], its rate e_dot = r - r_d [rad/s], psi_d_ddot = r_d_dot [rad/s^2], the nominal yaw drift
#: f_r_hat [rad/s^2] and the nominal yaw inertia m33_hat [kg m^2]
LAW_INPUT = Layout("heading_law_input", ("e", "e_dot", "r_d_dot", "f_r", "m33"))
#: the heading-law internals logged per update (trajectory.csv, the recording's controller plots), what
#: `HeadingLaw.LOGGED` maps a law's states onto: the integral of the heading error int e dt [rad s],
#: the super-twisting integral state w [rad/s^2], the adaptive uncertainty estimate tau_hat [rad/s^2]
#: and the adaptive gain (STA-SOSMC: alpha, the super-twisting root gain [rad^0.5/s^1.5])
LAW_LOG = Layout("heading_law_log", ("int_e_psi", "sta_w", "tau_hat", "adaptive_gain"))
#: gains of the shared surge loop, one row per run
SURGE_GAINS = Layout("surge_gains", ("k_p", "k_i"))
#: search ranges of the surge gains when tuned (``--params surge.k_p``): [1/s], [1/s^2]
SURGE_SEARCH: dict[str, tuple[float, float]] = {"k_p": (0.1, 5.0), "k_i": (0.0, 1.0)}
_I, _R, _SG = LAW_INPUT.index, OUTPUT.index, SURGE_GAINS.index


@dataclass(frozen=True)
class Gain:
    """One gain or option: default value, unit, allowed range [lo, hi] and what it does; for tuning
    (`auv_mj.tuning.problem`), its search range (None: not tunable) and whether it is one of the
    law's default decision variables (`tuned`: 0 = no, k >= 1 = the k-th of them)."""

    default: float
    unit: str
    lo: float
    hi: float
    doc: str
    search: tuple[float, float] | None = None
    tuned: int = 0


def gain_layout(name: str, gains: Mapping[str, Gain], options: Mapping[str, Gain] = {}) -> Layout:
    """The packed gain row of a law: its GAINS, then its OPTIONS, in declaration order."""
    return Layout(f"{name}.gains", (*gains, *options))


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


@njit(cache=True, inline="always")
def law_inputs(meas, ref, nom, inp):
    """Fill `inp` (`LAW_INPUT`) for the measured state `meas` (6,) and the guidance output `ref`
    (`OUTPUT` row); returns the nominal surge drift f_u_hat [m/s^2] for the surge loop."""
    m11, m22, m33 = nom[P.m11], nom[P.m22], nom[P.m33]
    u, v, r = meas[_X.u], meas[_X.v], meas[_X.r]
    inp[_I.e] = wrap(meas[_X.psi] - ref[_R.psi_d])
    inp[_I.e_dot] = r - ref[_R.r_d]
    inp[_I.r_d_dot] = ref[_R.r_d_dot]
    inp[_I.f_r] = ((m11 - m22) * u * v - nom[P.N_r] * r - nom[P.N_rr] * r * abs(r)) / m33
    inp[_I.m33] = m33
    return (m22 * v * r - nom[P.X_u] * u - nom[P.X_uu] * u * abs(u)) / m11


@njit(cache=True, inline="always")
def surge_force(u, ref, f_u, m11, g, integral):
    """The shared surge loop (`SurgeConfig`): returns (F_u [N], d/dt of int e_u [m/s])."""
    e_u = u - ref[_R.u_d]
    return m11 * (ref[_R.u_d_dot] - g[_SG.k_p] * e_u - g[_SG.k_i] * integral - f_u), e_u


class HeadingLaw:
    """A heading control law: yaw moment N [N m] from `LAW_INPUT`, its gains and its states.

    A subclass sets `name`, `title`, `GAINS` (tuned gains), `OPTIONS` (switches), `STATES`
    (integrator names), `LOGGED` (which states the log shows, as which `LAW_LOG` column) and `kernel`
    (see the module docstring), and is registered with `controllers.registry.register`. Its gain
    row is laid out by `gain_layout()` (GAINS then OPTIONS); its states start at `initial_states`.
    """

    name: ClassVar[str]
    title: ClassVar[str]
    GAINS: ClassVar[dict[str, Gain]] = {}
    OPTIONS: ClassVar[dict[str, Gain]] = {}
    STATES: ClassVar[tuple[str, ...]] = ()
    #: state name -> `LAW_LOG` column that shows it in trajectory.csv and the recording
    LOGGED: ClassVar[dict[str, str]] = {}
    kernel: ClassVar[Any] = None
    #: the layouts, made once per law class (each one builds a namedtuple class)
    _gain_layout: ClassVar[Layout | None] = None
    _state_layout: ClassVar[Layout | None] = None

    @classmethod
    def gain_layout(cls) -> Layout:
        cached = cls.__dict__.get("_gain_layout")
        if cached is None:
            cached = gain_layout(cls.name, cls.GAINS, cls.OPTIONS)
            cls._gain_layout = cached
        return cached

    @classmethod
    def state_layout(cls) -> Layout:
        """The law's integrator states (at least one column, so that every law has a state row)."""
        cached = cls.__dict__.get("_state_layout")
        if cached is None:
            cached = Layout(f"{cls.name}.states", cls.STATES or ("unused",))
            cls._state_layout = cached
        return cached

    @classmethod
    def initial_states(cls, gains: np.ndarray) -> np.ndarray:
        """(n, state_layout().size) states at the start of a run for the packed gain rows `gains`
        (n, gain_layout().size): zeros; a law whose states start elsewhere overrides this."""
        return np.zeros((np.shape(gains)[0], cls.state_layout().size))

    @classmethod
    def log_map(cls) -> np.ndarray:
        """For each state (`state_layout()` order) the `LAW_LOG` column that shows it, -1 for none
        (int64; the compiled log reads it, `auv_mj.loop.run_log.record_row`)."""
        states = cls.state_layout()
        unknown = sorted(set(cls.LOGGED) - set(states.fields))
        bad = sorted(set(cls.LOGGED.values()) - set(LAW_LOG.fields))
        if unknown or bad or len(set(cls.LOGGED.values())) != len(cls.LOGGED):
            raise ValueError(f"{cls.__name__}.LOGGED maps states {list(cls.LOGGED)} to columns "
                             f"{list(cls.LOGGED.values())}: the states must be among {list(states.fields)}, the "
                             f"columns distinct and among {list(LAW_LOG.fields)}")
        return np.array([LAW_LOG.col(cls.LOGGED[f]) if f in cls.LOGGED else -1 for f in states.fields],
                        dtype=np.int64)

    @classmethod
    def search_space(cls) -> dict[str, tuple[float, float]]:
        """Search range of every tunable gain and option, in declaration order."""
        return {k: g.search for k, g in {**cls.GAINS, **cls.OPTIONS}.items() if g.search is not None}

    @classmethod
    def default_params(cls) -> tuple[str, ...]:
        """The default decision variables of tuning (gains declared with ``tuned = k``, by k)."""
        tuned = sorted((g.tuned, k) for k, g in {**cls.GAINS, **cls.OPTIONS}.items() if g.tuned)
        return tuple(k for _, k in tuned)

    @classmethod
    def defaults(cls) -> dict[str, float]:
        return {k: g.default for k, g in {**cls.GAINS, **cls.OPTIONS}.items()}

    @classmethod
    def pack_gains(cls, gains: Sequence[Mapping[str, float]]) -> np.ndarray:
        """(n, gain_layout().size) rows of n complete gain dicts."""
        return cls.gain_layout().pack_rows(gains)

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

    def vector(self) -> np.ndarray:
        return SURGE_GAINS.pack({f: getattr(self, f) for f in SURGE_GAINS.fields})
