"""MSS-style waypoint guidance (``guidance.switching``): the active leg switches at the first sample
that meets the criterion, the integral state is carried across legs, the bearing is held after the
last waypoint, closed lists lap; bad settings exit 2."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mj import cli
from auv_mj.guidance import paths
from auv_mj.guidance.laws import OUTPUT, STATE, Guidance, GuidanceConfig
from auv_mj.physics.vehicle import load_vehicle

P = load_vehicle()
SQUARE = [[0.0, 0.0], [50.0, 0.0], [50.0, 50.0], [0.0, 50.0]]
T = 0.05
LEG = STATE.col("leg")
S, PSI_F, Y1, PSI_D = (OUTPUT.col(c) for c in ("s", "psi_f", "y1", "psi_d"))
INTEGRAL = STATE.col("integral")


def _guidance(law="ilos", switching="along-track", radius=5.0, closed=False, points=SQUARE):
    path = paths.make_path("waypoints", points=points, closed=closed, turn_radius=5.0)
    return Guidance(path, GuidanceConfig(law=law, switching=switching, switch_radius=radius), P, 1, T)


def _drive(g, xy, psi):
    """Feed the guidance the positions `xy` (K, 2) with headings `psi` (K,), u = 1 m/s; returns the
    outputs (K, OUTPUT) and the active leg after each sample."""
    outs, legs = [], []
    for (x, y), h in zip(xy, psi, strict=False):
        out = g.update(np.array([[x, y, h, 1.0, 0.0, 0.0]]), np.array([170.0]))
        outs.append(out.array[0].copy())
        legs.append(int(g.states[0, LEG]))
    return np.array(outs), np.array(legs)


@pytest.mark.parametrize("law", ["los", "ilos", "alos"])
def test_switches_at_the_first_sample_below_the_switching_distance(law):
    g = _guidance(law, radius=5.0)
    x = np.arange(0.0, 49.0, 0.37)                     # along leg 0, 0.3 m to its left
    xy = np.column_stack([x, np.full_like(x, 0.3)])
    out, legs = _drive(g, xy, np.zeros_like(x))
    first = int(np.argmax(50.0 - x < 5.0))            # along-track distance to waypoint 1 below R_switch
    assert np.all(legs[:first] == 0) and np.all(legs[first:] == 1)
    psi_f = out[:, PSI_F]
    assert np.all(psi_f[:first] == 0.0) and np.allclose(psi_f[first:], math.pi / 2)   # steers on leg 1 at once
    # on leg 1 the cross-track error is the distance from its line x = 50 (+ = left of +y: x < 50)
    np.testing.assert_allclose(out[first:, Y1], 50.0 - x[first:], atol=1e-12)
    np.testing.assert_allclose(out[:first, Y1], 0.3, atol=1e-12)


def test_circle_of_acceptance():
    g = _guidance("los", switching="circle", radius=4.0)
    x = np.arange(0.0, 49.0, 0.37)
    y = np.full_like(x, 3.0)                           # passes 3 m beside waypoint 1
    out, legs = _drive(g, np.column_stack([x, y]), np.zeros_like(x))
    first = int(np.argmax(np.hypot(x - 50.0, y) < 4.0))
    assert np.all(legs[:first] == 0) and np.all(legs[first:] == 1)
    # wide of the circle: no switch at all
    g2 = _guidance("los", switching="circle", radius=2.0)
    _, legs2 = _drive(g2, np.column_stack([x, y]), np.zeros_like(x))
    assert np.all(legs2 == 0)


@pytest.mark.parametrize("law, kappa_or_gamma", [("ilos", 1.0), ("alos", 0.05)])
def test_integral_is_carried_across_the_switch(law, kappa_or_gamma):
    g = _guidance(law)
    x = np.arange(0.0, 60.0, 0.5)
    xy = np.column_stack([np.minimum(x, 48.0), np.where(x < 48.0, 0.8, x - 48.0)])   # along leg 0, then up
    out, legs = _drive(g, xy, np.zeros_like(x))
    assert legs[-1] == 1 and legs[0] == 0
    # rebuild the integrator from the outputs (y1 of each sample) with the law's formula: it runs
    # through the switch without a reset, exactly as the kernel's state
    D = g.cfg.lookahead
    acc = 0.0
    for y1 in out[:, Y1]:
        if law == "ilos":
            acc += T * D * y1 / (D * D + (y1 + kappa_or_gamma * acc) ** 2)
        else:
            acc += T * kappa_or_gamma * D * y1 / math.sqrt(D * D + y1 * y1)
    assert g.states[0, INTEGRAL] == pytest.approx(acc, rel=1e-12, abs=1e-15)
    k = int(np.argmax(legs == 1))
    assert out[k - 1, Y1] > 0 and g.states[0, INTEGRAL] != 0.0


def test_bearing_is_held_after_the_last_waypoint():
    g = _guidance("los", radius=5.0)
    pts = np.array(SQUARE)
    # fly the three legs exactly, then 40 m beyond the last waypoint, drifting 2 m to the right
    seg = [np.linspace(pts[i], pts[i + 1], 101)[:-1] for i in range(3)]
    beyond = pts[3] + np.column_stack([-np.linspace(0, 40, 81), np.linspace(0, -2, 81)])
    xy = np.vstack(seg + [beyond])
    psi = np.concatenate([np.full(100, 0.0), np.full(100, math.pi / 2), np.full(100, math.pi), np.full(81, math.pi)])
    out, legs = _drive(g, xy, psi)
    done = int(np.argmax(legs == 3))                 # the last leg met the criterion: list done
    assert 0 < done < 300
    assert np.allclose(out[done:, PSI_F], math.pi)        # constant bearing: the last leg's
    y_right = out[300:, Y1]            # heading -x, y1 > 0 to the left (-y): the drift to -y is 0 .. +2 m
    np.testing.assert_allclose(y_right, 50.0 - beyond[:, 1], atol=1e-12)
    # LOS: psi_d = bearing - atan(y1 / Delta)
    np.testing.assert_allclose(out[300:, PSI_D], math.pi - np.arctan(y_right / g.cfg.lookahead), atol=1e-12)


def test_closed_list_laps_with_continuous_bearing():
    g = _guidance("los", closed=True, radius=5.0)
    pts = np.array(SQUARE + SQUARE[:1])
    seg = [np.linspace(pts[i], pts[i + 1], 51)[:-1] for i in range(4)] * 2   # two laps
    out, legs = _drive(g, np.vstack(seg), np.zeros(400))
    assert legs[-1] == 8          # 4 switches per lap, the 8th 5 m before the start of lap 3
    bearings = np.unique(np.round(out[:, PSI_F], 9))
    np.testing.assert_allclose(bearings, np.arange(9) * math.pi / 2, atol=1e-9)   # +pi/2 per leg, no wrap
    assert np.all(np.diff(out[:, S]) > -1e-9)          # polyline distance keeps growing over the laps


@pytest.mark.parametrize("sets, fragment", [
    (["guidance.switching=along-track"], "guidance.switching: must be 'off' with law = 'serret-frenet'"),
    (["guidance.law=ilos", "guidance.switching=sideways"], "guidance.switching: must be one of off, along-track"),
    (["guidance.law=ilos", "guidance.switching=along-track", "guidance.switch_radius=25"],
     "guidance.switch_radius: must be below the shortest leg, 20 m"),
    (["guidance.law=ilos", "guidance.switching=along-track", "guidance.switch_radius=0"],
     "guidance.switch_radius: must be in (0, 1000] m"),
])
def test_bad_switching_settings_exit_2(tmp_path, capsys, sets, fragment):
    args = ["run", "lawnmower", "--plant", "analytic", "--out", str(tmp_path / "o")]
    for s in sets:
        args += ["--set", s]
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0], err


def test_switching_needs_a_waypoint_path(tmp_path, capsys):
    code = cli.main(["run", "circle", "--plant", "analytic", "--out", str(tmp_path / "o"),
                     "--set", "guidance.law=los", "--set", "guidance.switching=circle"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "guidance.switching: waypoint switching needs a waypoint path" in err[0]


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
def test_compiled_loop_includes_the_switching_law(plant):
    """The switching kernel and the per-leg metrics run inside the compiled loop: the same numbers,
    bit for bit, as the Python-per-update reference loop."""
    from auv_mj.loop.scenario import load_scenario
    from auv_mj.loop.simulation import simulate

    s = load_scenario("racetrack", ["controller.name=smc", "duration=170", "path.length=40", "path.turn_radius=10",
                                    "guidance.law=ilos", "guidance.switching=along-track", "disturbance.preset=paper"])
    a = simulate([s], plant=plant, engine="compiled")[0]
    b = simulate([s], plant=plant, engine="reference")[0]
    np.testing.assert_array_equal(a.log["y_e"], b.log["y_e"])
    assert a.metrics["legs"] == b.metrics["legs"] and all(leg["time_s"] > 0 for leg in a.metrics["legs"])
