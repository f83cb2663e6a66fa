"""Analytic 3-DOF model of the flat-fish AUV: M nu_dot + C(nu) nu + D(nu) nu = tau.

An implementation independent of the MuJoCo plant (it shares no force code with ``_hydro.c`` or
MuJoCo's fluid model), so that comparing the two plants checks both. Pure functions in the style of
python-control's ``f(t, x, u, params)``; every function broadcasts over leading batch axes.

Model (Lakhekar et al. 2024 eqs. 4-7 with the typos of model-and-control.md §3.8 items 1-5 fixed;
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
[m/s, m/s, rad/s]. With a thruster lag the state also carries the two applied thrusts [N].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auv_mj.vehicle import VehicleParams

__all__ = [
    "ModelArrays", "model_arrays", "mass_matrix", "coriolis_matrix", "damping_matrix", "rotation",
    "thrust_to_tau", "saturate_thrust", "body_acceleration", "state_derivative",
]


@dataclass(frozen=True)
class ModelArrays:
    """The parameters of one or many vehicles as arrays (leading axis = vehicle).

    Each field has shape ``(n,)``; built by `model_arrays`.
    """

    m11: np.ndarray
    m22: np.ndarray
    m33: np.ndarray
    X_u: np.ndarray
    X_uu: np.ndarray
    Y_v: np.ndarray
    Y_vv: np.ndarray
    N_r: np.ndarray
    N_rr: np.ndarray
    lever_arm: np.ndarray
    thrust_min: np.ndarray
    thrust_max: np.ndarray
    thruster_tau: np.ndarray


def model_arrays(params: VehicleParams | list[VehicleParams]) -> ModelArrays:
    """Stack one or several parameter sets into `ModelArrays`."""
    plist = [params] if isinstance(params, VehicleParams) else list(params)
    get = lambda f: np.array([getattr(p, f) for p in plist], dtype=float)  # noqa: E731
    return ModelArrays(m11=get("m11"), m22=get("m22"), m33=get("m33"), X_u=get("X_u"), X_uu=get("X_uu"),
                       Y_v=get("Y_v"), Y_vv=get("Y_vv"), N_r=get("N_r"), N_rr=get("N_rr"),
                       lever_arm=get("lever_arm"), thrust_min=get("thrust_min"),
                       thrust_max=get("thrust_max"), thruster_tau=get("thruster_tau"))


def mass_matrix(p: ModelArrays) -> np.ndarray:
    """M = M_RB + M_A, shape (n, 3, 3)."""
    M = np.zeros(p.m11.shape + (3, 3))
    M[..., 0, 0], M[..., 1, 1], M[..., 2, 2] = p.m11, p.m22, p.m33
    return M


def coriolis_matrix(p: ModelArrays, nu: np.ndarray) -> np.ndarray:
    """C(nu) = C_RB(nu) + C_A(nu), paper eq. 7, shape (n, 3, 3). Includes the Munk moment."""
    u, v = nu[..., 0], nu[..., 1]
    C = np.zeros(nu.shape[:-1] + (3, 3))
    C[..., 0, 2] = -p.m22 * v
    C[..., 1, 2] = p.m11 * u
    C[..., 2, 0] = p.m22 * v
    C[..., 2, 1] = -p.m11 * u
    return C


def damping_matrix(p: ModelArrays, nu: np.ndarray) -> np.ndarray:
    """D(nu) = D_linear + D_quadratic(|nu|), shape (n, 3, 3), positive definite."""
    D = np.zeros(nu.shape[:-1] + (3, 3))
    D[..., 0, 0] = p.X_u + p.X_uu * np.abs(nu[..., 0])
    D[..., 1, 1] = p.Y_v + p.Y_vv * np.abs(nu[..., 1])
    D[..., 2, 2] = p.N_r + p.N_rr * np.abs(nu[..., 2])
    return D


def rotation(psi: np.ndarray) -> np.ndarray:
    """R(psi), body -> inertial, shape (..., 3, 3) (paper eqs. 1-3)."""
    c, s = np.cos(psi), np.sin(psi)
    R = np.zeros(np.shape(psi) + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1], R[..., 2, 2] = c, -s, s, c, 1.0
    return R


def saturate_thrust(p: ModelArrays, thrust: np.ndarray) -> np.ndarray:
    """Clip each thruster's command to [thrust_min, thrust_max]; thrust shape (n, 2)."""
    return np.clip(thrust, p.thrust_min[:, None], p.thrust_max[:, None])


