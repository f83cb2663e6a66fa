"""Standard manoeuvres: both plants give the same manoeuvre, and the summaries are consistent."""

import numpy as np
import pytest

from auv_mj.physics import maneuvers
from auv_mj.physics import plants
from auv_mj.physics.vehicle import load_vehicle

P = load_vehicle()


@pytest.fixture(scope="module")
def turning():
    return {k: maneuvers.run_maneuver("turning-circle", plants.make_plant(k, P)) for k in plants.PLANTS}


def test_turning_circle_is_the_same_on_both_plants(turning):
    mj, an = turning["mujoco"], turning["analytic"]
    for col in ("x", "y", "psi"):
        np.testing.assert_allclose(mj.columns[col], an.columns[col], atol=1e-6)
    for key in ("advance_m", "transfer_m", "tactical_diameter_m", "steady_turning_diameter_m", "steady_speed_mps"):
        assert mj.summary[key] == pytest.approx(an.summary[key], rel=1e-6), key


def test_turning_circle_summary_is_geometrically_consistent(turning):
    s = turning["mujoco"].summary
    # the fitted circle of the steady track and U/|r| describe the same circle
    assert s["steady_turning_diameter_m"] == pytest.approx(s["steady_turning_diameter_kinematic_m"], rel=1e-3)
    assert 0 < s["transfer_m"] < s["tactical_diameter_m"]
    assert s["steady_yaw_rate_radps"] > 0  # +dT is a turn to port
    # steady speed is below the approach speed (drift and yaw increase the drag)
    assert s["steady_speed_mps"] < P.steady_surge_speed(2 * maneuvers.APPROACH_THRUST)
    assert s["steady_drift_angle_rad"] < 0  # the bow points inside the turn: v < 0 when turning to port


def test_surge_step_reaches_the_damping_root():
    for kind in plants.PLANTS:
        s = maneuvers.run_maneuver("surge-step", plants.make_plant(kind, P)).summary
        assert s["steady_speed_mps"] == pytest.approx(s["steady_speed_theory_mps"], rel=1e-6)
        assert s["steady_speed_theory_mps"] == pytest.approx(1.0, rel=1e-12)
        # small-signal time constant at the end speed is m11/(X_u + 2 X_uu u) = 0.80 s; the large
        # step from rest is slower at first (lower damping), so tau_63 lies between 0.8 and m11/X_u
        assert 215 / 270 < s["time_constant_s"] < 215 / 70


def test_zigzag_switches_at_the_heading_threshold():
    res = {k: maneuvers.run_maneuver("zigzag", plants.make_plant(k, P)) for k in plants.PLANTS}
    mj, an = res["mujoco"], res["analytic"]
    assert mj.summary["switch_times_s"] == an.summary["switch_times_s"]
    assert len(mj.summary["switch_times_s"]) >= 4
    dpsi = np.rad2deg(mj.columns["psi"])
    assert dpsi.max() > 20 and dpsi.min() < -20
    for o1, o2 in zip(mj.summary["overshoot_angles_deg"], an.summary["overshoot_angles_deg"]):
        assert o1 == pytest.approx(o2, abs=1e-6)
        assert o1 > 0
