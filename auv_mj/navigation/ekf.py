"""The extended Kalman filter's kernels: time update from the vehicle model and Joseph-form updates.

docs/model.md §8.2-§8.4. State `STATE` (n = 11): x, y, psi, u, v, r, V_x, V_y, b_g, x_ping, y_ping.

Time update (Heun's second-order step over the control period T, the thrusts of the last command
held; the covariance with the first-order transition matrix):

    eta_dot = R(psi) nu                      (x, y, psi; kinematics)
    nu_dot  = f_nu(psi, nu, V_c, tau)        the nominal vehicle model (`dynamics.derivative`) with
                                             the current V_c as a state: M nu_r_dot + C nu_r + D nu_r = tau
    V_c, b_g, clone: constant (random walks)

    x_{k+1} = x_k + T/2 (f(x_k) + f(x_k + T f(x_k))),   F = I + T A,   A = df/dx (analytic, `jacobian`)
    P_{k+1} = F P_k F^T + Q T,       Q = diag(q_pos^2, q_pos^2, q_psi^2, q_v^2, q_v^2, q_r^2, q_c^2, q_c^2, q_b^2, 0, 0)

Measurement update (`update`, m = 1 or 2 rows of H, innovation nu = z - h(x), R diagonal):

    S = H P H^T + R,   NIS = nu^T S^-1 nu   (rejected when above the chi-square gate)
    K = P H^T S^-1,    x <- x + K nu
    P <- (I - K H) P (I - K H)^T + K R K^T   (Joseph form)

Both covariance updates are symmetric for any P and K, and are formed as their upper triangles
and mirrored, so P stays exactly symmetric. The Joseph form is evaluated expanded,
P - K (H P) - q K^T + K R K^T with q = (I - K H) P H^T, in O(n^2 m) operations instead of O(n^3).
The kernels visit only the structural non-zeros of A (`_A_LO`, `_A_HI`: `predict` writes its sums
out over them) and of H (one or two unit entries per row, so P H^T is a column pick); the terms
they skip are exact zeros.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from auv_mj.jit import kernel
from auv_mj.navigation.layout import STATE
from auv_mj.physics.dynamics import P as _P
from auv_mj.physics.dynamics import derivative

__all__ = ["NX", "jacobian", "predict", "update", "clone_position", "drop_clone", "wrap"]

NX = STATE.size
_S = STATE.index
_XC, _YC = _S.x_ping, _S.y_ping
assert (_XC, _YC) == (NX - 2, NX - 1), "the position clone must be the last two states (predict's and update's nx)"
#: the structural non-zeros of `jacobian`'s A, row j in columns [_A_LO[j], _A_HI[j]) (of psi, u, v,
#: r, V_x, V_y): x_dot and y_dot depend on psi, u, v; psi_dot on r; u_dot, v_dot, r_dot on all six
_A_LO = (0, 0, 3, 0, 0, 0)
_A_HI = (3, 3, 4, 6, 6, 6)


@njit(cache=True, inline="always")
def wrap(a):
    """Angle in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True, inline="always")
def _times_ht(P, H, m, out, nx):
    """out[:, :m] <- P H^T for the m rows of H (NX, m), visiting only H's non-zero entries.

    Every H of the filter has one or two unit entries per row, so this is a column pick (or the
    sum of two), O(NX m) instead of O(NX^2 m). The sums run over the non-zero columns in the same
    ascending order as the dense product, which only adds exact zeros besides: the result is the
    dense product's bit for bit (finite P). Only the leading `nx` states take part (`update`)."""
    for i in range(m):
        for a in range(nx):
            out[a, i] = 0.0
        for b in range(nx):
            h = H[i, b]
            if h != 0.0:
                for a in range(nx):
                    out[a, i] += P[a, b] * h


