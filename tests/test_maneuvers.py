"""Standard manoeuvres: both plants agree, the ITTC summaries agree with their own trajectories,
the zig-zag figures are right on a constructed trace, inputs scale with the vehicle's limits."""

import dataclasses
import math

import numpy as np
import pytest

from auv_mj.errors import ConfigError
from auv_mj.physics import maneuvers, plants
from auv_mj.physics.maneuvers import ManeuverInputs
from auv_mj.physics.vehicle import load_vehicle

P = load_vehicle()


@pytest.fixture(scope="module")
def turning():
    return {k: maneuvers.run_maneuver("turning-circle", plants.make_plant(k, P), duration=60) for k in plants.PLANTS}


def test_turning_circle_is_the_same_on_both_plants(turning):
    mj, an = turning["mujoco"], turning["analytic"]
    for col in ("x", "y", "psi"):
        np.testing.assert_allclose(mj.columns[col], an.columns[col], atol=1e-6)
    for key in ("advance_m", "transfer_m", "tactical_diameter_m", "steady_turning_diameter_m", "steady_speed_mps"):
        assert mj.summary[key] == pytest.approx(an.summary[key], rel=1e-6), key


def test_turning_circle_summary_matches_its_track(turning):
    res = turning["analytic"]
    s, c = res.summary, res.columns
    # the fitted circle of the steady track and U/|r| describe the same circle
    assert s["steady_turning_diameter_m"] == pytest.approx(s["steady_turning_diameter_kinematic_m"], rel=1e-3)
    assert 0 < s["transfer_m"] < s["tactical_diameter_m"]
    assert s["steady_yaw_rate_radps"] > 0  # +dT is a turn to port
    # steady speed below the approach speed (drift and yaw increase the drag)
    assert s["steady_speed_mps"] < s["approach_speed_mps"]
    assert s["steady_drift_angle_rad"] < 0  # the bow points inside the turn: v < 0 when turning to port
    # advance / transfer / tactical diameter read off the track directly (nearest sample)
    k90 = int(np.argmax(c["psi"] >= math.pi / 2))
    k180 = int(np.argmax(c["psi"] >= math.pi))
    dx90 = c["x"][k90] - c["x"][k90 - 1]
    assert abs(s["advance_m"] - c["x"][k90]) <= abs(dx90) + 1e-12
    assert abs(s["transfer_m"] - c["y"][k90]) <= abs(c["y"][k90] - c["y"][k90 - 1]) + 1e-12
    assert abs(s["tactical_diameter_m"] - c["y"][k180]) <= abs(c["y"][k180] - c["y"][k180 - 1]) + 1e-12
    # the default is the largest moment the thrusters give at T0 = thrust_max / 2
    assert s["thrust_per_thruster_N"] == 0.5 * P.thrust_max
    assert s["yaw_moment_Nm"] == pytest.approx(2 * P.lever_arm * (P.thrust_max - 0.5 * P.thrust_max))


def test_surge_step_reaches_the_damping_root():
    inputs = ManeuverInputs.resolve("surge-step", P, thrust=85.0)
    for kind in plants.PLANTS:
        s = maneuvers.run_maneuver("surge-step", plants.make_plant(kind, P), inputs=inputs).summary
        assert s["steady_speed_mps"] == pytest.approx(s["steady_speed_theory_mps"], rel=1e-6)
        assert s["steady_speed_theory_mps"] == pytest.approx(1.0, rel=1e-12)   # 70 u + 100 u^2 = 170 N
        # small-signal time constant at the end speed is m11/(X_u + 2 X_uu u) = 0.80 s; the large
        # step from rest is slower at first (lower damping), so tau_63 lies between 0.8 and m11/X_u
        assert 215 / 270 < s["time_constant_s"] < 215 / 70
        assert s["rise_time_10_90_s"] > s["time_constant_s"]   # 10-90 % of a first-order step is 2.2 tau


