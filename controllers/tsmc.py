"""Nonsingular terminal sliding-mode heading controller (NTSM; Feng, Yu & Man 2002, Automatica 38).

Heading loop (controllers/base.py): e_ddot = f_r + N/m33 + d - psi_d_ddot.

    s = e + (1/beta) sig(e_dot)^gamma,        1 < gamma = p/q < 2  (default 5/3)
    N = -m33_hat [ f_r_hat - psi_d_ddot + beta (1/gamma) sig(e_dot)^(2 - gamma) + K sat(s / Phi) ]

with sig^a(x) = |x|^a sign(x). Then s_dot = (1/beta) gamma |e_dot|^(gamma-1) (Delta - K sat(s/Phi)),
so for K > |Delta| the surface is reached, and on it e_dot = -sig(beta e)^(1/gamma): finite-time
convergence of e (a terminal attractor). No negative power of e or e_dot appears, hence no
singularity at e = 0 (the singularity of the original TSM, Man et al. 1994). The boundary layer Phi
(docs/model.md §3.2: "NTSM with p/q = 5/3 and a boundary layer") limits chattering;
``boundary_layer = 0`` gives the sign law.
"""

from __future__ import annotations

import math

from numba import njit

from controllers.base import Gain, HeadingLaw, switching

__all__ = ["TSMC"]


@njit(cache=True)
def _tsmc_kernel(e, e_dot, r_d_dot, f_r, m33, gains, states, rates, N, sigma, period):
    for i in range(e.shape[0]):
        beta, K, phi, gamma = gains[i, 0], gains[i, 1], gains[i, 2], gains[i, 3]
        ed = e_dot[i]
        s = e[i] + math.copysign(abs(ed) ** gamma, ed) / beta
        switch = switching(s, phi)
        N[i] = -m33 * (f_r[i] - r_d_dot[i] + beta / gamma * math.copysign(abs(ed) ** (2.0 - gamma), ed)
                       + K * switch)
        sigma[i] = s


class TSMC(HeadingLaw):
    name = "tsmc"
    title = "terminal SMC (nonsingular)"
    GAINS = {
        "beta": Gain(1.0, "rad^(gamma-1)/s^gamma", 1e-3, 100.0,
                     "terminal surface gain: s = e + sig(e_dot)^gamma / beta"),
        "K": Gain(0.5, "rad/s^2", 0.0, 100.0, "switching (hitting) gain"),
    }
    OPTIONS = {
        "boundary_layer": Gain(0.05, "rad", 0.0, 10.0, "Phi of sat(s/Phi); 0 = pure sign"),
        "gamma": Gain(5.0 / 3.0, "", 1.01, 1.99, "p/q in (1, 2)"),
    }
    kernel = _tsmc_kernel
