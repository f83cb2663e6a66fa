"""Geometry tests for auv_mj.guidance.paths (tolerances from the math, see each comment)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import ellipeinc

from auv_mj.errors import ConfigError
from auv_mj.guidance.analytic_paths import Circle, Ellipse, Line, Sinusoid
from auv_mj.guidance.clothoid_paths import BulbTurn
from auv_mj.guidance.legs import WaypointLegs
from auv_mj.guidance.path_base import Path, PathPoint
from auv_mj.guidance.paths import PATHS, TWISTED_WAYPOINTS, make_path, path_from_config
from auv_mj.guidance.waypoint_paths import WaypointSpline, load_waypoints_csv

EPS = np.finfo(float).eps
FIELDS = ("x", "y", "psi", "kappa", "dkappa", "speed")
BUILTIN = ["paper-ellipse", "circle", "sinusoid", "bulb-turn", "twisted", "paper-line"]


def closed_loop() -> WaypointSpline:
    """A closed CCW periodic spline (generic tables, laps)."""
    return WaypointSpline([[0, 0], [60, -10], [110, 30], [90, 90], [20, 80], [-20, 40]], closed=True)


def spiral() -> WaypointSpline:
    """An open spline turning ~1.6 laps: ψ_F leaves (−π, π], exercising the generic unwrap table."""
    ang = np.linspace(0.0, 3.2 * math.pi, 13)
    r = 40.0 + 6.0 * ang
    return WaypointSpline(np.c_[r * np.sin(ang), r * (1 - np.cos(ang))])


def fd_dkappa(path: Path, s: np.ndarray, h: float = 1e-3) -> np.ndarray:
    """Central difference of κ(s) with respect to arc length."""
    return (path.at_arc_length(s + h).kappa - path.at_arc_length(s - h).kappa) / (2 * h)


# --------------------------------------------------------------------------- circle
def test_circle_geometry_and_laps():
    R = 50.0
    c = Circle(R)
    th = np.linspace(-20.0, 40.0, 2001)
    e = c.evaluate(th)
    np.testing.assert_allclose(e.kappa, 1 / R, rtol=1e-12)
    np.testing.assert_allclose(e.dkappa, 0.0, atol=1e-15)
    np.testing.assert_allclose(e.speed, R, rtol=1e-14)
    np.testing.assert_allclose(e.psi, th, rtol=0, atol=1e-13)
    np.testing.assert_allclose(np.hypot(e.x, e.y - R), R, rtol=1e-14)
    assert (float(c.evaluate(0.0).x), float(c.evaluate(0.0).y)) == (0.0, 0.0)
    assert c.closed and c.length == pytest.approx(2 * math.pi * R, rel=1e-15)
    np.testing.assert_allclose(c.arc_length(2 * math.pi * np.arange(-2, 5)), 2 * math.pi * R * np.arange(-2, 5),
                               rtol=1e-15)
    # ψ_F continuous across laps, from either side.
    k = np.arange(1, 11)
    for eps in (1e-9, -1e-9):
        np.testing.assert_allclose(c.evaluate(2 * math.pi * k + eps).psi, 2 * math.pi * k + eps, atol=1e-12)


def test_generic_tables_reproduce_circle_closed_forms():
    # The base-class arc-length table, Gauss–Legendre correction and Newton
    # inverse, run on a path whose answers are known exactly.
    c = Circle(30.0)
    th = np.linspace(-7.0, 25.0, 1001)
    # atol: s = k·length + s_lap loses a few ulps of one lap length (~1e-13 m) near lap boundaries.
    np.testing.assert_allclose(Path.arc_length(c, th), 30.0 * th, rtol=1e-13, atol=1e-11)
    np.testing.assert_allclose(Path.theta_at(c, 30.0 * th), th, rtol=0, atol=1e-13)
    assert Path.length.fget(c) == pytest.approx(60 * math.pi, rel=1e-14)


# --------------------------------------------------------------------------- ellipse
def test_ellipse_curvature_closed_form():
    a, b = 80.0, 50.0
    el = Ellipse(a, b)
    th = np.linspace(-10.0, 20.0, 3001)
    e = el.evaluate(th)
    kappa = a * b / (a**2 * np.cos(th) ** 2 + b**2 * np.sin(th) ** 2) ** 1.5
    np.testing.assert_allclose(e.kappa, kappa, rtol=1e-9)
    # Extremes b/a² = 0.0078 and a/b² = 0.032 1/m.
    np.testing.assert_allclose(el.evaluate([0.0, math.pi / 2]).kappa, [b / a**2, a / b**2], rtol=1e-14)
    np.testing.assert_allclose(e.x, a * np.sin(th), atol=1e-12)
    np.testing.assert_allclose(e.y, b * (1 - np.cos(th)), atol=1e-12)
    assert np.all(np.abs(np.diff(e.psi)) < 0.05)                         # continuous over 5 laps
    assert np.all(np.abs(e.psi - th) < math.pi / 2)                       # p′ is in θ's quadrant
    np.testing.assert_allclose(el.evaluate(th + 2 * math.pi).psi, e.psi + 2 * math.pi, atol=1e-12)
    np.testing.assert_allclose(np.tan(e.psi), b * np.tan(th) / a, rtol=1e-9, atol=1e-9)


def test_ellipse_dkappa_matches_finite_difference():
    el = Ellipse(80.0, 50.0)
    s = np.linspace(0.0, el.length, 97)
    # Central difference, h = 1e-3 m: truncation (h²/6)|κ‴| ≲ 1e-13, rounding ≈ eps·κ/h ≈ 1e-14.
    np.testing.assert_allclose(el.at_arc_length(s).dkappa, fd_dkappa(el, s), rtol=0, atol=1e-9)
    assert np.max(np.abs(el.at_arc_length(s).dkappa)) > 1e-4              # the test is not vacuous


def test_ellipse_arc_length_matches_elliptic_integral():
    a, b = 80.0, 50.0
    el = Ellipse(a, b)
    m = 1.0 - (b / a) ** 2
    th = np.linspace(-12.0, 30.0, 4001)                                   # several laps both ways
    ref = a * ellipeinc(th, m)                                            # ∫ √(a²cos² + b²sin²) dθ
    np.testing.assert_allclose(el.arc_length(th), ref, rtol=1e-12, atol=1e-10)
    assert el.length == pytest.approx(4 * a * ellipeinc(math.pi / 2, m), rel=1e-13)
    np.testing.assert_allclose(el.theta_at(el.arc_length(th)), th, rtol=0, atol=1e-12)
    assert np.all(np.diff(el.arc_length(th)) > 0)
    # a < b (the elliptic-integral parameter would be negative): check against quad.
    tall = Ellipse(30.0, 70.0)
    for t in (0.3, 2.0, 5.5):
        ref, _ = quad(lambda u: math.hypot(30 * math.cos(u), 70 * math.sin(u)), 0.0, t, epsabs=1e-13, epsrel=1e-13)
        assert float(tall.arc_length(t)) == pytest.approx(ref, rel=1e-12)


# --------------------------------------------------------------------------- sinusoid
def test_sinusoid_curvature_and_dkappa():
    A, lam = 20.0, 200.0
    w = 2 * math.pi / lam
    sn = Sinusoid(A, lam, 800.0)
    th = np.linspace(0.0, 800.0, 4001)
    e = sn.evaluate(th)
    kappa = -A * w**2 * np.sin(w * th) / (1 + A**2 * w**2 * np.cos(w * th) ** 2) ** 1.5
    np.testing.assert_allclose(e.kappa, kappa, rtol=1e-9, atol=1e-15)
    assert np.max(np.abs(e.kappa)) == pytest.approx(A * w**2, rel=1e-6)
    np.testing.assert_allclose(e.psi, np.arctan(A * w * np.cos(w * th)), atol=1e-14)
    np.testing.assert_allclose(e.y, A * np.sin(w * th), atol=1e-12)
    s = np.linspace(1.0, sn.length - 1.0, 101)
    # Same FD bound as for the ellipse.
    np.testing.assert_allclose(sn.at_arc_length(s).dkappa, fd_dkappa(sn, s), rtol=0, atol=1e-9)
    ref, _ = quad(lambda x: math.sqrt(1 + (A * w * math.cos(w * x)) ** 2), 0.0, 800.0, limit=200,
                  epsabs=1e-11, epsrel=1e-14)
    assert sn.length == pytest.approx(ref, rel=1e-12)
    np.testing.assert_allclose(sn.theta_at(sn.arc_length(th)), th, rtol=0, atol=1e-10)


# --------------------------------------------------------------------------- line
def test_line_and_paper_line():
    ln = Line((3.0, -2.0), 0.7, 50.0)
    th = np.linspace(-10.0, 60.0, 71)
    e = ln.evaluate(th)
    np.testing.assert_array_equal(e.psi, 0.7)
    np.testing.assert_array_equal(e.kappa, 0.0)
    np.testing.assert_array_equal(e.dkappa, 0.0)
    np.testing.assert_allclose(e.x, 3.0 + th * math.cos(0.7), atol=1e-13)
    np.testing.assert_allclose(ln.arc_length(th), th)
    pl = make_path("paper-line")
    assert pl.length == 800.0
    assert float(pl.evaluate(0.0).psi) == math.atan2(50.0, 80.0)
    xy = pl.sample(n=50)
    np.testing.assert_allclose(xy[:, 1], 5.0 / 8.0 * xy[:, 0], atol=1e-12)   # y_d = (5/8) x_d


# --------------------------------------------------------------------------- bulb turn
def test_bulb_turn_turning_and_curvature_profile():
    R, Lc = 40.0, 20.0
    b = BulbTurn(leg_length=60.0, radius=R, clothoid_length=Lc, return_length=60.0)
    assert b.length == pytest.approx(60 + Lc + (R * 1.5 * math.pi - Lc) + Lc + 60, rel=1e-15)
    np.testing.assert_allclose(b.knots, np.cumsum([0, 60, Lc, R * 1.5 * math.pi - Lc, Lc, 60]), rtol=1e-15)
    assert float(b.evaluate(b.length).psi - b.evaluate(0.0).psi) == pytest.approx(1.5 * math.pi, abs=1e-13)
    joints = b.knots[1:-1]
    d = 1e-7
    left, right = b.evaluate(joints - d).kappa, b.evaluate(joints + d).kappa
    np.testing.assert_allclose(left, right, rtol=0, atol=2 * d / (R * Lc) + 1e-15)   # |dκ/ds| ≤ 1/(R Lc)
    np.testing.assert_allclose(b.evaluate(joints).kappa, [0, 1 / R, 1 / R, 0], atol=1e-15)
    # Piecewise linear: at each piece's midpoint κ is the mean of the ends; dκ/ds constant per piece.
    mids = 0.5 * (b.knots[:-1] + b.knots[1:])
    ends = b.evaluate(b.knots).kappa
    np.testing.assert_allclose(b.evaluate(mids).kappa, 0.5 * (ends[:-1] + ends[1:]), atol=1e-15)
    np.testing.assert_allclose(b.evaluate(mids).dkappa, [0, 1 / (R * Lc), 0, -1 / (R * Lc), 0], atol=1e-17)
    # The closed forms agree with the generic §2.3 formulas fed by the derivatives.
    s = np.linspace(-5.0, b.length + 5.0, 3001)
    fast, generic = b.evaluate(s), Path.evaluate(b, s)
    for f in FIELDS:
        np.testing.assert_allclose(getattr(fast, f), getattr(generic, f), rtol=0, atol=1e-12, err_msg=f)
    dp = b.derivatives(s)[1]
    assert np.allclose(np.mod(np.arctan2(dp[:, 1], dp[:, 0]) - fast.psi + math.pi, 2 * math.pi) - math.pi, 0.0,
                       atol=1e-13)


def test_bulb_turn_positions():
    b = make_path("bulb-turn")
    joints = b.knots[1:-1]
    before = b.evaluate(np.nextafter(joints, -np.inf))          # formula of the piece ending there
    at = b.evaluate(joints)                                      # formula of the piece starting there
    np.testing.assert_allclose(np.c_[before.x, before.y], np.c_[at.x, at.y], rtol=0, atol=1e-9)
    # Unit speed: central difference of positions (h = 1e-3 m: error ~ h²κ²/6 + eps·|p|/h ≈ 1e-10).
    s = np.linspace(0.0, b.length, 1001)
    h = 1e-3
    dp = (b.evaluate(s + h).position - b.evaluate(s - h).position) / (2 * h)
    np.testing.assert_allclose(np.hypot(dp[:, 0], dp[:, 1]), 1.0, atol=1e-8)
    # Fresnel/arc positions agree with quadrature of (cos ψ, sin ψ) from each piece start.
    for j in (1, 2, 3):
        s0 = b.knots[j]
        p0 = b.evaluate(s0).position
        for s1 in np.linspace(s0, b.knots[j + 1], 4)[1:]:
            ix, _ = quad(lambda u: math.cos(float(b.evaluate(u).psi)), s0, s1, epsabs=1e-12, epsrel=1e-12)
            iy, _ = quad(lambda u: math.sin(float(b.evaluate(u).psi)), s0, s1, epsabs=1e-12, epsrel=1e-12)
            np.testing.assert_allclose(b.evaluate(s1).position - p0, [ix, iy], rtol=0, atol=1e-8)
    # Geometry of the default: starts at the origin heading +x, leaves heading −y.
    assert float(b.evaluate(0.0).x) == 0.0 and float(b.evaluate(0.0).psi) == 0.0
    assert float(np.cos(b.evaluate(b.length).psi)) == pytest.approx(0.0, abs=1e-12)


def test_bulb_turn_without_clothoids_is_c1():
    b = BulbTurn(clothoid_length=0.0)
    assert b.length == pytest.approx(120 + 40 * 1.5 * math.pi, rel=1e-15)
    assert len(b.knots) == 4
    e = b.evaluate(b.knots[1] + np.array([-1e-9, 1e-9]))
    assert e.kappa.tolist() == [0.0, 1 / 40]


# --------------------------------------------------------------------------- waypoint spline
def test_spline_interpolates_and_is_c2():
    sp = make_path("twisted")
    pts = np.asarray(TWISTED_WAYPOINTS)
    np.testing.assert_allclose(sp.evaluate(sp.knots).position, pts, rtol=0, atol=1e-12)
    assert 400 <= sp.length <= 600
    e0 = sp.evaluate(0.0)
    assert abs(float(e0.psi)) < 0.2 and float(e0.x) == 0.0 and float(e0.y) == 0.0
    # Left/right limits of κ at interior knots, by linear extrapolation from each side
    # (error ~ |κ″| d² ≈ 1e-4 · 1e-10 ≪ 1e-9 max|κ|; rounding ~ 3 eps |κ|).
    d = 1e-5
    k = sp.knots[1:-1]
    left = 2 * sp.evaluate(k - d).kappa - sp.evaluate(k - 2 * d).kappa
    right = 2 * sp.evaluate(k + d).kappa - sp.evaluate(k + 2 * d).kappa
    kmax = np.max(np.abs(sp.evaluate(np.linspace(0, sp.theta_end, 5001)).kappa))
    np.testing.assert_allclose(left, right, rtol=0, atol=1e-9 * kmax)
    # ... while dκ/ds does jump (so the check above is not vacuous).
    assert np.max(np.abs(sp.evaluate(k - 1e-9).dkappa - sp.evaluate(k + 1e-9).dkappa)) > 1e-6
    th = np.linspace(0.0, sp.theta_end, 20001)
    assert np.max(np.abs(np.diff(sp.evaluate(th).psi))) < 1e-3
    # The fast piecewise evaluation is the scipy spline.
    t = np.linspace(0.0, sp.theta_end, 777)
    for nu, d_nu in enumerate(sp.derivatives(t)):
        np.testing.assert_allclose(d_nu, sp.spline(t, nu), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(sp.theta_at(sp.arc_length(th)), th, rtol=0, atol=1e-10)


def test_closed_spline_seam_and_laps():
    sp = closed_loop()
    P = sp.period
    assert sp.closed and sp.theta_end == P
    d = 1e-5                                  # as in test_spline_interpolates_and_is_c2
    left = 2 * sp.evaluate(P - d).kappa - sp.evaluate(P - 2 * d).kappa
    right = 2 * sp.evaluate(d).kappa - sp.evaluate(2 * d).kappa
    kmax = np.max(np.abs(sp.evaluate(np.linspace(0, P, 5001)).kappa))
    assert float(left) == pytest.approx(float(right), abs=1e-9 * kmax)
    assert abs(float(sp.evaluate(P - 1e-9).dkappa - sp.evaluate(1e-9).dkappa)) > 1e-7   # dκ/ds jumps there
    np.testing.assert_allclose(sp.evaluate(P).position, sp.evaluate(0.0).position, atol=1e-12)
    # Laps: ψ_F grows by 2π per CCW lap, positions repeat, queries in any order.
    rng = np.random.default_rng(1)
    th = rng.uniform(-2 * P, 6 * P, 500)
    e = sp.evaluate(th)
    laps = np.floor(th / P)
    base = sp.evaluate(th - laps * P)
    np.testing.assert_allclose(e.psi, base.psi + 2 * math.pi * laps, atol=1e-11)
    np.testing.assert_allclose(e.position, base.position, atol=1e-9)
    np.testing.assert_allclose(sp.arc_length(th), sp.arc_length(th - laps * P) + laps * sp.length, rtol=1e-13)
    np.testing.assert_allclose(sp.theta_at(sp.arc_length(th)), th, rtol=0, atol=1e-10)
    across = sp.evaluate(P * np.arange(1, 6)[:, None] + np.array([-1e-9, 1e-9]))
    assert np.max(np.abs(np.diff(across.psi, axis=1))) < 1e-9
    # Closing point given explicitly: accepted and dropped.
    again = WaypointSpline(np.vstack([sp.points, sp.points[:1]]), closed=True)
    np.testing.assert_array_equal(again.points, sp.points)


def test_generic_unwrap_beyond_pi_on_open_path():
    sp = spiral()
    th = np.linspace(0.0, sp.theta_end, 40001)
    e = sp.evaluate(th)
    assert np.max(np.abs(np.diff(e.psi))) < 1e-3
    assert e.psi[-1] - e.psi[0] > 2 * math.pi                               # beyond the principal range
    # ψ_F(θ) − ψ_F(0) = ∫ κ ds (trapezoid on a fine grid: error ~ L h² |κ″|/12 ≪ 1e-6).
    s = sp.arc_length(th)
    turned = np.sum(0.5 * (e.kappa[1:] + e.kappa[:-1]) * np.diff(s))
    assert e.psi[-1] - e.psi[0] == pytest.approx(turned, abs=1e-6)
    # Arbitrary query order gives the same branch.
    perm = np.random.default_rng(0).permutation(th.size)
    np.testing.assert_array_equal(sp.evaluate(th[perm]).psi, e.psi[perm])


@pytest.mark.parametrize(
    "points, closed, fragment",
    [
        ([[0.0, 0.0]], False, "need at least 2 distinct points (got 1)"),
        ([[1.0, 2.0], [1.0, 2.0]], False, "need at least 2 distinct points (got 1)"),
        ([[0, 0], [10, 0], [10, 0], [20, 5]], False, "waypoints[2] repeats waypoints[1]"),
        ([[0, 0], [np.nan, 1.0], [2, 0]], False, "waypoints[1] is not finite"),
        ([[0, 0], [1, np.inf], [2, 0]], False, "waypoints[1] is not finite"),
        (np.zeros((3, 3)), False, "(N, 2)"),
        ([1.0, 2.0, 3.0], False, "(N, 2)"),
        ([[0, 0], ["a", 1]], False, "numbers"),
        ([[0, 0], [5, 0], [0, 0]], True, "closed spline needs at least 3 distinct points (got 2)"),
        ([[0, 0], [10, 0], [0, 0]], False, "not regular"),
    ],
)
def test_spline_rejects_degenerate_waypoints(points, closed, fragment):
    with pytest.raises(ConfigError) as info:
        WaypointSpline(points, closed=closed)
    msg = str(info.value)
    assert fragment in msg and msg.startswith("waypoints: ") and "\n" not in msg


def test_load_waypoints_csv(tmp_path):
    good = tmp_path / "track.csv"
    good.write_text("# survey lines\nid, X ,y,depth\n0,0,0,5\n\n1,10.5,0,5\n2,20,4.25,6\n", encoding="utf-8")
    np.testing.assert_array_equal(load_waypoints_csv(good), [[0, 0], [10.5, 0], [20, 4.25]])
    sp = path_from_config({"type": "waypoints", "csv": "track.csv", "shape": "spline"}, base_dir=tmp_path)
    np.testing.assert_allclose(sp.evaluate(sp.knots).position, [[0, 0], [10.5, 0], [20, 4.25]], atol=1e-12)
    legs = path_from_config({"type": "waypoints", "csv": "track.csv", "turn_radius": 5.0}, base_dir=tmp_path)
    np.testing.assert_array_equal(legs.points, [[0, 0], [10.5, 0], [20, 4.25]])

    cases = {
        "noy.csv": ("x,z\n0,0\n1,1\n", "header must contain x and y columns (missing y"),
        "bad.csv": ("x,y\n0,0\n1,abc\n", "line 3: y is not a finite number ('abc')"),
        "short.csv": ("a,x,y\n0,0,0\n1,2\n", "line 3: expected at least 3 columns (got 2)"),
        "empty.csv": ("x,y\n", "no waypoint rows"),
    }
    for name, (text, fragment) in cases.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
        with pytest.raises(ConfigError) as info:
            load_waypoints_csv(tmp_path / name)
        assert str(info.value).startswith(str(tmp_path / name) + ": ") and fragment in str(info.value)
    with pytest.raises(ConfigError, match="cannot read waypoints file"):
        load_waypoints_csv(tmp_path / "missing.csv")
    # Geometry errors of CSV waypoints name the file.
    (tmp_path / "dup.csv").write_text("x,y\n0,0\n0,0\n", encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        path_from_config({"type": "waypoints", "csv": "dup.csv"}, base_dir=tmp_path)
    assert str(info.value).startswith(str(tmp_path / "dup.csv")) and "distinct" in str(info.value)


# --------------------------------------------------------------------------- open ends
@pytest.mark.parametrize("path", [make_path("sinusoid"), make_path("twisted"), make_path("bulb-turn"), spiral()],
                         ids=lambda p: p.name)
def test_open_path_extends_straight(path):
    for end, sign in ((path.theta_start, -1.0), (path.theta_end, 1.0)):
        e_end = path.evaluate(end)
        d = sign * np.array([1e-9, 1.0, 10.0, 100.0])
        e = path.evaluate(end + d)
        u = np.array([math.cos(e_end.psi), math.sin(e_end.psi)])
        np.testing.assert_allclose(e.position, e_end.position + (d * e_end.speed)[:, None] * u, atol=1e-9)
        np.testing.assert_array_equal(e.psi, float(e_end.psi))
        np.testing.assert_array_equal(e.kappa, 0.0)
        np.testing.assert_array_equal(e.dkappa, 0.0)
        np.testing.assert_allclose(e.speed, e_end.speed, rtol=1e-15)
        s_end = 0.0 if sign < 0 else path.length
        np.testing.assert_allclose(path.arc_length(end + d), s_end + d * e_end.speed, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(path.theta_at(path.arc_length(end + d)), end + d, rtol=1e-13, atol=1e-10)
    # The natural spline and the bulb turn end straight: curvature is continuous into the extension.
    if isinstance(path, (WaypointSpline, BulbTurn)):
        assert abs(float(path.evaluate(path.theta_end).kappa)) < 1e-12


# --------------------------------------------------------------------------- vectorisation
@pytest.mark.parametrize("name", BUILTIN + ["closed-loop"])
def test_vectorised_evaluation_matches_scalar(name):
    path = closed_loop() if name == "closed-loop" else make_path(name)
    theta = np.linspace(path.theta_start - 0.1 * path.period, path.theta_end * 2.2, 12).reshape(3, 4)
    e = path.evaluate(theta)
    assert isinstance(e, PathPoint)
    for f in FIELDS:
        assert getattr(e, f).shape == (3, 4)
    p, d1, d2, d3 = path.derivatives(theta)
    assert p.shape == d1.shape == d2.shape == d3.shape == (3, 4, 2)
    for idx in np.ndindex(3, 4):
        es = path.evaluate(float(theta[idx]))
        for f in FIELDS:
            assert np.shape(getattr(es, f)) == ()
            assert float(getattr(es, f)) == pytest.approx(getattr(e, f)[idx], rel=1e-14, abs=1e-14), f
        np.testing.assert_allclose(path.derivatives(theta[idx])[0], p[idx], rtol=1e-15)
    s = path.arc_length(theta)
    assert s.shape == (3, 4) and path.theta_at(s).shape == (3, 4)
    assert float(path.arc_length(float(theta[1, 2]))) == pytest.approx(s[1, 2], rel=1e-14)


def test_sample_is_uniform_in_arc_length():
    el = make_path("paper-ellipse")
    xy = el.sample(ds=2.0)
    seg = np.hypot(*np.diff(xy, axis=0).T)
    assert xy.shape[1] == 2 and np.all(seg <= 2.0) and seg.sum() == pytest.approx(el.length, rel=1e-4)
    np.testing.assert_allclose(xy[0], xy[-1], atol=1e-9)
    assert make_path("twisted").sample(10).shape == (10, 2)


# --------------------------------------------------------------------------- factory and config
def test_builtin_paths():
    assert set(PATHS) == {"paper-ellipse", "circle", "sinusoid", "bulb-turn", "twisted", "paper-line", "line",
                          "ellipse", "waypoints", "lawnmower", "racetrack", "random"}
    for name in BUILTIN:
        p = make_path(name)
        assert p.name == name and p.length > 0
        e = p.evaluate(p.theta_start)
        assert float(e.x) == 0.0 and float(e.y) == 0.0                      # all start at the origin
    assert make_path("sinusoid").theta_end == 800.0 and make_path("sinusoid").length > 630.0
    assert make_path("circle", radius=30).length == pytest.approx(60 * math.pi)
    el = make_path("ellipse", a=10, b=20)
    assert (el.a, el.b) == (10.0, 20.0)
    assert make_path("line", heading=0.5, length=10).length == 10.0
    assert make_path("waypoints", points=[[0, 0], [1, 1], [2, 0]], closed=True, shape="spline").closed
    assert make_path("waypoints", points=[[0, 0], [50, 50], [100, 0]], closed=True).closed


@pytest.mark.parametrize(
    "name, params, fragment",
    [
        ("spiral", {}, "unknown path 'spiral'"),
        ("circle", {"radus": 3}, "unknown parameter 'radus'"),
        ("paper-ellipse", {"a": 3}, "unknown parameter 'a'"),
        ("circle", {"radius": -1.0}, "radius: must be a finite number > 0 (got -1.0)"),
        ("circle", {"radius": 0}, "radius: must be a finite number > 0"),
        ("circle", {"radius": float("nan")}, "radius: must be a finite number > 0"),
        ("circle", {"radius": "30"}, "radius: must be a finite number > 0"),
        ("circle", {"radius": True}, "radius: must be a finite number > 0"),
        ("sinusoid", {"amplitude": -1}, "amplitude: must be a finite number >= 0"),
        ("sinusoid", {"wavelength": 0}, "wavelength: must be a finite number > 0"),
        ("sinusoid", {"x_length": -5}, "x_length: must be a finite number > 0"),
        ("bulb-turn", {"radius": 10, "clothoid_length": 50, "turn": 1.0}, "turn: must be >= clothoid_length/radius"),
        ("bulb-turn", {"clothoid_length": -1}, "clothoid_length: must be a finite number >= 0"),
        ("ellipse", {"a": 5}, "requires parameter 'b'"),
        ("line", {"heading": 0.0}, "requires parameter 'length'"),
        ("line", {"heading": 0.0, "length": 5, "start": (0, 0, 0)}, "start: must be a finite (x, y) pair"),
        ("waypoints", {}, "requires parameter 'points'"),
        ("waypoints", {"points": [[0, 0], [1, 0]], "closed": "yes"}, "closed: must be true or false"),
    ],
)
def test_make_path_rejects_bad_input(name, params, fragment):
    with pytest.raises(ConfigError) as info:
        make_path(name, **params)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_path_from_config():
    c = path_from_config({"type": "circle", "radius": 30})
    assert isinstance(c, Circle) and c.radius == 30.0
    w = path_from_config({"type": "waypoints", "points": [[0, 0], [10, 0], [20, 5]], "shape": "spline"})
    assert isinstance(w, WaypointSpline) and not w.closed
    assert isinstance(path_from_config({"type": "waypoints", "points": [[0, 0], [10, 0], [20, 5]]}), WaypointLegs)
    for cfg, fragment in [
        ({"type": "circle", "radius": 30, "colour": "red"}, "unknown parameter 'colour'"),
        ({"radius": 30}, "missing key 'type'"),
        ({"type": "nope"}, "unknown path 'nope'"),
        ({"type": "waypoints", "points": [[0, 0], [1, 0]], "csv": "a.csv"}, "either 'points' or 'csv'"),
        ({"type": "circle", "radius": -2}, "radius: must be a finite number > 0"),
    ]:
        with pytest.raises(ConfigError) as info:
            path_from_config(cfg, source="mission.toml")
        assert str(info.value).startswith("mission.toml: ") and fragment in str(info.value)
    with pytest.raises(ConfigError, match="mapping"):
        path_from_config(["circle"])