@kernel
def jacobian(prm, xh, A):
    """A = d f / d x of the time update's continuous model at `xh`, rows x..r (6), columns psi..V_y
    (6: psi, u, v, r, V_x, V_y); A (6, 6) written. docs/model.md §8.2 lists each entry."""
    psi, u, v, r, cx, cy = xh[_S.psi], xh[_S.u], xh[_S.v], xh[_S.r], xh[_S.current_x], xh[_S.current_y]
    c, s = math.cos(psi), math.sin(psi)
    m11, m22, m33 = prm[_P.m11], prm[_P.m22], prm[_P.m33]
    uc, vc = c * cx + s * cy, -s * cx + c * cy          # current in the body frame
    ur, vr = u - uc, v - vc                              # relative velocity
    e11 = prm[_P.X_u] + 2.0 * prm[_P.X_uu] * abs(ur)     # d(d11(ur) ur)/d ur
    e22 = prm[_P.Y_v] + 2.0 * prm[_P.Y_vv] * abs(vr)
    e33 = prm[_P.N_r] + 2.0 * prm[_P.N_rr] * abs(r)
    # d(ur, vr, uc, vc)/d(psi, u, v, r, V_x, V_y)
    j_ur = (-vc, 1.0, 0.0, 0.0, -c, -s)
    j_vr = (uc, 0.0, 1.0, 0.0, s, -c)
    j_uc = (vc, 0.0, 0.0, 0.0, c, s)
    j_vc = (-uc, 0.0, 0.0, 0.0, -s, c)
    # kinematics: x_dot = c u - s v, y_dot = s u + c v, psi_dot = r
    for j in range(6):
        for m in range(6):
            A[j, m] = 0.0
    A[0, 0], A[0, 1], A[0, 2] = -s * u - c * v, c, -s
    A[1, 0], A[1, 1], A[1, 2] = c * u - s * v, s, c
    A[2, 3] = 1.0
    # u_dot = (X - d11 ur + m22 vr r)/m11 + r vc
    g_ur, g_vr, g_r = -e11 / m11, m22 * r / m11, m22 * vr / m11 + vc
    # v_dot = (Y - d22 vr - m11 ur r)/m22 - r uc
    h_ur, h_vr, h_r = -m11 * r / m22, -e22 / m22, -m11 * ur / m22 - uc
    # r_dot = (N - (m22 - m11) ur vr - d33 r)/m33
    q_ur, q_vr, q_r = -(m22 - m11) * vr / m33, -(m22 - m11) * ur / m33, -e33 / m33
    for m in range(6):
        A[3, m] = g_ur * j_ur[m] + g_vr * j_vr[m] + r * j_vc[m]
        A[4, m] = h_ur * j_ur[m] + h_vr * j_vr[m] - r * j_uc[m]
        A[5, m] = q_ur * j_ur[m] + q_vr * j_vr[m]
    A[3, 3] += g_r
    A[4, 3] += h_r
    A[5, 3] += q_r