def thrust_to_tau(p: ModelArrays, thrust: np.ndarray) -> np.ndarray:
    """Generalised force (F_u, 0, N) of the thrusts (T_port, T_stbd), shape (n, 3)."""
    tau = np.zeros(thrust.shape[:-1] + (3,))
    tau[..., 0] = thrust[..., 0] + thrust[..., 1]
    tau[..., 2] = p.lever_arm * (thrust[..., 1] - thrust[..., 0])
    return tau


def body_acceleration(p: ModelArrays, psi: np.ndarray, nu: np.ndarray, tau: np.ndarray,
                      current: np.ndarray | None = None) -> np.ndarray:
    """nu_dot from M nu_r_dot = tau - C(nu_r) nu_r - D(nu_r) nu_r and the current's rotation.

    Parameters
    ----------
    p : ModelArrays
    psi : (n,) heading [rad]
    nu : (n, 3) body velocities (u, v, r)
    tau : (n, 3) total generalised force in the body frame (thrust + disturbance) [N, N, N m]
    current : (n, 2) or None
        Ocean current in the inertial frame [m/s].
    """
    nu_c = np.zeros_like(nu)
    if current is not None:
        c, s = np.cos(psi), np.sin(psi)
        nu_c[..., 0] = c * current[..., 0] + s * current[..., 1]
        nu_c[..., 1] = -s * current[..., 0] + c * current[..., 1]
    nu_r = nu - nu_c
    C = coriolis_matrix(p, nu_r)
    D = damping_matrix(p, nu_r)
    rhs = tau - np.einsum("...ij,...j->...i", C + D, nu_r)
    nu_r_dot = rhs / np.stack([p.m11, p.m22, p.m33], axis=-1)  # M is diagonal: M^-1 rhs
    r = nu[..., 2]
    nu_c_dot = np.stack([r * nu_c[..., 1], -r * nu_c[..., 0], np.zeros_like(r)], axis=-1)
    return nu_r_dot + nu_c_dot


def state_derivative(t: float, x: np.ndarray, thrust_cmd: np.ndarray, p: ModelArrays,
                     current: np.ndarray | None = None, tau_e: np.ndarray | None = None) -> np.ndarray:
    """Right-hand side ``f(t, x, u, params)`` of the vehicle ODE.

    Parameters
    ----------
    t : float
        Time [s] (the model is time-invariant; kept for the ODE-solver signature).
    x : (n, 6) or (n, 8)
        (x, y, psi, u, v, r) and, when the thrusters have a lag, the two applied thrusts [N].
    thrust_cmd : (n, 2)
        Commanded thrusts (T_port, T_stbd) [N]; saturated here (per thruster) before use.
    p : ModelArrays
    current : (n, 2), optional
        Inertial-frame current [m/s].
    tau_e : (n, 3), optional
        Body-frame disturbance (X, Y, N) [N, N, N m].

    Returns
    -------
    (n, 6) or (n, 8) array, dx/dt.
    """
    cmd = saturate_thrust(p, thrust_cmd)
    lag = x.shape[-1] == 8
    applied = x[..., 6:8] if lag else cmd
    tau = thrust_to_tau(p, applied)
    if tau_e is not None:
        tau = tau + tau_e
    psi, nu = x[..., 2], x[..., 3:6]
    nu_dot = body_acceleration(p, psi, nu, tau, current)
    eta_dot = np.einsum("...ij,...j->...i", rotation(psi), nu)
    parts = [eta_dot, nu_dot]
    if lag:
        parts.append((cmd - applied) / p.thruster_tau[:, None])
    return np.concatenate(parts, axis=-1)
