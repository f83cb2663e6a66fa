"""Path-following guidance: a Serret-Frenet virtual target and the heading it asks for.

All laws share the **virtual target** of Lapierre & Soetanto (2007), docs/model.md §2.1: a
point p(s) on the path that moves with

    s_dot = U cos(psi_tilde) + k_s s1                                  (target law; k_s > 0)

where, in the path frame at the target (docs/conventions.md),

    [s1, y1] = R(psi_F)^T (p_vehicle - p(s))      s1 along-track, y1 cross-track (+ = left)
    U = sqrt(u^2 + v^2),  beta = atan2(v, u),  psi_tilde = psi + beta - psi_F   (paper eq. 12)
    s1_dot = -s_dot (1 - c_c y1) + U cos(psi_tilde)                  (paper eq. 13, typo-fixed)
    y1_dot = -c_c s_dot s1 + U sin(psi_tilde)                         (paper eq. 14)

so the along-track error is driven to zero (s1_dot = -k_s s1 + c_c s_dot y1) and the steering
problem is the cross-track error y1.


The laws differ in the desired heading psi_d (the paper regulates heading, eqs. 9-12):

``serret-frenet`` (default, Lapierre-Soetanto approach angle, heading form)
    psi_d = psi_F - beta + delta(y1),   delta = -theta_a tanh(k_delta y1)
``los`` (Fossen 2021 §12.4; Breivik-Fossen for curved paths, lookahead Delta)
    psi_d = psi_F - beta - atan(y1 / Delta)          (``sideslip = false`` drops the -beta)
``ilos`` (Borhaug, Pavlov & Pettersen 2008; Fossen 2021 eq. 12.110)
    psi_d = psi_F - atan((y1 + kappa y_int) / Delta),  y_int_dot = Delta y1 / (Delta^2 + (y1 + kappa y_int)^2)
``alos`` (Fossen 2023, IEEE TCST 31(6))
    psi_d = psi_F - beta_hat - atan(y1 / Delta),  beta_hat_dot = gamma Delta y1 / sqrt(Delta^2 + y1^2)

ILOS and ALOS estimate the sideslip instead of measuring it (they do not subtract beta).

The virtual target is integrated in arc length s (explicit Euler over the control period), and
the path is read from its `PathTable` (cubic Hermite in s, error < 1e-9 m).

Reference derivatives for the heading controllers: r_d = psi_d_dot is analytic,

    r_d = c_c s_dot + delta'(y1) y1_dot - beta_dot        (+ the integrator terms of ILOS/ALOS)

with beta_dot = (u v_dot - v u_dot) / U^2 from the controller's *nominal* model and the last surge
force (only with ``sideslip_rate = true``; see `GuidanceConfig`); psi_d_ddot is a filtered ("dirty")
derivative of r_d with time constant `derivative_filter`.

Angles: psi_F is continuous along the path (unwrapped), beta is in (-pi, pi], delta and the LOS
terms are bounded, so psi_d is continuous; heading errors are wrapped by the controllers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from auv_mj.errors import ConfigError
from auv_mj.guidance.path_table import PathTable, lookup, path_frame
from auv_mj.physics.vehicle import VehicleParams

__all__ = ["GuidanceConfig", "GuidanceOutput", "Guidance", "LAWS", "wrap_angle", "OUTPUTS"]

LAWS = ("serret-frenet", "los", "ilos", "alos")
MIN_SPEED = 0.05  # below this speed [m/s] the sideslip is undefined and taken as 0


def wrap_angle(a):
    """Wrap to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a), 2.0 * np.pi)