@kernel
def predict(xh, P, prm, T, t_port, t_stbd, qd, A, FP, nx=NX):
    """Time update over T [s] with the thrusts (t_port, t_stbd) [N] held (module docstring); `qd`
    (NX,) the discrete process-noise variances Q T; A (6, 6) and FP (NX, NX) scratch.

    Only the leading `nx` states take part: with the position clone inactive (`drop_clone`: its
    rows and columns zero, unit variance, no process noise) ``nx = NX - 2`` gives the same P."""
    jacobian(prm, xh, A)
    cx, cy = xh[_S.current_x], xh[_S.current_y]
    f = derivative(prm, False, xh[_S.psi], xh[_S.u], xh[_S.v], xh[_S.r], 0.0, 0.0, t_port, t_stbd, cx, cy,
                   0.0, 0.0, 0.0)
    g = derivative(prm, False, xh[_S.psi] + T * f[2], xh[_S.u] + T * f[3], xh[_S.v] + T * f[4],
                   xh[_S.r] + T * f[5], 0.0, 0.0, t_port, t_stbd, cx, cy, 0.0, 0.0, 0.0)
    for j in range(6):
        xh[j] += 0.5 * T * (f[j] + g[j])
    # F = I + T A with A non-zero in rows 0..5, columns 2..7 (psi .. V_y): FP = P + T A P, whose
    # rows 6.. are P's (only rows 0..5 are formed, in FP). Row j of A has its structural non-zeros
    # in columns [_A_LO[j], _A_HI[j]) (`jacobian`): rows 0-1 (x_dot, y_dot) in psi, u, v; row 2
    # (psi_dot) in r; rows 3-5 in all six. The sums are written out over exactly those, each in
    # ascending order from 0.0 as a loop over them would add: the terms left out are exact zeros,
    # so FP equals the dense product bit for bit (finite P). Straight-line code over a column's
    # six loads instead of loops over each row's bounds: the whole prediction 0.29 -> 0.26 us
    # without the clone, 0.36 -> 0.28 us with it (docs/architecture.md §4).
    a00, a01, a02 = A[0, 0], A[0, 1], A[0, 2]
    a10, a11, a12 = A[1, 0], A[1, 1], A[1, 2]
    a23 = A[2, 3]
    a30, a31, a32, a33, a34, a35 = A[3, 0], A[3, 1], A[3, 2], A[3, 3], A[3, 4], A[3, 5]
    a40, a41, a42, a43, a44, a45 = A[4, 0], A[4, 1], A[4, 2], A[4, 3], A[4, 4], A[4, 5]
    a50, a51, a52, a53, a54, a55 = A[5, 0], A[5, 1], A[5, 2], A[5, 3], A[5, 4], A[5, 5]
    for b in range(nx):
        p2, p3, p4, p5, p6, p7 = P[2, b], P[3, b], P[4, b], P[5, b], P[6, b], P[7, b]
        FP[0, b] = P[0, b] + T * (((0.0 + a00 * p2) + a01 * p3) + a02 * p4)
        FP[1, b] = P[1, b] + T * (((0.0 + a10 * p2) + a11 * p3) + a12 * p4)
        FP[2, b] = P[2, b] + T * (0.0 + a23 * p5)
        FP[3, b] = P[3, b] + T * ((((((0.0 + a30 * p2) + a31 * p3) + a32 * p4) + a33 * p5) + a34 * p6) + a35 * p7)
        FP[4, b] = P[4, b] + T * ((((((0.0 + a40 * p2) + a41 * p3) + a42 * p4) + a43 * p5) + a44 * p6) + a45 * p7)
        FP[5, b] = P[5, b] + T * ((((((0.0 + a50 * p2) + a51 * p3) + a52 * p4) + a53 * p5) + a54 * p6) + a55 * p7)
    # P = FP F^T = FP + T FP A^T, symmetric, formed as its upper triangle and mirrored: the
    # 6 x 6 block of the vehicle states from FP's rows (entry (a, j) = FP[a, j] + T FP[a, 2:8] . A[j],
    # over row j's non-zeros in the same order as above); rows 0..5 beyond column 5 are FP's (A has
    # no rows there), and so by symmetry are columns 0..5 of the rows below; the block of the
    # constant states (rows and columns 6..) keeps P's values
    for a in range(6):
        f2, f3, f4, f5, f6, f7 = FP[a, 2], FP[a, 3], FP[a, 4], FP[a, 5], FP[a, 6], FP[a, 7]
        d0 = ((0.0 + f2 * a00) + f3 * a01) + f4 * a02
        d1 = ((0.0 + f2 * a10) + f3 * a11) + f4 * a12
        d2 = 0.0 + f5 * a23
        d3 = (((((0.0 + f2 * a30) + f3 * a31) + f4 * a32) + f5 * a33) + f6 * a34) + f7 * a35
        d4 = (((((0.0 + f2 * a40) + f3 * a41) + f4 * a42) + f5 * a43) + f6 * a44) + f7 * a45
        d5 = (((((0.0 + f2 * a50) + f3 * a51) + f4 * a52) + f5 * a53) + f6 * a54) + f7 * a55
        for j, d in ((0, d0), (1, d1), (2, d2), (3, d3), (4, d4), (5, d5)):
            if j >= a:
                v = FP[a, j] + T * d
                P[a, j] = v
                P[j, a] = v
        for b in range(6, nx):
            P[a, b] = FP[a, b]
            P[b, a] = FP[a, b]
    for a in range(nx):
        P[a, a] += qd[a]


