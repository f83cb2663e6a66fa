"""Survey paths made of legs: exact geometry of the straight legs and the turns, closed loops,
the arc-length table on them, and bad or risky survey parameters."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from auv_mj import cli
from auv_mj.errors import ConfigError, ConfigWarning
from auv_mj.guidance import paths
from auv_mj.guidance.legs import WaypointLegs, lawnmower_waypoints, racetrack_waypoints, turn_geometry
from auv_mj.guidance.path_table import PathTable
from auv_mj.guidance.waypoint_paths import WaypointSpline
from auv_mj.loop.scenario import load_scenario

#: legs meeting at interior angles of 150, 120, 90, 60 and 30 degrees, left and right
ZIGZAG = [[0, 0], [60, 0], [60 + 60 * math.cos(math.radians(30)), 60 * math.sin(math.radians(30))],
          [150, 80], [210, 40], [260, 95], [330, 60]]


def _shapes():
    return [(WaypointLegs(ZIGZAG, 8.0, lc), lc) for lc in (0.0, None, 2.0)]


@pytest.mark.parametrize("path, lc", _shapes(), ids=["arcs", "clothoids", "short-clothoids"])
def test_legs_are_straight_and_turns_have_the_radius(path, lc):
    P = path.points
    for row in path.legs:
        s = np.linspace(row[0], row[1], 101)
        e = path.evaluate(s)
        h = row[6]
        normal = np.array([-math.sin(h), math.cos(h)])
        off = (np.stack([e.x, e.y], -1) - row[2:4]) @ normal
        assert np.abs(off).max() < 1e-9                            # on the planned leg line
        assert np.abs(e.psi - h).max() < 1e-9 and np.abs(e.kappa[:-1]).max() == 0.0   # (the end knot starts the turn)
    assert len(path.turns) == len(P) - 2
    for g, (s0, s1) in zip(path.turns, path.turn_s, strict=False):
        arc = np.linspace(s0 + g.clothoid, s0 + g.clothoid + g.arc, 51)
        e = path.evaluate(arc)
        assert np.allclose(np.abs(e.kappa[:-1]), 1.0 / 8.0, rtol=1e-12)   # the arc has radius R
        # the arc's points are R from one centre (positions from the closed forms, not from kappa)
        n = np.stack([-np.sin(e.psi), np.cos(e.psi)], -1) * np.sign(g.deflection)
        centre = np.stack([e.x, e.y], -1) + 8.0 * n
        assert np.ptp(centre, axis=0).max() < 1e-9
        # heading turns by the deflection; curvature is continuous at the clothoid joins
        assert float(path.evaluate(s1).psi - path.evaluate(s0).psi) == pytest.approx(g.deflection, abs=1e-12)
        for join in (s0, s0 + g.clothoid, s0 + g.clothoid + g.arc, s1):
            a, b = path.evaluate(join - 1e-7), path.evaluate(join + 1e-7)
            assert abs(float(b.psi - a.psi)) < 1e-7                   # heading continuous everywhere
            if g.clothoid > 0:
                assert abs(float(b.kappa - a.kappa)) < 1e-7 / g.clothoid * 2   # curvature continuous
    if lc == 0.0:  # circular arcs: a curvature step at the tangent points, by design
        a, b = path.evaluate(path.turn_s[0][0] - 1e-9), path.evaluate(path.turn_s[0][0] + 1e-9)
        assert abs(float(b.kappa - a.kappa)) == pytest.approx(1 / 8.0)


@pytest.mark.parametrize("path, lc", _shapes(), ids=["arcs", "clothoids", "short-clothoids"])
def test_turn_passes_the_corner_at_the_derived_distance(path, lc):
    """Circular turn: E = R (1/sin(theta/2) - 1); clothoid turn: E = (R + p)/sin(theta/2) - R with the
    clothoid's shift p = a S(L/a) - R (1 - cos(L/2R)), a = sqrt(pi R L) (derivation in legs.py)."""
    R = 8.0
    for g, v, (s0, s1) in zip(path.turns, path.turn_vertex, path.turn_s, strict=False):
        corner = path.points[v]
        theta = math.pi - abs(g.deflection)                          # interior angle of the legs
        if g.clothoid == 0.0:
            expected = R * (1.0 / math.sin(theta / 2) - 1.0)
        else:
            from scipy.special import fresnel

            L = g.clothoid
            a = math.sqrt(math.pi * R * L)
            p = a * fresnel(L / a)[0] - R * (1 - math.cos(L / (2 * R)))
            expected = (R + p) / math.sin(theta / 2) - R
        dist = lambda s, corner=corner: float(np.hypot(path.evaluate(s).x - corner[0], path.evaluate(s).y - corner[1]))  # noqa: E731
        best = minimize_scalar(dist, bounds=(s0, s1), method="bounded", options={"xatol": 1e-10})
        dense = min(dist(s) for s in np.linspace(s0, s1, 2001))
        assert best.fun == pytest.approx(expected, abs=1e-9)
        assert dense >= expected - 1e-9                              # nowhere closer than E
        assert g.corner_distance == pytest.approx(expected, abs=1e-12)
        # and the turn starts T before the corner, on the incoming leg
        e0 = path.evaluate(s0)
        assert math.hypot(float(e0.x) - corner[0], float(e0.y) - corner[1]) == pytest.approx(g.tangent, abs=1e-9)


