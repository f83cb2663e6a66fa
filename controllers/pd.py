"""PD heading controller, with optional model feed-forward.

    N = -K_p e - K_d e_dot  [+ m33_hat (psi_d_ddot - f_r_hat)   if feedforward = 1]

e = wrap(psi - psi_d) [rad], e_dot = r - r_d [rad/s] (controllers/base.py). Without feed-forward
this is the classical PD of the paper's comparison: with a constant unknown yaw moment N_d it
leaves the steady heading error e_ss = N_d / K_p (linear theory; no integral action). With
feed-forward the nominal closed loop is m33 e_ddot = -K_p e - K_d e_dot exactly.
"""

from __future__ import annotations

import math

from numba import njit

from controllers.base import Gain, HeadingLaw

__all__ = ["PD"]


@njit(cache=True)
def _pd_kernel(e, e_dot, r_d_dot, f_r, m33, gains, states, rates, N, sigma, period):
    for i in range(e.shape[0]):
        k_p, k_d, ff = gains[i, 0], gains[i, 1], gains[i, 2]
        N[i] = -k_p * e[i] - k_d * e_dot[i] + ff * m33 * (r_d_dot[i] - f_r[i])
        sigma[i] = math.nan


class PD(HeadingLaw):
    name = "pd"
    title = "PD"
    GAINS = {
        "k_p": Gain(60.0, "N m/rad", 0.0, 5000.0, "proportional gain on the heading error"),
        "k_d": Gain(120.0, "N m s/rad", 0.0, 5000.0, "derivative gain on the heading-rate error"),
    }
    OPTIONS = {"feedforward": Gain(0.0, "", 0.0, 1.0, "1: add m33_hat (psi_d_ddot - f_r_hat)")}
    kernel = _pd_kernel
