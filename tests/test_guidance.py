"""Serret-Frenet errors, desired heading, and the arc-length table the guidance reads."""

import numpy as np
import pytest

from auv_mj.guidance import paths
from auv_mj.guidance.laws import LAWS, Guidance, GuidanceConfig, wrap_angle
from auv_mj.guidance.path_table import PathTable
from auv_mj.physics.vehicle import load_vehicle

P = load_vehicle()


@pytest.mark.parametrize("name", ["paper-ellipse", "circle", "sinusoid", "bulb-turn", "twisted"])
def test_table_matches_the_analytic_path(name):
    path = paths.make_path(name)
    table = PathTable.from_path(path)
    s = np.linspace(0.0, path.length, 997)
    exact = path.at_arc_length(s)
    got = table.evaluate(s)
    assert np.abs(got[:, 0] - exact.x).max() < 1e-8          # Hermite error bound: ds^4/384 max|p''''|
    assert np.abs(got[:, 1] - exact.y).max() < 1e-8
    # psi_F: < 1e-7 rad; the bulb turn's dc_c/ds jumps at its clothoid joints, which limits the
    # Hermite interpolation of psi_F to ~ds^3 |jump of dc_c/ds| / 24 ~ 3e-8 inside the joint's cell
    assert np.abs(got[:, 2] - exact.psi).max() < 1e-7
    # c_c: smooth paths to 1e-7 1/m; the bulb turn's piecewise-linear curvature is interpolated
    # across a slope jump in the joint's cell, error <= ds |jump of dc_c/ds| / 4 = 7.8e-5 1/m
    tol = table.ds * (1 / 40 / 20) / 4 if name == "bulb-turn" else 1e-7
    assert np.abs(got[:, 3] - exact.kappa).max() < tol


def test_closed_path_table_laps_keep_the_heading_continuous():
    table = PathTable.from_path(paths.make_path("circle"))
    L = table.length
    a, b = table.evaluate([L - 1e-6, L + 1e-6])
    assert b[2] - a[2] == pytest.approx(2e-6 / 50.0, abs=1e-9)  # psi_F continues past 2 pi
    np.testing.assert_allclose(table.evaluate(3 * L + 1.0)[:2], table.evaluate(1.0)[:2], atol=1e-9)


def _guidance(path="circle", law="serret-frenet", n=1, **kw):
    return Guidance(paths.make_path(path), GuidanceConfig(law=law, **kw), P, n, 0.05)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("name", ["circle", "paper-ellipse", "sinusoid"])
def test_on_the_path_with_the_path_heading_errors_are_zero(law, name):
    g = _guidance(name, law)
    table = g.table
    x0, y0, psi0 = table.evaluate(0.0)[:3]
    state = np.array([[x0, y0, psi0, 1.0, 0.0, 0.0]])
    out = g.update(state, np.array([170.0]))
    assert abs(out.s1[0]) < 1e-12 and abs(out.y1[0]) < 1e-12
    assert out.psi_d[0] == pytest.approx(psi0, abs=1e-12)


@pytest.mark.parametrize("d", [-3.0, 2.0, 10.0])
def test_cross_track_error_is_positive_to_the_left(d):
    g = _guidance("paper-ellipse")
    x0, y0, psi0 = g.table.evaluate(0.0)[:3]
    left = np.array([-np.sin(psi0), np.cos(psi0)])
    state = np.array([[x0 + d * left[0], y0 + d * left[1], psi0, 1.0, 0.0, 0.0]])
    out = g.update(state, np.array([170.0]))
    assert out.y1[0] == pytest.approx(d, abs=1e-9)
    assert out.s1[0] == pytest.approx(0.0, abs=1e-9)
    # the approach angle steers back towards the path: right of the path heading when left of it
    cfg = GuidanceConfig()
    assert out.psi_d[0] == pytest.approx(psi0 - cfg.approach_angle * np.tanh(cfg.k_delta * d), abs=1e-12)
    assert np.sign(out.psi_d[0] - psi0) == -np.sign(d)


