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

import numpy as np
from numba import njit

from auv_mj.layout import Layout
from auv_mj.physics.vehicle import VehicleParams

__all__ = [
    "PARAMS", "P", "NPARAM", "param_vector", "mass_matrix", "coriolis_matrix", "damping_matrix", "rotation",
    "thrust_to_tau", "saturate", "rhs", "derivative_into", "state_derivative", "batch_state_derivative", "rk4",
    "batch_rk4",
]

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


@njit(cache=True)
def rhs(psi, u, v, r, t_port, t_stbd, prm, current, tau_e):
    """The model's right-hand side in components (the one implementation of the equations):
    (x_dot, y_dot, psi_dot, u_dot, v_dot, r_dot) for applied thrusts (t_port, t_stbd) [N].

    M is diagonal, so nu_r_dot needs no solve:

        u_r_dot = (F_u + X_E + m22 v_r r - (X_u + X_uu |u_r|) u_r) / m11
        v_r_dot = (Y_E - m11 u_r r - (Y_v + Y_vv |v_r|) v_r) / m22
        r_dot   = (N + N_E - (m22 - m11) u_r v_r - (N_r + N_rr |r|) r) / m33
        u_dot = u_r_dot + r v_c,  v_dot = v_r_dot - r u_c,  (x, y)_dot = R(psi) (u, v),  psi_dot = r

    with -C(nu_r) nu_r = (m22 v_r r, -m11 u_r r, -(m22 - m11) u_r v_r) (paper eq. 7) and
    nu_c = R(psi)^T V_c.
    """
    c, s = np.cos(psi), np.sin(psi)
    u_c = c * current[0] + s * current[1]
    v_c = -s * current[0] + c * current[1]
    u_r, v_r = u - u_c, v - v_c
    m11, m22, m33 = prm[M11], prm[M22], prm[M33]
    F_u = t_port + t_stbd + tau_e[0]
    N = prm[LEVER] * (t_stbd - t_port) + tau_e[2]
    u_r_dot = (F_u + m22 * v_r * r - (prm[XU] + prm[XUU] * abs(u_r)) * u_r) / m11
    v_r_dot = (tau_e[1] - m11 * u_r * r - (prm[YV] + prm[YVV] * abs(v_r)) * v_r) / m22
    r_dot = (N - (m22 - m11) * u_r * v_r - (prm[NR] + prm[NRR] * abs(r)) * r) / m33
    return c * u - s * v, s * u + c * v, r, u_r_dot + r * v_c, v_r_dot - r * u_c, r_dot


@njit(cache=True)
def derivative_into(x, thrust_cmd, prm, current, tau_e, out):
    """`state_derivative` written into `out` (no allocation)."""
    cmd0 = min(max(thrust_cmd[0], prm[TMIN]), prm[TMAX])
    cmd1 = min(max(thrust_cmd[1], prm[TMIN]), prm[TMAX])
    lag = x.shape[0] == 8
    t_port, t_stbd = (x[6], x[7]) if lag else (cmd0, cmd1)
    out[0], out[1], out[2], out[3], out[4], out[5] = rhs(x[2], x[3], x[4], x[5], t_port, t_stbd, prm, current,
                                                         tau_e)
    if lag:
        out[6] = (cmd0 - t_port) / prm[TAU]
        out[7] = (cmd1 - t_stbd) / prm[TAU]


@njit(cache=True)
def state_derivative(t, x, thrust_cmd, prm, current, tau_e):
    """Right-hand side ``f(t, x, u, params)`` of one vehicle's ODE (`derivative_into`).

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
    out = np.empty(x.shape[0])
    derivative_into(x, thrust_cmd, prm, current, tau_e, out)
    return out


@njit(cache=True)
def batch_state_derivative(x, cmd, prm, current, tau_e):
    """`state_derivative` of n vehicles: x (n, 6|8), cmd (n, 2), prm (n, NPARAM), current (n, 2),
    tau_e (n, 3)."""
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        derivative_into(x[i], cmd[i], prm[i], current[i], tau_e[i], out[i])
    return out


@njit(cache=True)
def rk4(x, cmd, prm, current, tau_e, h, nstep):
    """Advance one vehicle's state x (6|8,) in place by `nstep` classical RK4 steps of h [s], inputs
    held (zero-order hold). Scalar code on `rhs` (no allocation); the thruster lag, if any, is
    integrated with the state."""
    c0 = min(max(cmd[0], prm[TMIN]), prm[TMAX])
    c1 = min(max(cmd[1], prm[TMIN]), prm[TMAX])
    lag = x.shape[0] == 8
    px, py, psi, u, v, r = x[0], x[1], x[2], x[3], x[4], x[5]
    tp, ts = (x[6], x[7]) if lag else (c0, c1)
    k_lag = 1.0 / prm[TAU] if lag else 0.0      # T_dot = (T_cmd - T) / tau_T
    h2, h6 = 0.5 * h, h / 6.0
    for _ in range(nstep):
        a0, a1, a2, a3, a4, a5 = rhs(psi, u, v, r, tp, ts, prm, current, tau_e)
        ap, as_ = k_lag * (c0 - tp), k_lag * (c1 - ts)
        b0, b1, b2, b3, b4, b5 = rhs(psi + h2 * a2, u + h2 * a3, v + h2 * a4, r + h2 * a5,
                                     tp + h2 * ap, ts + h2 * as_, prm, current, tau_e)
        bp, bs = k_lag * (c0 - tp - h2 * ap), k_lag * (c1 - ts - h2 * as_)
        d0, d1, d2, d3, d4, d5 = rhs(psi + h2 * b2, u + h2 * b3, v + h2 * b4, r + h2 * b5,
                                     tp + h2 * bp, ts + h2 * bs, prm, current, tau_e)
        dp, ds = k_lag * (c0 - tp - h2 * bp), k_lag * (c1 - ts - h2 * bs)
        e0, e1, e2, e3, e4, e5 = rhs(psi + h * d2, u + h * d3, v + h * d4, r + h * d5,
                                     tp + h * dp, ts + h * ds, prm, current, tau_e)
        ep, es = k_lag * (c0 - tp - h * dp), k_lag * (c1 - ts - h * ds)
        px += h6 * (a0 + 2.0 * b0 + 2.0 * d0 + e0)
        py += h6 * (a1 + 2.0 * b1 + 2.0 * d1 + e1)
        psi += h6 * (a2 + 2.0 * b2 + 2.0 * d2 + e2)
        u += h6 * (a3 + 2.0 * b3 + 2.0 * d3 + e3)
        v += h6 * (a4 + 2.0 * b4 + 2.0 * d4 + e4)
        r += h6 * (a5 + 2.0 * b5 + 2.0 * d5 + e5)
        tp += h6 * (ap + 2.0 * bp + 2.0 * dp + ep)
        ts += h6 * (as_ + 2.0 * bs + 2.0 * ds + es)
    x[0], x[1], x[2], x[3], x[4], x[5] = px, py, psi, u, v, r
    if lag:
        x[6], x[7] = tp, ts


@njit(cache=True)
def batch_rk4(x, cmd, prm, current, tau_e, h, nstep, active):
    """Advance the `active` vehicles of x (n, 6|8) in place by `nstep` classical RK4 steps of h [s],
    with the commands, current and disturbance held (zero-order hold)."""
    for i in range(x.shape[0]):
        if active[i]:
            rk4(x[i], cmd[i], prm[i], current[i], tau_e[i], h, nstep)