def _constructed_trace(amplitudes, half=10.0, dt=0.01):
    """psi = a_n sin(pi t / half) on half-cycle n (continuous: sin = 0 at the joins), in rad."""
    t = np.round(np.arange(0.0, half * len(amplitudes) + dt / 2, dt), 9)
    n = np.minimum((t // half).astype(int), len(amplitudes) - 1)
    a = np.deg2rad(np.asarray(amplitudes, float))[n]
    return t, a * np.sin(np.pi * t / half)


def test_zigzag_summary_on_a_constructed_trace():
    amps = [25.0, 35.0, 30.0, 45.0, 27.0]
    t, psi = _constructed_trace(amps)
    s = maneuvers.zigzag_summary(t, psi, np.deg2rad(20.0))
    w = np.pi / 10.0
    exact_t = [10.0 * n + math.asin(20.0 / a) / w for n, a in enumerate(amps)]
    assert len(s["switch_times_s"]) == len(amps)
    for got, want in zip(s["switch_times_s"], exact_t, strict=False):
        assert 0.0 <= got - want < 0.01 + 1e-9      # the first sample at or beyond the switching heading
    # the peaks a_n sit on samples (t = 10 n + 5): overshoot a_n - 20 exactly; the last peak is
    # complete too (the trace turns back before its end)
    np.testing.assert_allclose(s["overshoot_angles_deg"], [a - 20.0 for a in amps], atol=1e-9)
    assert s["first_overshoot_deg"] == pytest.approx(5.0) and s["second_overshoot_deg"] == pytest.approx(15.0)
    # period between same-direction switches, and the time to the first switch
    np.testing.assert_allclose(s["periods_s"], [exact_t[n + 2] - exact_t[n] for n in range(3)], atol=0.011)
    assert s["time_to_first_switch_s"] == s["switch_times_s"][0]
    # t = 0 (the execute) is not a switch, and an excursion still growing at the end is not counted
    s2 = maneuvers.zigzag_summary(t[: 3 * 1000 + 200], psi[: 3 * 1000 + 200], np.deg2rad(20.0))
    assert len(s2["overshoot_angles_deg"]) == 3 and len(s2["switch_times_s"]) == 4


def _read_off(res):
    """Switches (thrust reversals) and the heading's extremes between them, from the trajectory."""
    c = res.columns
    d = np.sign(c["thrust_stbd"] - c["thrust_port"])
    ks = np.flatnonzero(d[1:] != d[:-1]) + 1
    dpsi = np.rad2deg(c["psi"] - c["psi"][0])
    ext = []
    for a, b in zip(ks[:-1], ks[1:], strict=False):
        seg = dpsi[a:b + 1]
        ext.append(seg.max() - 20.0 if d[a - 1] > 0 else -seg.min() - 20.0)
    return c["t"][ks], np.array(ext)


@pytest.mark.parametrize("kind", plants.PLANTS)
def test_simulated_zigzag_summary_agrees_with_its_trajectory(kind):
    # the inputs: 85 N per thruster (1 m/s), 6 N m
    inputs = ManeuverInputs.resolve("zigzag", P, thrust=85.0, moment=6.0)
    res = maneuvers.run_maneuver("zigzag", plants.make_plant(kind, P), inputs=inputs)
    s = res.summary
    times, ext = _read_off(res)
    np.testing.assert_allclose(s["switch_times_s"], times, atol=1e-9)
    np.testing.assert_allclose(s["overshoot_angles_deg"][: len(ext)], ext, atol=1e-9)
    np.testing.assert_allclose(s["periods_s"], times[2:] - times[:-2], atol=1e-9)
    # the numbers of the issue, read off its trajectory: 17.8, 36.6, 39.8, ~40 degrees; 29-34 s
    np.testing.assert_allclose(s["overshoot_angles_deg"][:4], [17.75, 36.57, 39.8, 40.1], atol=0.1)
    assert 28.5 < s["period_s"] < 29.5 and all(28.5 < p < 34.5 for p in s["periods_s"])


def test_approach_run_is_steady_with_a_thruster_lag():
    lagged = dataclasses.replace(P, thruster_tau=0.2)
    inputs = ManeuverInputs.resolve("zigzag", lagged, thrust=85.0, moment=6.0)
    res = maneuvers.run_maneuver("zigzag", plants.make_plant("analytic", lagged), duration=5, inputs=inputs)
    c = res.columns
    assert c["u"][0] == pytest.approx(lagged.steady_surge_speed(170.0), abs=1e-8)
    assert c["thrust_port"][0] == pytest.approx(85.0, abs=1e-8) and c["x"][0] == 0.0 and c["psi"][0] == 0.0
    # within the first 0.2 s the lag has barely moved the thrust; the speed has not dropped
    assert np.all(c["u"][:20] > 0.999)


def test_inputs_scale_with_the_vehicle_and_are_checked():
    heavy = load_vehicle("heavy-hull")
    a, b = ManeuverInputs.resolve("zigzag", P), ManeuverInputs.resolve("zigzag", heavy)
    assert a.thrust == 0.5 * P.thrust_max and b.thrust == 0.5 * heavy.thrust_max
    assert a.moment == pytest.approx(0.5 * 2 * P.lever_arm * 0.5 * P.thrust_max)
    f = ManeuverInputs.resolve("turning-circle", P, thrust_fraction=0.8, moment_fraction=-0.5)
    assert f.thrust == pytest.approx(120.0) and f.moment == pytest.approx(-0.5 * 2 * 0.3 * 30.0)
    for kw, fragment in [({"moment": 50.0}, "--moment must be in [-45, 45] N m"),
                         ({"thrust": 200.0}, "--thrust must be in (0, 150] N"),
                         ({"thrust_fraction": 1.5}, "--thrust-fraction must be in (0, 1]"),
                         ({"moment": 1.0, "moment_fraction": 0.1}, "not both")]:
        with pytest.raises(ConfigError, match=fragment.replace("[", r"\[").replace("(", r"\(")):
            ManeuverInputs.resolve("zigzag", P, **kw)


def test_steady_turning_radius_is_the_turning_circle():
    r = maneuvers.steady_turning_radius(P, 1.0)
    T0 = 0.5 * (P.X_u + P.X_uu)   # 85 N: a steady 1 m/s
    inputs = ManeuverInputs.resolve("turning-circle", P, thrust=T0, moment_fraction=1.0)
    res = maneuvers.run_maneuver("turning-circle", plants.make_plant("analytic", P), duration=60, inputs=inputs)
    assert r == pytest.approx(0.5 * res.summary["steady_turning_diameter_m"], rel=1e-3)
    assert maneuvers.steady_turning_radius(P, 1.3) > r     # faster: less moment to spare, wider turn


def test_zigzag_to_starboard_first_mirrors_the_port_one():
    port = maneuvers.run_maneuver("zigzag", plants.make_plant("analytic", P), duration=40,
                                  inputs=ManeuverInputs.resolve("zigzag", P, moment=10.0))
    stbd = maneuvers.run_maneuver("zigzag", plants.make_plant("analytic", P), duration=40,
                                  inputs=ManeuverInputs.resolve("zigzag", P, moment=-10.0))
    np.testing.assert_allclose(stbd.columns["psi"], -port.columns["psi"], atol=1e-12)
    assert stbd.summary["switch_times_s"] == port.summary["switch_times_s"]
    np.testing.assert_allclose(stbd.summary["overshoot_angles_deg"], port.summary["overshoot_angles_deg"], atol=1e-9)
