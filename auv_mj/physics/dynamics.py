"""Analytic 3-DOF model of the flat-fish AUV: M nu_dot + C(nu) nu + D(nu) nu = tau.

An implementation independent of the MuJoCo plant (it shares no force code with ``_hydro.c`` or
MuJoCo's fluid model), so that comparing the two plants checks both. Pure functions in the style of
python-control's ``f(t, x, u, params)``, compiled with Numba: the per-vehicle functions work on one
vehicle's vectors in matrix form, the ``batch_*`` functions loop over vehicles.

Model (Lakhekar et al. 2024 eqs. 4-7 with the typos of docs/model.md §3.8 items 1-5 fixed;
Fossen 2021 §6.5 and §10.3 for the current), body frame x forward, y to port, z up:

    M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r = tau + tau_E            (relative-velocity form)
    nu_dot = nu_r_dot + d/dt(nu_c),   d/dt(nu_c) = (r v_c, -r u_c, 0)  (current fixed in the world)
    eta_dot = R(psi) nu                                                (paper eqs. 1-3)

    M = diag(m11, m22, m33),  m11 = m - X_udot, m22 = m - Y_vdot, m33 = I_z - N_rdot
    C(nu) = [[0, 0, -m22 v], [0, 0, m11 u], [m22 v, -m11 u, 0]]       (paper eq. 7, C_RB + C_A)
    D(nu) = diag(X_u + X_uu |u|, Y_v + Y_vv |v|, N_r + N_rr |r|)      (positive coefficients)
    tau = (F_u, 0, N),  F_u = T_port + T_stbd,  N = b (T_stbd - T_port)

nu_r = nu - nu_c is the velocity relative to the water; nu_c = R(psi)^T (V_cx, V_cy, 0) is an
irrotational current that is constant in the world frame. The relative form is exact for it because
C_RB(nu) nu can be parameterised independently of the linear velocity (Fossen 2021, Property 10.1).
A slowly varying current is treated quasi-statically (its world-frame derivative is neglected).

State vector x = (x, y, psi, u, v, r): inertial position [m], heading [rad], body velocities
[m/s, m/s, rad/s]; with a thruster lag it also carries the two applied thrusts [N] (first-order
lag, T_dot = (T_cmd - T) / tau_T). Thrust commands are saturated per thruster before use.

Parameter vectors (`param_vector`) are laid out by `PARAMS` (the one declaration of the model's
packed parameters, also read by the guidance and the controllers as their *nominal* model): fields
named like the `VehicleParams` attributes, ``PARAMS.index.m11`` etc.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from auv_mj.jit import kernel
from auv_mj.layout import Layout
from auv_mj.physics.vehicle import VehicleParams

__all__ = [
    "STATE", "S", "MEASURED", "PARAMS", "P", "NPARAM", "param_vector", "mass_matrix", "coriolis_matrix",
    "damping_matrix", "rotation",
    "thrust_to_tau", "saturate", "derivative", "rk4_step", "state_derivative", "batch_state_derivative",
    "batch_rk4", "plant_only_stepper",
]

#: the plant state, one row per run: the pose in the inertial frame x, y [m], psi [rad]; the body-frame
#: velocities u, v [m/s], r [rad/s]; with a thruster lag, the two applied thrusts T_port, T_stbd [N]
#: (docs/model.md §1.1, §1.4). The measured state of the loop (x .. r) is its first `MEASURED` fields.
STATE = Layout("plant_state", ("x", "y", "psi", "u", "v", "r", "T_port", "T_stbd"))
NSTATE = STATE.size   # an int for the kernels (Numba cannot type a Layout global)
S = STATE.index
MEASURED = 6   # x, y, psi, u, v, r: what the plants report and the autopilot measures

#: the packed model parameters: M = diag(m11, m22, m33) [kg, kg, kg m^2], damping X_u ... N_rr,
#: thruster lever arm b [m], per-thruster limits [N] and lag time constant [s] (VehicleParams names)
PARAMS = Layout("vehicle_params", ("m11", "m22", "m33", "X_u", "X_uu", "Y_v", "Y_vv", "N_r", "N_rr",
                                   "lever_arm", "thrust_min", "thrust_max", "thruster_tau"))
P = PARAMS.index
NPARAM = PARAMS.size
M11, M22, M33, XU, XUU, YV, YVV = P.m11, P.m22, P.m33, P.X_u, P.X_uu, P.Y_v, P.Y_vv
NR, NRR, LEVER, TMIN, TMAX, TAU = P.N_r, P.N_rr, P.lever_arm, P.thrust_min, P.thrust_max, P.thruster_tau


def param_vector(params: VehicleParams | list[VehicleParams]) -> np.ndarray:
    """(NPARAM,) or (n, NPARAM) parameter array of one or several vehicles (`PARAMS` order)."""
    plist = [params] if isinstance(params, VehicleParams) else list(params)
    rows = [[getattr(p, f) for f in PARAMS.fields] for p in plist]
    out = np.array(rows, dtype=float)
    return out[0] if isinstance(params, VehicleParams) else out


@njit(cache=True)
def mass_matrix(prm):
    """M = M_RB + M_A (3, 3)."""
    M = np.zeros((3, 3))
    M[0, 0], M[1, 1], M[2, 2] = prm[P.m11], prm[P.m22], prm[P.m33]
    return M


@njit(cache=True)
def coriolis_matrix(prm, nu):
    """C(nu) = C_RB(nu) + C_A(nu), paper eq. 7 (3, 3); skew-symmetric, includes the Munk moment."""
    u, v = nu[0], nu[1]
    C = np.zeros((3, 3))
    C[0, 2] = -prm[P.m22] * v
    C[1, 2] = prm[P.m11] * u
    C[2, 0] = prm[P.m22] * v
    C[2, 1] = -prm[P.m11] * u
    return C


@njit(cache=True)
def damping_matrix(prm, nu):
    """D(nu) = D_linear + D_quadratic(|nu|) (3, 3), positive definite."""
    D = np.zeros((3, 3))
    D[0, 0] = prm[P.X_u] + prm[P.X_uu] * abs(nu[0])
    D[1, 1] = prm[P.Y_v] + prm[P.Y_vv] * abs(nu[1])
    D[2, 2] = prm[P.N_r] + prm[P.N_rr] * abs(nu[2])
    return D


@njit(cache=True)
def rotation(psi):
    """R(psi) (3, 3), body -> inertial (paper eqs. 1-3)."""
    c, s = np.cos(psi), np.sin(psi)
    R = np.zeros((3, 3))
    R[0, 0], R[0, 1], R[1, 0], R[1, 1], R[2, 2] = c, -s, s, c, 1.0
    return R


@njit(cache=True)
def saturate(prm, thrust):
    """Each thruster's command clipped to [T_min, T_max]; thrust (2,)."""
    out = np.empty(2)
    for j in range(2):
        out[j] = min(max(thrust[j], prm[P.thrust_min]), prm[P.thrust_max])
    return out


