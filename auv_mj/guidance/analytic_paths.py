"""Analytic paths in closed form: line, circle, ellipse, sinusoid (docs/model.md §2.3).

Each is a `auv_mj.guidance.path_base.Path` in its native parameter θ (see that module for the
geometry and the domains).
"""

from __future__ import annotations

import math

import numpy as np

from auv_mj.guidance.path_base import TWO_PI, Path, _combine, _point, _real

__all__ = ["Line", "Circle", "Ellipse", "Sinusoid"]

# Built-in path parameters (SI units).
PAPER_ELLIPSE_A = 80.0          # [m]  semi-axis along x of the paper's "circular" path
PAPER_ELLIPSE_B = 50.0          # [m]  semi-axis along y
CIRCLE_RADIUS = 50.0            # [m]
SINUSOID_AMPLITUDE = 20.0       # [m]
SINUSOID_WAVELENGTH = 200.0     # [m]
SINUSOID_X_LENGTH = 800.0       # [m]  > 630 s × 1 m/s mission
PAPER_LINE_LENGTH = 800.0       # [m]
PAPER_LINE_HEADING = math.atan2(50.0, 80.0)   # [rad] y_d/x_d = 50/80 (≈ 0.5586 rad, 32.0°)


def _ellipse_coefficients(a: float, b: float) -> np.ndarray:
    """Coefficients of x = a sin θ, y = b (1 − cos θ) on the basis (sin θ, cos θ, sin²(θ/2))."""
    #                  x     y      x′   y′    x″   y″    x‴   y‴
    return np.array([[a,   0.0,   0.0, b,   -a,  0.0,  0.0, -b],     # sin θ
                     [0.0, 0.0,   a,   0.0, 0.0, b,   -a,   0.0],    # cos θ
                     [0.0, 2 * b, 0.0, 0.0, 0.0, 0.0,  0.0, 0.0]])   # sin²(θ/2) (1 − cos θ = 2 sin²(θ/2))



# --------------------------------------------------------------------------- #
# Analytic paths
# --------------------------------------------------------------------------- #
class Line(Path):
    """Straight segment ``p(θ) = start + θ (cos h, sin h)``, θ = s ∈ [0, length] [m].

    Parameters
    ----------
    start : (float, float)
        Start point [m], inertial frame.
    heading : float
        Direction h [rad], counter-clockwise from +x.  ψ_F = h everywhere.
    length : float
        Length [m], > 0.  Beyond the ends the line simply continues.
    name : str
    """

    def __init__(self, start=(0.0, 0.0), heading: float = 0.0, length: float = 100.0, *, name: str = "line"):
        self.start = _point(start, "start")
        self.heading = _real(heading, "heading")
        L = _real(length, "length", gt=0.0)
        (x0, y0), ux, uy = self.start, math.cos(self.heading), math.sin(self.heading)
        #                    x   y   x′  y′  x″ … y‴
        self._K = np.array([[x0, y0, ux, uy, 0, 0, 0, 0],      # 1
                            [ux, uy, 0, 0, 0, 0, 0, 0]],       # θ
                           dtype=float)
        super().__init__(name, False, 0.0, L)

    @property
    def length(self) -> float:
        return self.theta_end

    def _derivatives(self, theta):
        return _combine(theta.shape, (1.0, theta), self._K)

    def _extended(self, theta):  # the formula is its own straight extension
        return (theta, *self._derivatives(theta))

    def _tangent_angle(self, tc, d1):
        return np.full(np.shape(tc), self.heading)

    def arc_length(self, theta):
        return np.asarray(theta, dtype=float) + 0.0

    def theta_at(self, s):
        return np.asarray(s, dtype=float) + 0.0


class Circle(Path):
    """Counter-clockwise circle ``x = R sin θ, y = R (1 − cos θ)``, θ ∈ [0, 2π) [rad].

    Starts at the origin heading +x; centre (0, R).  ψ_F = θ, c_c = 1/R,
    s = Rθ.  Closed.

    Parameters
    ----------
    radius : float
        R [m], > 0.
    name : str
    """

    def __init__(self, radius: float = CIRCLE_RADIUS, *, name: str = "circle"):
        self.radius = _real(radius, "radius", gt=0.0)
        self._K = _ellipse_coefficients(self.radius, self.radius)
        super().__init__(name, True, 0.0, TWO_PI)

    @property
    def length(self) -> float:
        return TWO_PI * self.radius

    def _derivatives(self, theta):
        h = np.sin(0.5 * theta)
        return _combine(theta.shape, (np.sin(theta), np.cos(theta), h * h), self._K)

    def _tangent_angle(self, tc, d1):
        return tc + 0.0

    def arc_length(self, theta):
        return self.radius * np.asarray(theta, dtype=float)

    def theta_at(self, s):
        return np.asarray(s, dtype=float) / self.radius


