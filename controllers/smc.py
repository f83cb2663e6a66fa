"""Conventional sliding-mode heading controller with a boundary layer (Slotine & Li 1991, §7.1-7.3).

Heading loop (controllers/base.py): e = wrap(psi - psi_d), e_dot = r - r_d, and
e_ddot = f_r + N/m33 + d - psi_d_ddot with an unknown lumped disturbance d.

    s = e_dot + lambda e                                         sliding surface (first order)
    N = m33_hat [ -f_r_hat + psi_d_ddot - lambda e_dot - K sat(s / Phi) ]

so that s_dot = -K sat(s/Phi) + Delta with Delta the model error and disturbance: for K > |Delta|
the surface is reached in finite time and, inside the boundary layer, |s| <= Phi, i.e.
|e| <= Phi / lambda in steady state (Slotine & Li eq. 7.38). ``boundary_layer = 0`` gives the
pure sign law (ideal sliding, with the chattering that sampling causes).
"""

from __future__ import annotations

from numba import njit

from controllers.base import Gain, HeadingLaw, switching

__all__ = ["SMC"]


@njit(cache=True)
def _smc_kernel(e, e_dot, r_d_dot, f_r, m33, gains, states, rates, N, sigma, period):
    for i in range(e.shape[0]):
        lam, K, phi = gains[i, 0], gains[i, 1], gains[i, 2]
        s = e_dot[i] + lam * e[i]
        switch = switching(s, phi)
        N[i] = m33 * (-f_r[i] + r_d_dot[i] - lam * e_dot[i] - K * switch)
        sigma[i] = s


class SMC(HeadingLaw):
    name = "smc"
    title = "SMC (boundary layer)"
    GAINS = {
        "lam": Gain(0.8, "1/s", 0.0, 50.0, "surface slope lambda: s = e_dot + lambda e"),
        "K": Gain(0.5, "rad/s^2", 0.0, 100.0, "switching (hitting) gain"),
    }
    OPTIONS = {"boundary_layer": Gain(0.05, "rad/s", 0.0, 10.0, "Phi of sat(s/Phi); 0 = pure sign")}
    kernel = _smc_kernel