@njit(cache=True)
def thrust_to_tau(prm, thrust):
    """Generalised force (F_u, 0, N) of the thrusts (T_port, T_stbd)."""
    tau = np.zeros(3)
    tau[0] = thrust[0] + thrust[1]
    tau[2] = prm[P.lever_arm] * (thrust[1] - thrust[0])
    return tau


@njit(cache=True, inline="always")
def _derivative(m, lag, psi, u, v, r, a_p, a_s, cmd_p, cmd_s, cx, cy, tx, ty, tn):
    """`derivative` with the parameters as a tuple of floats, `_param_tuple` (`rk4_step` reads
    them from the row once per step: the row read in each of its four stages costs reference
    counting, two atomic calls per stage)."""
    m11, m22, m33, X_u, X_uu, Y_v, Y_vv, N_r, N_rr, b, t_min, t_max, t_lag = m
    c_p = min(max(cmd_p, t_min), t_max)
    c_s = min(max(cmd_s, t_min), t_max)
    if not lag:
        a_p, a_s = c_p, c_s
    X = a_p + a_s + tx
    Y = 0.0 + ty
    Nm = b * (a_s - a_p) + tn
    c, s = math.cos(psi), math.sin(psi)
    u_c = c * cx + s * cy                       # current in the body frame, R(psi)^T V_c
    v_c = -s * cx + c * cy
    ur, vr = u - u_c, v - v_c                   # relative velocity nu_r (r_r = r)
    d11 = X_u + X_uu * abs(ur)
    d22 = Y_v + Y_vv * abs(vr)
    d33 = N_r + N_rr * abs(r)
    ud = (X - (d11 * ur - m22 * vr * r)) / m11 + r * v_c
    vd = (Y - (d22 * vr + m11 * ur * r)) / m22 - r * u_c
    rd = (Nm - (m22 * vr * ur - m11 * ur * vr + d33 * r)) / m33
    if lag:
        return c * u - s * v, s * u + c * v, r, ud, vd, rd, (c_p - a_p) / t_lag, (c_s - a_s) / t_lag
    return c * u - s * v, s * u + c * v, r, ud, vd, rd, 0.0, 0.0