@kernel
def update(xh, P, H, m, nu, R, gate, PHt, K, nx=NX):
    """Measurement update with the m (1 or 2) rows of H (2, NX), innovation nu (2,) and diagonal
    R (2,) (module docstring). PHt, K (NX, 2) scratch. Returns (NIS, accepted): a measurement whose
    NIS exceeds `gate` leaves the estimate unchanged. Only the leading `nx` states take part (as
    in `predict`; H must be zero beyond them)."""
    _times_ht(P, H, m, PHt, nx)
    s00 = R[0]
    for b in range(nx):
        if H[0, b] != 0.0:
            s00 += H[0, b] * PHt[b, 0]
    if m == 1:
        nis = nu[0] * nu[0] / s00
        if not nis <= gate:
            return nis, False
        for a in range(nx):
            K[a, 0] = PHt[a, 0] / s00
    else:
        s01, s11 = 0.0, R[1]
        for b in range(nx):
            if H[0, b] != 0.0:
                s01 += H[0, b] * PHt[b, 1]
            if H[1, b] != 0.0:
                s11 += H[1, b] * PHt[b, 1]
        det = s00 * s11 - s01 * s01
        i00, i01, i11 = s11 / det, -s01 / det, s00 / det
        nis = nu[0] * (i00 * nu[0] + i01 * nu[1]) + nu[1] * (i01 * nu[0] + i11 * nu[1])
        if not nis <= gate:
            return nis, False
        for a in range(nx):
            K[a, 0] = PHt[a, 0] * i00 + PHt[a, 1] * i01
            K[a, 1] = PHt[a, 0] * i01 + PHt[a, 1] * i11
    for a in range(nx):
        for i in range(m):
            xh[a] += K[a, i] * nu[i]
    # Joseph form P <- (I - K H) P (I - K H)^T + K R K^T, expanded: with H P = PHt^T and
    # q = (I - K H) P H^T = PHt - K (H P H^T),
    #     P <- P - K PHt^T - q K^T + K R K^T,
    # which is symmetric for any K; formed as its upper triangle and mirrored. Written out for
    # m = 1 and m = 2 (H P H^T = S - R) so that the loops over b compile to straight-line code.
    if m == 1:
        hph = s00 - R[0]
        for a in range(nx):
            ka = K[a, 0]
            qa = PHt[a, 0] - ka * hph
            kra = ka * R[0]
            for b in range(a, nx):
                v = P[a, b] - ka * PHt[b, 0] - qa * K[b, 0] + kra * K[b, 0]
                P[a, b] = v
                P[b, a] = v
    else:
        h00, h01, h11 = s00 - R[0], s01, s11 - R[1]
        for a in range(nx):
            ka0, ka1 = K[a, 0], K[a, 1]
            qa0 = PHt[a, 0] - (ka0 * h00 + ka1 * h01)
            qa1 = PHt[a, 1] - (ka0 * h01 + ka1 * h11)
            kra0, kra1 = ka0 * R[0], ka1 * R[1]
            for b in range(a, nx):
                v = (P[a, b] - (ka0 * PHt[b, 0] + ka1 * PHt[b, 1]) - (qa0 * K[b, 0] + qa1 * K[b, 1])
                     + (kra0 * K[b, 0] + kra1 * K[b, 1]))
                P[a, b] = v
                P[b, a] = v
    return nis, True


@kernel
def clone_position(xh, P):
    """Augment: (x_ping, y_ping) <- (x, y), with the covariance rows and columns copied (§8.4)."""
    xh[_XC], xh[_YC] = xh[_S.x], xh[_S.y]
    for b in range(NX):
        P[_XC, b] = P[_S.x, b]
        P[_YC, b] = P[_S.y, b]
    for a in range(NX):
        P[a, _XC] = P[a, _S.x]
        P[a, _YC] = P[a, _S.y]
    P[_XC, _XC], P[_YC, _YC] = P[_S.x, _S.x], P[_S.y, _S.y]
    P[_XC, _YC] = P[_S.x, _S.y]
    P[_YC, _XC] = P[_S.x, _S.y]


@kernel
def drop_clone(xh, P):
    """Marginalise the clone out: its rows and columns zero, unit variance (inactive, decoupled)."""
    for c in (_XC, _YC):
        for b in range(NX):
            P[c, b] = 0.0
            P[b, c] = 0.0
        P[c, c] = 1.0
        xh[c] = 0.0


def symmetric_pd(P: np.ndarray) -> bool:
    """True if P is symmetric (to 1e-12 relative) and positive definite (tests)."""
    if not np.allclose(P, P.T, rtol=0.0, atol=1e-12 * max(np.abs(P).max(), 1.0)):
        return False
    return bool(np.all(np.linalg.eigvalsh(P) > 0.0))
