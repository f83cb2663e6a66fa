"""Intrinsic paths (θ = s) with piecewise-linear curvature: clothoid pieces and the bulb turn
(docs/model.md §2.3).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import fresnel

from auv_mj.errors import ConfigError
from auv_mj.guidance.path_base import TWO_PI, Path, PathPoint, _point, _real
from auv_mj.layout import Layout

__all__ = ["ClothoidPath", "BulbTurn"]

# Built-in path parameters (SI units).
BULB_LEG_LENGTH = 60.0          # [m]  entry leg
BULB_RADIUS = 40.0              # [m]  radius of the lobe's circular arc
BULB_CLOTHOID_LENGTH = 20.0     # [m]  each of the two transition clothoids
BULB_TURN = 1.5 * math.pi       # [rad] total (left) turning, 270°
BULB_RETURN_LENGTH = 60.0       # [m]  return leg


# --------------------------------------------------------------------------- #
# Intrinsic paths (θ = s): piecewise-linear curvature
# --------------------------------------------------------------------------- #
# The per-piece parameter table of a ClothoidPath (one gather per call), one row per piece: start
# arc length, start curvature, half and full curvature rate, start heading; anchor point (the start,
# or an arc's centre), line flag and unit tangent, arc radius; clothoid flag and its Fresnel scale a,
# t0, sign of the curvature rate, C(t0), S(t0) and the rotation to the inflection point. Fields a
# piece kind does not use stay 0 (the clothoid terms are masked by the flag).
_PIECE = Layout("clothoid_piece", ("s0", "k0", "half_kk", "kk", "psi0", "anchor_x", "anchor_y", "line",
                                   "tangent_x", "tangent_y", "radius", "fresnel", "fresnel_a", "fresnel_t0",
                                   "fresnel_sign", "fresnel_c0", "fresnel_s0", "fresnel_cos", "fresnel_sin"))


class ClothoidPath(Path):
    """Intrinsic curve with continuous, piecewise-linear curvature; θ = s [m].

    The curvature is linear in s between knots: ``κ(s)`` goes from
    ``kappas[j]`` to ``kappas[j+1]`` over ``lengths[j]``.  Each piece is a line
    (κ ≡ 0), a circular arc (κ constant) or a clothoid (κ linear in s), with
    positions in closed form: lines and arcs elementarily, clothoids by scaled
    and rotated Fresnel integrals (``scipy.special.fresnel``); there is no
    numerical integration.  ``ψ_F(s) = heading + ∫κ ds`` is piecewise
    quadratic and exact.  dc_c/ds is piecewise constant and **jumps at the
    knots**.  Speed is 1; ``arc_length`` and ``theta_at`` are the identity.
    Open (extended straight along the end tangents) or, with ``closed=True``,
    a closed loop lapped with period :attr:`length` (ψ_F gains the net turning
    per lap).  :meth:`evaluate` uses the closed forms (it agrees with the
    generic formulas of :meth:`Path.evaluate` to rounding).

    A zero-length piece is allowed and represents a curvature jump.

    Parameters
    ----------
    lengths : sequence of float
        Piece lengths [m], ≥ 0, total > 0.
    kappas : sequence of float
        Curvature at the ``len(lengths) + 1`` knots [1/m].
    start : (float, float)
        Start point [m].
    heading : float
        Initial tangent angle [rad].
    closed : bool
        The curve is a loop: its end must meet its start (to 1e-9 of the
        length) with the same tangent (net turning a multiple of 2π).
    name : str

    Attributes
    ----------
    knots : ndarray
        Arc length at the piece joints, including 0 and :attr:`length` [m]
        (zero-length pieces removed).

    Notes
    -----
    A clothoid piece ``κ = κ₀ + k σ`` has ``ψ = φ + (k/2)(σ + κ₀/k)²``, so with
    ``a = sqrt(π/|k|)`` and ``t = (σ + κ₀/k)/a`` its displacement is
    ``a R(φ) [C(t) − C(t₀), sgn(k) (S(t) − S(t₀))]``, with C, S the Fresnel
    integrals and R(φ) the rotation by φ (the heading at the inflection
    point).  This is accurate to ~1e-13 m when the inflection point is within
    a few ``a`` of the piece, as for transition clothoids; an arc's position
    is ``centre − (1/κ) n(ψ)``, accurate to ~1e-16/|κ| m.
    """

    PIECE = _PIECE
    _S0, _K0, _HK, _KK, _PSI0 = (_PIECE.col(f) for f in ("s0", "k0", "half_kk", "kk", "psi0"))
    _AX, _AY, _B, _UX, _UY, _RR = (_PIECE.col(f) for f in ("anchor_x", "anchor_y", "line", "tangent_x",
                                                           "tangent_y", "radius"))
    _F, _FA, _FT0, _FSG, _FC0, _FS0, _FCP, _FSP = (_PIECE.col(f) for f in (
        "fresnel", "fresnel_a", "fresnel_t0", "fresnel_sign", "fresnel_c0", "fresnel_s0", "fresnel_cos", "fresnel_sin"))

    def __init__(self, lengths, kappas, start=(0.0, 0.0), heading: float = 0.0, *, closed: bool = False,
                 name: str = "clothoid"):
        lengths = [_real(v, f"lengths[{j}]", ge=0.0) for j, v in enumerate(lengths)]
        kappas = [_real(v, f"kappas[{j}]") for j, v in enumerate(kappas)]
        if len(kappas) != len(lengths) + 1:
            raise ConfigError(f"need len(lengths) + 1 = {len(lengths) + 1} knot curvatures (got {len(kappas)})",
                              key="kappas")
        if not sum(lengths) > 0.0:
            raise ConfigError(f"total length must be > 0 (got {sum(lengths)!r})", key="lengths")
        self.start = _point(start, "start")
        self.heading = _real(heading, "heading")
        pieces = [(lengths[j], kappas[j], kappas[j + 1]) for j in range(len(lengths)) if lengths[j] > 0.0]
        rows = np.zeros((len(pieces), self.PIECE.size))
        s0, p0, psi0 = 0.0, self.start.copy(), self.heading
        for j, (L, ka, kb) in enumerate(pieces):
            rows[j] = self._piece_row(s0, p0, psi0, ka, (kb - ka) / L)
            p0 = self._positions(rows[j : j + 1], np.array([L]))[0]
            psi0 = psi0 + L * (ka + 0.5 * (kb - ka))
            s0 += L
        rows.setflags(write=False)
        self._rows = rows
        self._s_inner = np.ascontiguousarray(rows[1:, self._S0])   # searchsorted here gives the piece index
        self.knots = np.append(rows[:, self._S0], s0)
        self.knots.setflags(write=False)
        self._turn = psi0 - self.heading                            # net turning of one traversal [rad]
        if closed:
            gap = float(np.hypot(*(p0 - self.start)))
            laps = round(self._turn / TWO_PI)
            if gap > 1e-9 * max(s0, 1.0) or abs(self._turn - TWO_PI * laps) > 1e-9:
                raise ConfigError(f"a closed curve must end where it starts with the same tangent "
                                  f"(gap {gap:.3g} m, net turning {self._turn:.6g} rad)", key="closed")
            self._turn = TWO_PI * laps
        super().__init__(name, bool(closed), 0.0, s0)

    @classmethod
    def _piece_row(cls, s0, p0, psi0, k0, kk) -> np.ndarray:
        """Parameter-table row of a piece starting at arc length s0, point p0, heading psi0."""
        r = np.zeros(cls.PIECE.size)
        c0, sn0 = math.cos(psi0), math.sin(psi0)
        r[[cls._S0, cls._K0, cls._HK, cls._KK, cls._PSI0]] = s0, k0, 0.5 * kk, kk, psi0
        r[[cls._AX, cls._AY, cls._UX, cls._UY]] = p0[0], p0[1], c0, sn0
        if kk != 0.0:                                            # clothoid
            a = math.sqrt(math.pi / abs(kk))
            t0 = (k0 / kk) / a
            S0, C0 = fresnel(t0)
            phi = psi0 - 0.5 * k0 * k0 / kk                      # heading at the inflection point
            r[[cls._F, cls._FA, cls._FT0, cls._FSG, cls._FC0, cls._FS0, cls._FCP, cls._FSP]] = (
                1.0, a, t0, math.copysign(1.0, kk), C0, S0, math.cos(phi), math.sin(phi))
        elif k0 != 0.0:                                          # arc: anchor at the centre
            R = 1.0 / k0
            r[[cls._AX, cls._AY, cls._RR]] = p0[0] - R * sn0, p0[1] + R * c0, R
        else:                                                    # line
            r[cls._B] = 1.0
        return r

    @classmethod
    def _positions(cls, r, sig, psi=None):
        """Positions ``(..., 2)`` [m] from table rows ``r`` at offsets ``sig`` into the pieces."""
        if psi is None:
            psi = r[..., cls._PSI0] + sig * (r[..., cls._K0] + r[..., cls._HK] * sig)
        bs, rr = r[..., cls._B] * sig, r[..., cls._RR]
        px = r[..., cls._AX] + bs * r[..., cls._UX] + rr * np.sin(psi)
        py = r[..., cls._AY] + bs * r[..., cls._UY] - rr * np.cos(psi)
        f = r[..., cls._F]
        if f.any():
            a = np.where(f > 0.0, r[..., cls._FA], 1.0)          # a = 0 off clothoids: masked by f
            S, C = fresnel(r[..., cls._FT0] + sig / a)
            dC = C - r[..., cls._FC0]
            dS = r[..., cls._FSG] * (S - r[..., cls._FS0])
            fa, cp, sp = f * a, r[..., cls._FCP], r[..., cls._FSP]
            px = px + fa * (cp * dC - sp * dS)
            py = py + fa * (sp * dC + cp * dS)
        return np.stack([px, py], axis=-1)

    def _state(self, s):
        """Table rows, offset into the piece, ψ, κ and dκ/ds at arc length ``s`` (inside the path)."""
        r = self._rows[np.searchsorted(self._s_inner, s, side="right")]
        sig = s - r[..., self._S0]
        k0, kk = r[..., self._K0], r[..., self._KK]
        psi = r[..., self._PSI0] + sig * (k0 + r[..., self._HK] * sig)
        return r, sig, psi, k0 + kk * sig, kk

    @property
    def length(self) -> float:
        return self.theta_end

    def _laps(self, theta):
        """(laps, θ within the first lap) of a closed curve; (0, θ) for an open one."""
        if not self.closed:
            return 0.0, theta
        k = np.floor(theta / self.theta_end)
        return k, np.clip(theta - k * self.theta_end, 0.0, self.theta_end)

    def _derivatives(self, theta):
        theta = self._laps(theta)[1]
        r, sig, psi, kappa, kk = self._state(theta)
        c, s = np.cos(psi), np.sin(psi)
        pos = self._positions(r, sig, psi)
        k2 = kappa * kappa
        out = np.empty((4,) + theta.shape + (2,))
        out[0] = pos
        out[1, ..., 0], out[1, ..., 1] = c, s                       # t = (cos ψ, sin ψ)
        out[2, ..., 0], out[2, ..., 1] = -kappa * s, kappa * c      # κ n
        out[3, ..., 0], out[3, ..., 1] = -kk * s - k2 * c, kk * c - k2 * s   # κ′ n − κ² t
        return out[0], out[1], out[2], out[3]

    def evaluate(self, theta) -> PathPoint:
        """Closed-form :meth:`Path.evaluate` (θ = s): ψ_F, c_c and dc_c/ds from the curvature profile."""
        theta = np.asarray(theta, dtype=float)
        if self.closed:
            laps, tc = self._laps(theta)
            r, sig, psi, kappa, kk = self._state(tc)
            pos = self._positions(r, sig, psi)
            return PathPoint(pos[..., 0], pos[..., 1], psi + laps * self._turn, kappa, kk, np.ones_like(theta))
        tc = np.minimum(np.maximum(theta, 0.0), self.theta_end)
        r, sig, psi, kappa, kk = self._state(tc)
        pos = self._positions(r, sig, psi)
        x, y = pos[..., 0], pos[..., 1]
        dt = theta - tc
        if dt.any():                                             # straight extension
            x, y = x + dt * np.cos(psi), y + dt * np.sin(psi)
            out = dt != 0.0
            kappa, kk = np.where(out, 0.0, kappa), np.where(out, 0.0, kk)
        return PathPoint(x, y, psi, kappa, kk, np.ones_like(theta))

    def _tangent_angle(self, tc, d1):
        laps, tc = self._laps(tc)
        return self._state(tc)[2] + laps * self._turn

    def arc_length(self, theta):
        return np.asarray(theta, dtype=float) + 0.0

    def theta_at(self, s):
        return np.asarray(s, dtype=float) + 0.0

    def _end_speed(self, end):
        return 1.0


class BulbTurn(ClothoidPath):
    """Bulb turn: straight leg, a left lobe of ``turn`` radians, return leg.

    An intrinsic curve (θ = s [m]) with continuous curvature, from the start
    ``start`` heading ``heading``:

    1. line, ``leg_length`` (κ = 0);
    2. clothoid, ``clothoid_length``: κ ramps 0 → 1/R (turns L_c/(2R));
    3. circular arc of radius R: κ = 1/R, length R·turn − L_c;
    4. clothoid, ``clothoid_length``: κ ramps 1/R → 0;
    5. line, ``return_length``.

    With the defaults (60 m legs, R = 40 m, 20 m clothoids, 270° turn) the
    path starts at the origin heading +x, loops up and back counter-clockwise
    and leaves heading −y, its return leg crossing the entry leg at a right
    angle at (29.56, 0), 30.44 m into the return leg; the lobe reaches
    x ≈ 110.0 m and y ≈ 80.4 m; length 328.50 m, max c_c = 1/40 1/m.  dc_c/ds is
    ±1/(R L_c) on the clothoids and 0 elsewhere; it jumps at the joints
    (:attr:`knots`).

    Parameters
    ----------
    leg_length : float
        Entry leg [m], ≥ 0.
    radius : float
        Arc radius R [m], > 0.
    clothoid_length : float
        Length of each clothoid L_c [m], ≥ 0 (0 gives a C¹ line–arc–line path
        with curvature jumps).
    turn : float
        Total left turning [rad], ≥ L_c/R.
    return_length : float
        Return leg [m], ≥ 0.
    start, heading, name
        As for :class:`ClothoidPath`.
    """

    def __init__(
        self,
        leg_length: float = BULB_LEG_LENGTH,
        radius: float = BULB_RADIUS,
        clothoid_length: float = BULB_CLOTHOID_LENGTH,
        turn: float = BULB_TURN,
        return_length: float = BULB_RETURN_LENGTH,
        start=(0.0, 0.0),
        heading: float = 0.0,
        *,
        name: str = "bulb-turn",
    ):
        self.leg_length = _real(leg_length, "leg_length", ge=0.0)
        self.radius = _real(radius, "radius", gt=0.0)
        self.clothoid_length = _real(clothoid_length, "clothoid_length", ge=0.0)
        self.return_length = _real(return_length, "return_length", ge=0.0)
        self.turn = _real(turn, "turn", gt=0.0)
        min_turn = self.clothoid_length / self.radius
        if self.turn < min_turn:
            raise ConfigError(
                f"must be >= clothoid_length/radius = {min_turn:.6g} rad (got {self.turn!r})", key="turn"
            )
        R, Lc = self.radius, self.clothoid_length
        arc = R * self.turn - Lc
        super().__init__(
            [self.leg_length, Lc, arc, Lc, self.return_length],
            [0.0, 0.0, 1.0 / R, 1.0 / R, 0.0, 0.0],
            start,
            heading,
            name=name,
        )