@njit(cache=True, inline="always")
def derivative(p, lag, psi, u, v, r, a_p, a_s, cmd_p, cmd_s, cx, cy, tx, ty, tn):
    """d/dt of (x, y, psi, u, v, r, T_port, T_stbd) of one vehicle, in scalar form (the model of the
    module docstring written out; `state_derivative` and `rk4_step` use it).

    Parameters: p the `PARAMS` row; lag the thruster-lag flag; psi, u, v, r the heading and body
    velocities; a_p, a_s the applied thrusts (state, with a lag); cmd_p, cmd_s the commanded
    thrusts (saturated here); cx, cy the inertial current [m/s]; tx, ty, tn the body disturbance."""
    return _derivative(_param_tuple(p), lag, psi, u, v, r, a_p, a_s, cmd_p, cmd_s, cx, cy, tx, ty, tn)


@njit(cache=True, inline="always")
def _param_tuple(p):
    """The parameters `_derivative` uses, from the `PARAMS` row p."""
    return (p[P.m11], p[P.m22], p[P.m33], p[P.X_u], p[P.X_uu], p[P.Y_v], p[P.Y_vv], p[P.N_r], p[P.N_rr],
            p[P.lever_arm], p[P.thrust_min], p[P.thrust_max], p[P.thruster_tau])


@kernel
def rk4_step(x, p, lag, h, cmd_p, cmd_s, cx, cy, tx, ty, tn):
    """One classical RK4 step of h [s] of the state row x (8,) = (x, y, psi, u, v, r, T_port, T_stbd), in
    place, with the commands, current and disturbance held (without a lag the last two stay put)."""
    x0, x1, x2, x3, x4, x5, x6, x7 = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
    m = _param_tuple(p)
    k1 = _derivative(m, lag, x2, x3, x4, x5, x6, x7, cmd_p, cmd_s, cx, cy, tx, ty, tn)
    g = 0.5 * h
    k2 = _derivative(m, lag, x2 + g * k1[2], x3 + g * k1[3], x4 + g * k1[4], x5 + g * k1[5], x6 + g * k1[6],
                     x7 + g * k1[7], cmd_p, cmd_s, cx, cy, tx, ty, tn)
    k3 = _derivative(m, lag, x2 + g * k2[2], x3 + g * k2[3], x4 + g * k2[4], x5 + g * k2[5], x6 + g * k2[6],
                     x7 + g * k2[7], cmd_p, cmd_s, cx, cy, tx, ty, tn)
    k4 = _derivative(m, lag, x2 + h * k3[2], x3 + h * k3[3], x4 + h * k3[4], x5 + h * k3[5], x6 + h * k3[6],
                     x7 + h * k3[7], cmd_p, cmd_s, cx, cy, tx, ty, tn)
    w = h / 6.0
    x[0] = x0 + w * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
    x[1] = x1 + w * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    x[2] = x2 + w * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
    x[3] = x3 + w * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
    x[4] = x4 + w * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
    x[5] = x5 + w * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])
    if lag:
        x[6] = x6 + w * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6])
        x[7] = x7 + w * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7])