def test_closed_racetrack_laps():
    rt = paths.make_path("racetrack")
    assert rt.closed and len(rt.turns) == 4 and len(rt.legs) == 5
    a, b = rt.evaluate(0.0), rt.evaluate(rt.length - 1e-9)
    assert float(b.x) == pytest.approx(0.0, abs=1e-8) and float(b.y) == pytest.approx(0.0, abs=1e-9)
    assert float(b.psi - a.psi) == pytest.approx(2 * math.pi, abs=1e-9)       # one CCW lap, continuous
    c, d = rt.evaluate(1.0), rt.evaluate(2 * rt.length + 1.0)
    assert float(d.x) == pytest.approx(float(c.x), abs=1e-9) and float(d.psi - c.psi) == pytest.approx(4 * math.pi)
    table = PathTable.from_path(rt)
    assert table.closed and table.turn == pytest.approx(2 * math.pi)
    np.testing.assert_allclose(table.evaluate(rt.length + 5.0)[:2], table.evaluate(5.0)[:2], atol=1e-9)
    # a closed polygon whose first waypoint is a corner starts after that corner's turn
    sq = WaypointLegs([[0, 0], [100, 0], [100, 100], [0, 100]], 10.0, closed=True)
    assert len(sq.turns) == 4 and sq.evaluate(0.0).x == pytest.approx(sq.turns[0].tangent)


@pytest.mark.parametrize("lc, tol", [(None, 1e-5), (0.0, 2e-4)])
def test_table_on_legs(lc, tol):
    """The table is exact to Hermite accuracy on the clothoid turns (curvature continuous; dc_c/ds
    jumps by 1/(R L) at the joins: psi error ~ ds^3/(24 R L)) and smooths circular arcs' curvature
    step over one table interval (psi error ~ ds/(8 R), position ~ ds^2/(8 R))."""
    path = paths.make_path("lawnmower", clothoid_length=lc) if lc is not None else paths.make_path("lawnmower")
    table = PathTable.from_path(path)
    s = np.linspace(0.0, path.length, 4001)
    exact = path.at_arc_length(s)
    got = table.evaluate(s)
    assert np.abs(got[:, 0] - exact.x).max() < tol and np.abs(got[:, 1] - exact.y).max() < tol
    R, ds = 7.5, table.ds
    psi_tol = ds**3 / (24 * R * 3.75) * 2 if lc is None else ds / (8 * R) * 1.1
    assert np.abs(got[:, 2] - exact.psi).max() < psi_tol


def test_lawnmower_generator():
    pts = lawnmower_waypoints(100, 60, 20, orientation=math.pi / 2, start=(5, 5), first_turn="right")
    assert pts.shape == (8, 2)
    np.testing.assert_allclose(pts[:3], [[5, 5], [5, 105], [25, 105]], atol=1e-12)
    lm = paths.make_path("lawnmower")
    assert len(lm.legs) == 7 and len(lm.turns) == 6
    assert lm.length == pytest.approx(4 * 100 + 3 * 20 + 6 * (lm.turns[0].length - 2 * lm.turns[0].tangent))
    rp = racetrack_waypoints(150, 40)
    np.testing.assert_allclose(rp, [[0, 0], [75, 0], [75, 40], [-75, 40], [-75, 0]])
    g = turn_geometry(math.pi / 2, 10.0, 0.0)
    assert g.tangent == pytest.approx(10.0) and g.corner_distance == pytest.approx(10 * (math.sqrt(2) - 1))