class Ellipse(Path):
    """Ellipse ``x = a sin θ, y = b (1 − cos θ)``, θ ∈ [0, 2π) [rad], closed, CCW.

    The paper's "circular" reference, typo-corrected (docs/model.md
    §3.8 item 19): it starts at the origin heading +x, centre (0, b).
    Curvature ``c_c = ab / (a² cos²θ + b² sin²θ)^{3/2}``; for a = 80, b = 50
    m it spans [0.0078, 0.032] 1/m (minimum radius 31.25 m).  Arc length is
    tabulated (it is an incomplete elliptic integral of the second kind).

    Parameters
    ----------
    a, b : float
        Semi-axes along x and y [m], > 0.
    name : str
    """

    def __init__(self, a: float = PAPER_ELLIPSE_A, b: float = PAPER_ELLIPSE_B, *, name: str = "ellipse"):
        self.a = _real(a, "a", gt=0.0)
        self.b = _real(b, "b", gt=0.0)
        self._K = _ellipse_coefficients(self.a, self.b)
        super().__init__(name, True, 0.0, TWO_PI)
        self._tables  # noqa: B018  (build now: no first-call latency inside a control loop)

    def _derivatives(self, theta):
        h = np.sin(0.5 * theta)
        return _combine(theta.shape, (np.sin(theta), np.cos(theta), h * h), self._K)

    def _tangent_angle(self, tc, d1):
        # p′ = (a cos θ, b sin θ) lies in θ's quadrant, so |ψ_F − θ| < π/2: θ picks the branch.
        a = np.arctan2(d1[..., 1], d1[..., 0])
        return a + TWO_PI * np.rint((tc - a) * (1.0 / TWO_PI))


class Sinusoid(Path):
    """Sinusoid ``x = θ, y = A sin(2πθ/λ)``, θ = x ∈ [0, x_length] [m], open.

    The "nonlinear" path of docs/model.md §3.8 item 20.  Starts at the origin
    with ψ_F = atan(Aω), ω = 2π/λ; curvature
    ``c_c = −Aω² sin(ωθ) / (1 + A²ω² cos²(ωθ))^{3/2}``, max |c_c| = Aω² at
    the crests.  Arc length is tabulated.

    Parameters
    ----------
    amplitude : float
        A [m], ≥ 0 (0 gives a straight line).
    wavelength : float
        λ [m], > 0.
    x_length : float
        Extent along x [m], > 0.
    name : str
    """

    def __init__(
        self,
        amplitude: float = SINUSOID_AMPLITUDE,
        wavelength: float = SINUSOID_WAVELENGTH,
        x_length: float = SINUSOID_X_LENGTH,
        *,
        name: str = "sinusoid",
    ):
        self.amplitude = _real(amplitude, "amplitude", ge=0.0)
        self.wavelength = _real(wavelength, "wavelength", gt=0.0)
        self.x_length = _real(x_length, "x_length", gt=0.0)
        A = self.amplitude
        w = self._omega = TWO_PI / self.wavelength
        #                  x    y    x′   y′     x″   y″          x‴   y‴
        self._K = np.array([[0.0, 0.0, 1.0, 0.0,   0.0, 0.0,        0.0, 0.0],            # 1
                            [1.0, 0.0, 0.0, 0.0,   0.0, 0.0,        0.0, 0.0],            # θ
                            [0.0, A,   0.0, 0.0,   0.0, -A * w * w, 0.0, 0.0],            # sin ωθ
                            [0.0, 0.0, 0.0, A * w, 0.0, 0.0,        0.0, -A * w**3]])     # cos ωθ
        super().__init__(name, False, 0.0, self.x_length)
        self._tables  # noqa: B018  (build now)

    def _derivatives(self, theta):
        wt = self._omega * theta
        return _combine(theta.shape, (1.0, theta, np.sin(wt), np.cos(wt)), self._K)