@njit(cache=True)
def state_derivative(t, x, thrust_cmd, prm, current, tau_e):
    """Right-hand side ``f(t, x, u, params)`` of one vehicle's ODE (`derivative` as an array).

    Parameters
    ----------
    t : float
        Time [s] (the model is time-invariant; kept for the ODE-solver signature).
    x : (6,) or (8,) array
        (x, y, psi, u, v, r) and, with a thruster lag, the two applied thrusts [N].
    thrust_cmd : (2,) commanded (T_port, T_stbd) [N], saturated here.
    prm : (NPARAM,) parameter vector
    current : (2,) inertial-frame current [m/s]
    tau_e : (3,) body-frame disturbance (X, Y, N) [N, N, N m]
    """
    lag = x.shape[0] == NSTATE
    a_p, a_s = (x[S.T_port], x[S.T_stbd]) if lag else (0.0, 0.0)
    d = derivative(prm, lag, x[S.psi], x[S.u], x[S.v], x[S.r], a_p, a_s, thrust_cmd[0], thrust_cmd[1], current[0],
                   current[1], tau_e[0], tau_e[1], tau_e[2])
    out = np.empty(x.shape[0])
    for j in range(x.shape[0]):
        out[j] = d[j]
    return out


@njit(cache=True)
def batch_state_derivative(x, cmd, prm, current, tau_e):
    """`state_derivative` of n vehicles: x (n, 6|8), cmd (n, 2), prm (n, NPARAM), current (n, 2),
    tau_e (n, 3)."""
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        out[i] = state_derivative(0.0, x[i], cmd[i], prm[i], current[i], tau_e[i])
    return out


@njit(cache=True)
def batch_rk4(x, cmd, prm, current, tau_e, h, nstep, active):
    """Advance the `active` vehicles of x (n, 6|8) in place by `nstep` classical RK4 steps of h [s]
    (`rk4_step`), with the commands, current and disturbance held (zero-order hold)."""
    lag = x.shape[1] == 8
    row = np.zeros(8)
    for i in range(x.shape[0]):
        if not active[i]:
            continue
        row[: x.shape[1]] = x[i]
        for _ in range(nstep):
            rk4_step(row, prm[i], lag, h, cmd[i, 0], cmd[i, 1], current[i, 0], current[i, 1], tau_e[i, 0],
                     tau_e[i, 1], tau_e[i, 2])
        x[i] = row[: x.shape[1]]


def plant_only_stepper(params: VehicleParams, n: int, h: float, nstep: int):
    """A function that puts `n` vehicles of `params` at rest and advances them `nstep` steps of
    `batch_rk4` (h [s], thrusts 90 / 80 N held, no current or disturbance), returning the steps
    taken (n * nstep): the plant-only step of the compiled closed loop, the reference its rate is
    measured against (`auv_mj.bench`, the probes of `auv_mj.experiments.throughput`)."""
    prm = np.ascontiguousarray(param_vector([params] * n))
    x = np.zeros((n, 8 if params.thruster_tau > 0 else 6))   # 8 columns: thruster lag states (AnalyticPlant)
    cmd = np.tile((90.0, 80.0), (n, 1))
    current, tau_e, active = np.zeros((n, 2)), np.zeros((n, 3)), np.ones(n, dtype=bool)

    def run() -> int:
        x[:] = 0.0
        batch_rk4(x, cmd, prm, current, tau_e, h, nstep, active)
        return n * nstep
    return run