@dataclass(frozen=True)
class GuidanceConfig:
    """Parameters of the guidance law (a scenario's ``[guidance]`` table).

    Attributes
    ----------
    law : {"serret-frenet", "los", "ilos", "alos"}
    speed : float
        Surge speed set-point U_d [m/s] (constant, as in the paper).
    k_s : float
        Virtual-target gain k_s [1/s] (Lapierre's k_1): along-track error decays at this rate.
    approach_angle : float
        theta_a in (0, pi/2] [rad]: the largest heading offset used to approach the path.
    k_delta : float
        Approach-angle slope k_delta [1/m]: delta = -theta_a tanh(k_delta y1).
    lookahead : float
        LOS lookahead distance Delta [m] (los, ilos, alos); default 4 m, two hull lengths.
    ilos_kappa : float
        ILOS integral gain kappa (dimensionless); default 1.
    alos_gamma : float
        ALOS adaptation gain gamma [1/s]; default 0.05.

        Why these defaults (docs/model.md §2.2): on a curved path the sideslip the integrator must
        learn varies with the curvature; linearised, the cross-track error it leaves is about
        (Delta^2/kappa) beta_dot / U for ILOS and beta_dot / gamma for ALOS. The former defaults
        (Delta = 8 m, kappa = 0.5, gamma = 0.002) left 0.05-0.12 m RMS on the built-in paths (0.17
        and 0.32 m with the paper's disturbances); Delta = 4 m, kappa = 1, gamma = 0.05 bring every
        built-in path and controller below ~0.015 m after the first 100 s, with a factor 2 of
        margin: kappa = 2 or gamma = 0.1 destabilise the PD heading loop.
    sideslip : bool
        Subtract the measured sideslip beta from psi_d (serret-frenet, los).
    sideslip_rate : bool
        Also subtract beta_dot from r_d. Off by default: beta_dot depends on the yaw rate through the
        sway dynamics (v_dot ~ -(m11/m22) u r), so feeding it forward cancels ~80 % of the yaw-rate
        feedback of every heading law and destabilises the sampled loop; beta itself varies slowly
        (sway time constant m22/Y_v = 2.7 s).
    derivative_filter : float
        Time constant of the dirty derivative that gives psi_d_ddot [s].
    """

    law: str = "serret-frenet"
    speed: float = 1.0
    k_s: float = 0.5
    approach_angle: float = 0.8
    k_delta: float = 0.2
    lookahead: float = 4.0
    ilos_kappa: float = 1.0
    alos_gamma: float = 0.05
    sideslip: bool = True
    sideslip_rate: bool = False
    derivative_filter: float = 0.5

    def __post_init__(self):
        checks = [
            ("law", self.law in LAWS, f"one of {', '.join(LAWS)}"),
            ("speed", 0 < self.speed <= 5, "in (0, 5] m/s"),
            ("k_s", 0 < self.k_s <= 10, "in (0, 10] 1/s"),
            ("approach_angle", 0 < self.approach_angle <= np.pi / 2, "in (0, pi/2] rad"),
            ("k_delta", 0 < self.k_delta <= 10, "in (0, 10] 1/m"),
            ("lookahead", 0 < self.lookahead <= 1000, "in (0, 1000] m"),
            ("ilos_kappa", 0 <= self.ilos_kappa <= 10, "in [0, 10]"),
            ("alos_gamma", 0 <= self.alos_gamma <= 1, "in [0, 1] 1/s"),
            ("derivative_filter", 0 < self.derivative_filter <= 10, "in (0, 10] s"),
        ]
        for key, ok, allowed in checks:
            if not ok:
                raise ConfigError(f"must be {allowed} (got {getattr(self, key)!r})", key=f"guidance.{key}")


    def vector(self) -> np.ndarray:
        """The numeric parameters in the order the kernel reads them."""
        return np.array([LAWS.index(self.law), self.speed, self.k_s, self.approach_angle, self.k_delta,
                         self.lookahead, self.ilos_kappa, self.alos_gamma, float(self.sideslip),
                         self.derivative_filter, float(self.sideslip_rate)])


#: columns of the guidance output array, one row per run
OUTPUTS = ("s", "x_t", "y_t", "psi_f", "kappa", "s1", "y1", "s_dot", "psi_d", "r_d", "r_d_dot", "u_d", "u_d_dot")
S, X_T, Y_T, PSI_F, KAPPA, S1, Y1, S_DOT, PSI_D, R_D, R_D_DOT, U_D, U_D_DOT = range(len(OUTPUTS))


class GuidanceOutput:
    """What the guidance hands the controllers at one update: named (n,) views of one array.

    Fields (`OUTPUTS`): s [m], target position x_t, y_t [m], psi_f [rad] (continuous), kappa [1/m],
    s1 = x_e, y1 = y_e [m], s_dot [m/s], psi_d [rad] (continuous), r_d [rad/s], r_d_dot [rad/s^2],
    u_d [m/s], u_d_dot [m/s^2]. ``array`` is the (n, len(OUTPUTS)) array itself.
    """

    __slots__ = ("array",)
    _INDEX = {name: j for j, name in enumerate(OUTPUTS)}

    def __init__(self, array: np.ndarray):
        self.array = array

    def __getattr__(self, name: str) -> np.ndarray:
        try:
            return self.array[:, GuidanceOutput._INDEX[name]]
        except KeyError:
            raise AttributeError(name) from None


class Guidance:
    """The guidance of `n` runs on one path, stepped every control period `period` [s].

    Parameters
    ----------
    path : auv_mj.guidance.paths.Path or PathTable
    config : GuidanceConfig
    nominal : VehicleParams
        The controller's nominal model, for the sideslip rate beta_dot.
    n : int
    period : float
        Control period [s]: the target and the law's integrators advance by this much per update.
    """

    def __init__(self, path, config: GuidanceConfig, nominal: VehicleParams, n: int, period: float):
        self.table = path if isinstance(path, PathTable) else PathTable.from_path(path)
        self.cfg, self.n, self.period = config, int(n), float(period)
        self._prm = config.vector()
        p = nominal
        self._nominal = np.array([p.m11, p.m22, p.X_u, p.X_uu, p.Y_v, p.Y_vv])
        self.reset()

    def reset(self) -> None:
        self.s = np.zeros(self.n)          # virtual target arc length [m]
        self.integral = np.zeros(self.n)   # ILOS y_int [m] or ALOS beta_hat [rad]
        self.r_filt = np.zeros(self.n)     # dirty-derivative state [rad/s]
        self._started = False

    def update(self, state: np.ndarray, surge_force: np.ndarray) -> GuidanceOutput:
        """Guidance output for the measured `state` (n, 6), then advance the target by one period.

        Parameters
        ----------
        state : (n, 6) measured (x, y, psi, u, v, r)
        surge_force : (n,) the surge force being applied [N] (for the nominal u_dot in beta_dot)
        """
        out = np.empty((self.n, len(OUTPUTS)))
        t = self.table
        _guidance_kernel(np.ascontiguousarray(state), surge_force, self.s, self.integral, self.r_filt,
                         not self._started, t.data, t.ds, t.length, t.closed, t.turn, self._prm,
                         self._nominal, self.period, out)
        self._started = True
        return GuidanceOutput(out)