def _main(capsys, *args):
    code = cli.main(list(args))
    err = capsys.readouterr().err.strip().splitlines()
    return code, err


@pytest.mark.parametrize("sets, fragment", [
    (["path.spacing=0"], "path.spacing: must be a finite number > 0"),
    (["path.spacing=-5"], "path.spacing: must be a finite number > 0"),
    (["path.turn_radius=30"], "path.turn_radius: 30 m does not fit between waypoints 1 and 2"),
    (["path.turn_radius=0"], "path.turn_radius: must be a finite number > 0"),
    (["path.width=5"], "path.width: width 5 m holds one line"),
    (["path.clothoid_length=-1"], "path.clothoid_length: must be a finite number >= 0"),
])
def test_bad_lawnmower_parameters_exit_2(tmp_path, capsys, sets, fragment):
    args = ["run", "lawnmower", "--plant", "analytic", "--out", str(tmp_path / "o")]
    for s in sets:
        args += ["--set", s]
    code, err = _main(capsys, *args)
    assert code == 2 and len(err) == 1 and fragment in err[0], err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("points, fragment", [
    ([[0, 0]], "path.points: need at least 2 waypoints (got 1)"),
    ([[0, 0], [10, 0], [10, 0], [20, 5]], "path.points: waypoint 2 repeats waypoint 1"),
    ([[0, 0], [50, 0], [0, 0]], "path.points: the leg from waypoint 1 reverses"),
])
def test_bad_waypoint_lists_exit_2(tmp_path, capsys, points, fragment):
    f = tmp_path / "m.toml"
    f.write_text(f'name = "m"\nduration = 10.0\n[path]\ntype = "waypoints"\npoints = {points}\n')
    code, err = _main(capsys, "run", str(f), "--plant", "analytic", "--out", str(tmp_path / "o"))
    assert code == 2 and len(err) == 1 and fragment in err[0] and str(f) in err[0], err


def test_waypoint_csv_errors_name_the_file(tmp_path, capsys):
    (tmp_path / "w.csv").write_text("x,y\n0,0\n0,0\n")
    f = tmp_path / "m.toml"
    f.write_text('name = "m"\nduration = 10.0\n[path]\ntype = "waypoints"\ncsv = "w.csv"\n')
    code, err = _main(capsys, "run", str(f), "--plant", "analytic", "--out", str(tmp_path / "o"))
    assert code == 2 and len(err) == 1 and str(tmp_path / "w.csv") in err[0] and "repeats" in err[0]


def test_spline_shape_warns_when_it_leaves_the_legs():
    pts = lawnmower_waypoints(100, 60, 20)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sp = paths.make_path("waypoints", points=pts, shape="spline")
        paths.make_path("waypoints", points=[[0, 0], [50, 1], [100, 0]], shape="spline")   # gentle: no warning
    msgs = [str(w.message) for w in caught if issubclass(w.category, ConfigWarning)]
    assert len(msgs) == 1 and "strays up to 18.6 m from the legs" in msgs[0]
    assert isinstance(sp, WaypointSpline)
    with pytest.raises(ConfigError, match='turn_radius: applies to shape = "legs" only'):
        paths.make_path("waypoints", points=pts, shape="spline", turn_radius=5.0)
    with pytest.raises(ConfigError, match="shape: must be one of legs, spline"):
        paths.make_path("waypoints", points=pts, shape="bezier")


def test_turn_tighter_than_the_vehicle_warns(tmp_path):
    f = tmp_path / "tight.toml"
    f.write_text('name = "t"\n[path]\ntype = "lawnmower"\nturn_radius = 1.0\n')
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_scenario(str(f))
        load_scenario("lawnmower")
    msgs = [str(w.message) for w in caught if issubclass(w.category, ConfigWarning)]
    assert len(msgs) == 1 and "path.turn_radius" in msgs[0] and "1.61 m steady turning radius" in msgs[0]