def test_sideslip_is_compensated():
    g = _guidance("circle")
    state = np.array([[0.0, 0.0, 0.0, 1.0, -0.2, 0.0]])  # on the path, sliding to starboard
    out = g.update(state, np.array([170.0]))
    assert out.psi_d[0] == pytest.approx(-np.arctan2(-0.2, 1.0), abs=1e-12)  # psi_d = psi_F - beta


def test_target_law_moves_at_vehicle_speed_and_pulls_along_track_error():
    g = _guidance("circle", k_s=0.5)
    x0, y0, psi0 = g.table.evaluate(10.0)[:3]  # vehicle 10 m ahead of the target (at s = 0)
    state = np.array([[x0, y0, psi0, 1.0, 0.0, 0.0]])
    out = g.update(state, np.array([170.0]))
    assert out.s1[0] > 9.5                       # along-track error ~ the chord ahead
    assert out.s_dot[0] == pytest.approx(1.0 * np.cos(psi0 - out.psi_f[0]) + 0.5 * out.s1[0], rel=1e-9)
    assert g.s[0] == pytest.approx(0.05 * out.s_dot[0])  # target advanced by T s_dot


def test_desired_heading_is_continuous_over_laps():
    """psi_d along a vehicle that rides the circle for three laps has no 2 pi jumps."""
    g = _guidance("circle")
    R = 50.0
    psi_d = []
    for k in range(3 * 630):
        s = 0.5 * k
        th = s / R
        state = np.array([[R * np.sin(th), R * (1 - np.cos(th)), th, 1.0, 0.0, 1.0 / R]])
        g.s[:] = s
        psi_d.append(g.update(state, np.array([170.0])).psi_d[0])
    jumps = np.abs(np.diff(psi_d))
    assert jumps.max() < 0.02 and psi_d[-1] > 2 * np.pi * 2.5


def test_r_d_on_a_circle_is_speed_times_curvature():
    g = _guidance("circle")
    out = g.update(np.array([[0.0, 0.0, 0.0, 1.2, 0.0, 0.0]]), np.array([0.0]))
    # on the path, aligned: s_dot = U, r_d = c_c s_dot - beta_dot with beta_dot = 0 (v = r = 0, u_dot only)
    assert out.r_d[0] == pytest.approx(1.2 / 50.0, rel=1e-9)


def test_wrap_angle():
    np.testing.assert_allclose(wrap_angle([0.0, np.pi, -np.pi, 3 * np.pi, 7.0]),
                               [0.0, np.pi, np.pi, np.pi, 7.0 - 2 * np.pi])


@pytest.mark.parametrize("key, value", [("law", "pure-pursuit"), ("speed", 0.0), ("approach_angle", 2.0),
                                        ("lookahead", -1.0), ("k_s", 0.0)])
def test_bad_guidance_config(key, value):
    from auv_mj.errors import ConfigError

    with pytest.raises(ConfigError, match=f"guidance.{key}"):
        GuidanceConfig(**{key: value})


@pytest.mark.parametrize("law", ["ilos", "alos"])
@pytest.mark.parametrize("controller", ["pd", "sta-sosmc"])
def test_ilos_alos_defaults_converge_on_the_ellipse(law, controller):
    """With the default lookahead and gains the integrators learn the curvature's sideslip: after
    100 s the cross-track RMSE is below 2 cm with the paper's disturbances (0.04-0.10 m with the
    former defaults Delta = 8 m, kappa = 0.5, gamma = 0.002)."""
    from auv_mj.loop.scenario import load_scenario
    from auv_mj.loop.simulation import simulate

    s = load_scenario("paper-ellipse", [f"guidance.law={law}", f"controller.name={controller}", "duration=200",
                                        "disturbance.preset=paper"])
    (r,) = simulate([s], plant="analytic")
    t, y = r.log["t"], r.log["y_e"]
    assert r.status == "ok" and np.sqrt(np.mean(y[t > 100] ** 2)) < 0.02