@njit(cache=True)
def _guidance_kernel(state, surge_force, s, integral, r_filt, first, data, ds, length, closed, turn,
                     prm, nom, period, out):
    """One guidance update of every run (formulas in the module docstring); advances s, integral and
    r_filt in place and writes the `OUTPUTS` columns into `out`."""
    law = int(prm[0])
    speed, k_s, theta_a, k_delta, lookahead = prm[1], prm[2], prm[3], prm[4], prm[5]
    ilos_kappa, alos_gamma, sideslip, tau_f, slip_rate = prm[6], prm[7], prm[8] > 0.5, prm[9], prm[10] > 0.5
    m11, m22, X_u, X_uu, Y_v, Y_vv = nom[0], nom[1], nom[2], nom[3], nom[4], nom[5]
    for i in range(state.shape[0]):
        x, y, psi, u, v, r = state[i, 0], state[i, 1], state[i, 2], state[i, 3], state[i, 4], state[i, 5]
        pt = lookup(data, ds, length, closed, turn, s[i])
        psi_f, kappa = pt[2], pt[3]
        s1, y1 = path_frame(x, y, pt[0], pt[1], psi_f)   # along-track, cross-track (+ = left)
        U = math.hypot(u, v)
        moving = U > MIN_SPEED
        beta = math.atan2(v, u) if moving else 0.0  # sideslip (paper eq. 12 typo: atan2(v, u))
        psi_tilde = wrap(psi + beta - psi_f)
        s_dot = U * math.cos(psi_tilde) + k_s * s1  # virtual-target law
        y1_dot = -kappa * s_dot * s1 + U * math.sin(psi_tilde)
        # sideslip rate from the nominal model (paper eqs. 4-5): (u v_dot - v u_dot) / U^2
        u_dot = (surge_force[i] + m22 * v * r - X_u * u - X_uu * u * abs(u)) / m11
        v_dot = (-m11 * u * r - Y_v * v - Y_vv * v * abs(v)) / m22
        beta_dot = (u * v_dot - v * u_dot) / (U * U) if moving and slip_rate else 0.0

        integ_dot = 0.0
        slip, d_slip = 0.0, 0.0
        if law == 0:    # serret-frenet: delta = -theta_a tanh(k_delta y1)
            th = math.tanh(k_delta * y1)
            offset = -theta_a * th
            d_offset = -theta_a * k_delta * (1.0 - th * th) * y1_dot
            if sideslip:
                slip, d_slip = beta, beta_dot
        elif law == 2:  # ilos
            ye = y1 + ilos_kappa * integral[i]
            integ_dot = lookahead * y1 / (lookahead * lookahead + ye * ye)
            offset = -math.atan(ye / lookahead)
            d_offset = -lookahead / (lookahead * lookahead + ye * ye) * (y1_dot + ilos_kappa * integ_dot)
        else:           # los (1) and alos (3)
            offset = -math.atan(y1 / lookahead)
            d_offset = -lookahead / (lookahead * lookahead + y1 * y1) * y1_dot
            if law == 3:
                integ_dot = alos_gamma * lookahead * y1 / math.sqrt(lookahead * lookahead + y1 * y1)
                slip, d_slip = integral[i], integ_dot
            elif sideslip:
                slip, d_slip = beta, beta_dot

        psi_d = psi_f + offset - slip
        r_d = kappa * s_dot + d_offset - d_slip
        if first:
            r_filt[i] = r_d
        r_d_dot = (r_d - r_filt[i]) / tau_f         # dirty derivative of r_d

        o = out[i]
        o[0], o[1], o[2], o[3], o[4] = s[i], pt[0], pt[1], psi_f, kappa
        o[5], o[6], o[7], o[8], o[9], o[10] = s1, y1, s_dot, psi_d, r_d, r_d_dot
        o[11], o[12] = speed, 0.0
        # advance the target, the law's integrator and the derivative filter (explicit Euler)
        s[i] += period * s_dot
        integral[i] += period * integ_dot
        r_filt[i] += period * r_d_dot


@njit(cache=True)
def wrap(a):
    """Wrap a scalar angle to (-pi, pi] (compiled twin of `wrap_angle`)."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)
