"""Trajectory tracking: a reference point that moves along the path in time, and the surge law
that closes the along-track error (docs/model.md §2.5).

In ``guidance.mode = "trajectory-tracking"`` the reference point p(s_r(t)) is not a virtual target
steered by the vehicle's state (§2.1) but a given function of time. Its arc length s_r(t), signed
speed U_r = ds_r/dt and acceleration dU_r/dt come from the *time law* (`reference_timing`):

``speed``
    s_r = U t with the constant `guidance.speed` U, optionally ramped from 0 over
    `guidance.speed_ramp` seconds (U_r = U min(1, t / T_ramp)).
``parameter``
    The path's own parametric form as explicit functions of time, theta(t) = theta_start +
    omega t: on ``paper-ellipse`` with omega = 0.01 1/s this is the paper's x_d = 80 sin(0.01 t),
    y_d = 50 (1 - cos(0.01 t)) (speed 0.5-0.8 m/s); on ``sinusoid`` (theta = x) with omega = 1 it is
    x_d = t, y_d = 20 sin(2 pi t / 200).
``sine``
    s_r = amplitude sin(omega t) (signed): on ``paper-line`` with amplitude = hypot(80, 50) and
    omega = 0.01 this is the paper's *literal* x_d = 80 sin(0.01 t), y_d = 50 sin(0.01 t)
    (scenario ``paper-trajectory``), a straight segment traversed back and forth.

When U_r < 0 the reference moves backwards along the path; the tracking frame is then the path
frame turned by pi (tangent psi_F + pi, curvature -c_c) and the reference speed |U_r|, so that a
vehicle that can only go forwards turns round and follows it (`tracking_frame`).

The errors are those of §2.1, taken at the reference point: (s1, y1) = R(psi_F)^T (p - p(s_r)),
and, with s_dot = U_r (>= 0 after the frame turn),

    s1_dot = -U_r (1 - c_c y1) + U cos(psi_tilde),    y1_dot = -c_c U_r s1 + U sin(psi_tilde).

The heading laws are those of path following (psi_d = psi_F - beta + delta(y1), or LOS/ILOS/ALOS).
The surge loop closes the along-track error through its speed reference (`tracking_speed`):

    u_d = clip( (U_r - D tanh(k_x s1 / D)) / cos(delta),  0,  U_r + D ),   u_d_dot = dU_r/dt

with the gain k_x [1/s] and the bound D [m/s] on the speed correction (`guidance.k_x`,
`guidance.speed_margin`), delta the heading offset of the law (|delta| <= theta_a < pi/2, so
cos(delta) >= cos(theta_a) > 0). Stability (docs/model.md §2.5): with V = (s1^2 + y1^2) / 2 the
curvature terms cancel, V_dot = s1 (U cos(psi_tilde) - U_r) + y1 U sin(psi_tilde); once the inner
loops hold psi_tilde = delta(y1) and U = u_d (unclipped),
V_dot = -D s1 tanh(k_x s1 / D) + U y1 sin(delta(y1)) < 0 for (s1, y1) != 0, since
y1 sin(delta(y1)) < 0. Both errors converge; how fast, and how large they grow on the way, depends
on how well the heading law holds psi_tilde = delta and on the surge loop: x_e is now the
controller's to close.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["TIME_LAWS", "MODES", "reference_timing", "tracking_frame", "tracking_speed"]

MODES = ("path-following", "trajectory-tracking")
TIME_LAWS = ("speed", "parameter", "sine")


def reference_timing(path, config, period: float, K: int) -> np.ndarray:
    """(K, 3) array of (s_r, U_r, dU_r/dt) at the control updates t_k = k `period`.

    Parameters
    ----------
    path : auv_mj.guidance.path_base.Path
    config : GuidanceConfig
        Its time law: `time_law`, `speed`, `speed_ramp`, `omega`, `amplitude`.
    period : float
        Control period [s].
    K : int
        Number of updates.
    """
    t = np.arange(K, dtype=float) * period
    law = config.time_law
    if law == "speed":
        U, ramp = config.speed, config.speed_ramp
        if ramp > 0:
            on = t < ramp
            s = np.where(on, U * t * t / (2.0 * ramp), U * (t - ramp / 2.0))
            u = np.where(on, U * t / ramp, U)
            a = np.where(on, U / ramp, 0.0)
        else:
            s, u, a = U * t, np.full_like(t, U), np.zeros_like(t)
    elif law == "sine":
        A, w = config.amplitude, config.omega
        s, u, a = A * np.sin(w * t), A * w * np.cos(w * t), -A * w * w * np.sin(w * t)
    elif law == "parameter":
        w = config.omega
        theta = path.theta_start + w * t
        s = np.asarray(path.arc_length(theta), dtype=float) - float(path.arc_length(path.theta_start))
        _, d1, d2, _ = path.derivatives(theta)
        speed = np.hypot(d1[..., 0], d1[..., 1])                           # ds/dtheta
        u = speed * w
        a = w * w * (d1[..., 0] * d2[..., 0] + d1[..., 1] * d2[..., 1]) / speed   # d/dt (|p'| w)
    else:  # pragma: no cover - validated by GuidanceConfig
        raise ValueError(law)
    return np.ascontiguousarray(np.column_stack([s, u, a]))


@njit(cache=True)
def tracking_frame(psi_f, kappa, U_r, a_r):
    """The tracking frame of a reference moving at signed speed U_r: (psi_f, kappa, |U_r|, a) with
    the frame turned by pi when the reference moves backwards."""
    if U_r < 0.0:
        return psi_f + math.pi, -kappa, -U_r, -a_r
    return psi_f, kappa, U_r, a_r


@njit(cache=True)
def tracking_speed(s1, offset, U_r, k_x, margin):
    """Surge-speed reference u_d that closes the along-track error s1 (module docstring)."""
    corr = -margin * math.tanh(k_x * s1 / margin) if margin > 0.0 else -k_x * s1
    u_d = (U_r + corr) / max(math.cos(offset), 0.05)
    return min(max(u_d, 0.0), U_r + margin)
