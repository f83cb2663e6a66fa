"""Trajectory tracking: the reference moves in time; the surge loop closes the along-track error."""

import numpy as np
import pytest

from auv_mj.controllers.registry import BUILTIN_NAMES
from auv_mj.data import tuned
from auv_mj.errors import ConfigError
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import simulate

GAINS = tuned.load_gains()
TT = ["guidance.mode=trajectory-tracking", "dt=0.05"]


@pytest.mark.parametrize("ctrl", BUILTIN_NAMES)
def test_errors_converge_to_zero_from_a_reaching_start_on_the_nominal_plant(ctrl):
    # a straight path: on a curved one PD (no integral action) keeps a steady offset of a few cm
    sc = load_scenario("paper-line", TT + ["duration=120", "start.cross_track=10", "start.heading_error_deg=45",
                                       f"controller.name={ctrl}", *tuned.gain_overrides(ctrl, GAINS)])
    psi0 = np.arctan2(50, 80)
    assert sc.initial()[:3] == pytest.approx((-10 * np.sin(psi0), 10 * np.cos(psi0), psi0 + np.radians(45)))
    (r,) = simulate([sc], plant="analytic")
    log = r.log
    assert abs(log["y_e"][0]) == pytest.approx(10.0, abs=1e-9)
    assert np.max(np.abs(log["x_e"])) > 0.5          # the vehicle starts at rest behind a moving reference
    late = log["t"] > 100.0
    # nominal plant, no disturbance: both errors decay (exponentially, V_dot < 0; docs/model.md §2.5)
    assert np.max(np.abs(log["x_e"][late])) < 0.01 and np.max(np.abs(log["y_e"][late])) < 0.01
    assert r.metrics["reaching_time"] < 80.0


def test_the_reference_point_moves_at_the_commanded_speed():
    sc = load_scenario("paper-ellipse", TT + ["duration=100", "guidance.speed=0.8", "guidance.speed_ramp=10"])
    (r,) = simulate([sc], plant="analytic")
    t, s = r.log["t"], r.log["s"]
    v = np.diff(s) / np.diff(t)
    np.testing.assert_allclose(v[t[:-1] >= 10.0], 0.8, rtol=1e-12)        # s_r = U (t - T_ramp/2)
    np.testing.assert_allclose(s[t <= 10.0], 0.8 * t[t <= 10.0] ** 2 / 20.0, atol=1e-12)   # ramp
    step = np.hypot(np.diff(r.log["x_t"]), np.diff(r.log["y_t"])) / np.diff(t)
    # chord of the ellipse: ~ U (1 - k^2 ds^2 / 24)
    np.testing.assert_allclose(step[t[:-1] >= 10.0], 0.8, rtol=2e-4)


def test_paper_trajectory_is_the_papers_literal_reference_and_the_vehicle_turns_round():
    sc = load_scenario("paper-trajectory", ["dt=0.05", "duration=400"])
    (r,) = simulate([sc], plant="analytic")
    t = r.log["t"]
    np.testing.assert_allclose(r.log["x_t"], 80 * np.sin(0.01 * t), atol=1e-6)
    np.testing.assert_allclose(r.log["y_t"], 50 * np.sin(0.01 * t), atol=1e-6)
    assert r.log["psi"][0] == 0.0 and r.log["u"][0] == 0.0                  # at rest at the origin
    # after the reference reverses (t = 157 s) the vehicle goes back: course ~ 32 deg + 180 deg (its
    # heading crabs into the paper's sway bias force)
    late = (t > 300) & (t < 380)
    course = np.degrees(np.mod(r.log["psi"][late] + np.arctan2(r.log["v"][late], r.log["u"][late]), 2 * np.pi))
    assert np.all(np.abs(course - (32.0 + 180.0)) < 3.0)
    assert np.max(np.abs(r.log["y_e"][late])) < 1.0


def test_parameter_time_law_gives_the_papers_ellipse_in_time():
    sc = load_scenario("paper-ellipse", TT + ["duration=50", "guidance.time_law=parameter", "guidance.omega=0.01"])
    (r,) = simulate([sc], plant="analytic")
    t = r.log["t"]
    np.testing.assert_allclose(r.log["x_t"], 80 * np.sin(0.01 * t), atol=1e-6)
    np.testing.assert_allclose(r.log["y_t"], 50 * (1 - np.cos(0.01 * t)), atol=1e-6)


def test_x_e_depends_on_the_controller_in_tracking_but_not_in_path_following():
    rms = {}
    for mode in ("path-following", "trajectory-tracking"):
        for ctrl in BUILTIN_NAMES:
            sc = load_scenario("paper-ellipse", ["dt=0.05", "duration=60", f"guidance.mode={mode}",
                                                 "start.cross_track=10", "start.heading_error_deg=45",
                                                 f"controller.name={ctrl}", *tuned.gain_overrides(ctrl, GAINS)])
            rms[mode, ctrl] = simulate([sc], plant="analytic", record=False)[0].metrics["rmse"]["x_e"]
    pf = [v for (m, _), v in rms.items() if m == "path-following"]
    tt = [v for (m, _), v in rms.items() if m == "trajectory-tracking"]
    assert max(pf) < 0.3 * min(tt)                         # the virtual target removes x_e for everyone
    assert min(tt) > 0.1 and (max(tt) - min(tt)) > 0.2 * max(tt)   # now the controller's to close


@pytest.mark.parametrize("override, key", [("guidance.mode=tracking", "guidance.mode"),
                                           ("guidance.time_law=spline", "guidance.time_law"),
                                           ("guidance.k_x=0", "guidance.k_x"),
                                           ("start.heading_error_deg=270", "start.heading_error_deg")])
def test_bad_tracking_values_name_the_key(override, key):
    with pytest.raises(ConfigError, match=key):
        load_scenario("circle", [override])
