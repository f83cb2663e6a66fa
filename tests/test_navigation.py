"""The navigation layer (docs/model.md §8): sensor models, the EKF and the autopilot on the estimate.

Every closed-loop check runs compiled batches on the analytic plant. Bounds come from the filter's
own statistics (chi-square bounds on NEES and NIS), the sensors' error budget, or the linear
Kalman filter theory of the stationary case.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.stats import chi2

from auv_mj.errors import ConfigError
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import simulate
from auv_mj.navigation import ekf
from auv_mj.navigation.layout import STATE
from auv_mj.physics.dynamics import derivative, param_vector
from auv_mj.physics.vehicle import load_vehicle

NOMINAL = ["navigation.filter=ekf", "disturbance.current_max=0.3", "disturbance.current_sigma=0.05",
           "navigation.q_velocity=0.01", "navigation.q_yaw_rate_deg=0.05"]   # the model matches the plant
ROBUST = ["disturbance.preset=robust"]                                       # the defaults, filter on


def _runs(overrides, seeds, duration=300.0, record=True, scenario="paper-ellipse"):
    runs = [load_scenario(scenario, [*overrides, f"duration={duration}", f"seed={k}"]) for k in seeds]
    return simulate(runs, plant="analytic", record=record)


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


# -- the filter's kernels ------------------------------------------------------------------------------

def test_jacobian_matches_central_differences_of_the_model():
    prm = param_vector(load_vehicle("flatfish-185"))
    rng = np.random.default_rng(1)
    for _ in range(20):
        xh = np.zeros(STATE.size)
        xh[2:8] = rng.normal(0, [1.0, 0.8, 0.2, 0.1, 0.3, 0.3])
        A = np.zeros((6, 6))
        ekf.jacobian(prm, xh, A)
        tp, ts = rng.uniform(-50, 150, 2)

        def f(x, tp=tp, ts=ts):
            return np.array(derivative(prm, False, x[2], x[3], x[4], x[5], 0.0, 0.0, tp, ts, x[6], x[7], 0, 0, 0)[:6])

        num = np.zeros((6, 6))
        for m in range(6):
            h = 1e-6
            e = np.zeros(STATE.size)
            e[2 + m] = h
            num[:, m] = (f(xh + e) - f(xh - e)) / (2 * h)
        np.testing.assert_allclose(A, num, rtol=1e-5, atol=1e-7)


def test_joseph_update_is_the_textbook_product_and_keeps_p_symmetric_pd():
    rng = np.random.default_rng(2)
    n = STATE.size
    prm = param_vector(load_vehicle("flatfish-185"))
    L = rng.normal(size=(n, n))
    P = L @ L.T + n * np.eye(n)
    xh = np.zeros(n)
    xh[3] = 1.0
    H = np.zeros((2, n))
    H[0, 0], H[1, 1] = 1.0, 1.0
    nu, R = np.array([0.3, -0.2]), np.array([4.0, 4.0])
    P0 = P.copy()
    PHt, K = np.empty((n, 2)), np.empty((n, 2))
    nis, ok = ekf.update(xh, P, H, 2, nu, R, math.inf, PHt, K)
    S = H @ P0 @ H.T + np.diag(R)
    Kr = P0 @ H.T @ np.linalg.inv(S)
    IKH = np.eye(n) - Kr @ H
    np.testing.assert_allclose(P, IKH @ P0 @ IKH.T + Kr @ np.diag(R) @ Kr.T, rtol=1e-10, atol=1e-10)
    assert ok and nis == pytest.approx(nu @ np.linalg.solve(S, nu), rel=1e-12)
    assert ekf.update(xh, P, H, 2, np.array([100.0, 0.0]), R, 13.8, PHt, K) == (pytest.approx(
        100.0 ** 2 * np.linalg.inv(H @ P @ H.T + np.diag(R))[0, 0], rel=1e-9), False)
    # many cycles of time and measurement updates with tiny measurement noise: still symmetric PD
    qd = np.full(n, 1e-8)
    A, FP = np.empty((6, 6)), np.empty((n, n))
    for k in range(5000):
        ekf.predict(xh, P, prm, 0.05, 80.0, 60.0, qd, A, FP)
        Hk = np.zeros((2, n))
        Hk[0, k % 9], Hk[1, (k + 3) % 9] = 1.0, 1.0
        ekf.update(xh, P, Hk, 2, rng.normal(0, 1e-3, 2), np.array([1e-8, 1e-8]), math.inf, PHt, K)
    assert ekf.symmetric_pd(P)


def test_sparse_kernels_equal_the_dense_products():
    """`predict` and `update` visit only the structural non-zeros of A and H (docs/model.md §8.2):
    the time update is F P F^T + Q T with F = I + T A, and the scalar update with the gyro's
    two-entry H is the Joseph form, as dense matrix products (to rounding)."""
    rng = np.random.default_rng(5)
    n = STATE.size
    prm = param_vector(load_vehicle("flatfish-185"))
    for _ in range(20):
        L = rng.normal(size=(n, n))
        P = L @ L.T + n * np.eye(n)
        xh = np.zeros(n)
        xh[2:9] = rng.normal(0, [1.0, 0.8, 0.2, 0.1, 0.3, 0.3, 0.01])
        P0, x0 = P.copy(), xh.copy()
        qd = rng.uniform(1e-6, 1e-4, n)
        A, FP = np.empty((6, 6)), np.empty((n, n))
        ekf.predict(xh, P, prm, 0.05, 80.0, 60.0, qd, A, FP)
        A6 = np.empty((6, 6))
        ekf.jacobian(prm, x0, A6)
        for j in range(6):   # the structure predict's written-out sums cover (ekf._A_LO, ekf._A_HI)
            assert not A6[j, :ekf._A_LO[j]].any() and not A6[j, ekf._A_HI[j]:].any()
        F = np.eye(n)
        F[0:6, 2:8] += 0.05 * A6
        np.testing.assert_allclose(P, F @ P0 @ F.T + np.diag(qd), rtol=1e-12, atol=1e-12 * np.abs(P0).max())
        H = np.zeros((2, n))
        H[0, STATE.index.r], H[0, STATE.index.gyro_bias] = 1.0, 1.0
        P0 = P.copy()
        PHt, K = np.empty((n, 2)), np.empty((n, 2))
        nu, R = np.array([0.01, 0.0]), np.array([1e-4, 1.0])
        ekf.update(xh, P, H, 1, nu, R, math.inf, PHt, K)
        h = H[:1]
        S = h @ P0 @ h.T + R[0]
        Kr = P0 @ h.T / S
        IKH = np.eye(n) - Kr @ h
        np.testing.assert_allclose(P, IKH @ P0 @ IKH.T + R[0] * Kr @ Kr.T, rtol=1e-10, atol=1e-12 * np.abs(P0).max())


# -- consistency ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("case", ["nominal", "robust"])
def test_nees_and_nis_of_each_sensor_lie_in_their_95_percent_chi_square_bounds(case):
    """N = 50 Monte-Carlo runs. The time average of the N-run mean NEES of (x, y, psi) (3 dof) and
    each sensor's mean NIS (m dof) lie within [chi2_0.025(m N), chi2_0.975(m N)] / N: the bound of
    an N-run average, which time averaging only tightens (docs/model.md §8.7)."""
    N = 50
    res = _runs(NOMINAL if case == "nominal" else ROBUST, range(N), duration=200.0)
    assert all(r.status == "ok" for r in res)
    nees = np.array([r.log["nees"] for r in res])          # (N, K)
    lo, hi = chi2.ppf(0.025, 3 * N) / N, chi2.ppf(0.975, 3 * N) / N
    assert lo <= nees.mean(axis=0).mean() <= hi
    if case == "nominal":   # the model matches: per step too, the N-run average is in its bounds
        inside = np.mean((nees.mean(axis=0) >= lo) & (nees.mean(axis=0) <= hi))
        assert inside > 0.85
    for sensor, m in (("compass", 1), ("gyro", 1), ("dvl", 2), ("fix", 2)):
        mean = np.mean([r.metrics["navigation"]["nis"][sensor]["mean_nis"] for r in res])
        assert chi2.ppf(0.025, m * N) / N <= mean <= chi2.ppf(0.975, m * N) / N, (sensor, mean)


# -- convergence, dead reckoning, outliers, biases ------------------------------------------------------

def test_converges_from_a_wrong_initial_estimate_within_three_sigma_after_a_few_fixes():
    """Start 10 m and 20 deg off (the prior says so: 10 m, 20 deg 1-sigma). From the 6th fix on
    (30 s) the ensemble RMS error of x, y and psi over 10 seeds stays within 3 of the filter's 1-sigma
    and the position error is below a fifth of the initial 10 m; at the end every run is within 3 sigma."""
    over = [*NOMINAL, "navigation.initial_error=[10.0, 0.0, 20.0]", "navigation.initial_position_sd=10.0",
            "navigation.initial_heading_sd_deg=20.0"]
    res = _runs(over, range(10), duration=60.0)
    logs = [r.log for r in res]
    for c in logs:
        assert math.hypot(c["x"][0] - c["x_hat"][0], c["y"][0] - c["y_hat"][0]) == pytest.approx(10.0, abs=1e-9)
    late = logs[0]["t"] >= 30.0
    for true, est, sd in (("x", "x_hat", "x_hat_sd"), ("y", "y_hat", "y_hat_sd"), ("psi", "psi_hat", "psi_hat_sd")):
        err = np.array([_wrap(c[true] - c[est]) for c in logs])[:, late]
        sig = np.array([c[sd] for c in logs])[:, late]
        assert np.all(np.sqrt(np.mean(err ** 2, axis=0)) <= 3.0 * np.sqrt(np.mean(sig ** 2, axis=0))), true
        assert np.all(np.abs(err[:, -1]) <= 3.0 * sig[:, -1]), true
    pos = np.array([np.hypot(c["x"] - c["x_hat"], c["y"] - c["y_hat"]) for c in logs])[:, late]
    assert np.sqrt(np.mean(pos ** 2, axis=0)).max() < 2.0


def test_dead_reckoning_drift_is_within_the_dvl_compass_budget_and_fixes_pull_it_back():
    """Fixes off for 300 s (DVL 5 % + 1 cm/s, compass 2 deg, so that drift dominates): the RMS
    position error grows, by no more than the dead-reckoning budget
    3 sqrt((d sigma_psi)^2 + sigma_v^2 dt_dvl tau) over the distance d run in the outage tau
    (sigma_psi the filter's heading 1-sigma, sigma_v the DVL's noise); 60 s after fixes resume it
    is back below its value at the end of the outage."""
    t0, t1 = 60.0, 360.0
    over = [*NOMINAL, "navigation.sensors.dvl.sigma_fraction=0.05", "navigation.sensors.dvl.sigma_floor=0.01",
            "navigation.sensors.compass.sigma_deg=2.0", "navigation.sensors.dvl.outage_rate=0.0",
            f"navigation.sensors.fix.off_window=[{t0}, {t1}]"]
    res = _runs(over, range(30), duration=t1 + 60.0)
    c = [r.log for r in res]
    t = c[0]["t"]
    err = np.array([np.hypot(x["x"] - x["x_hat"], x["y"] - x["y_hat"]) for x in c])
    rms = np.sqrt(np.mean(err ** 2, axis=0))
    k0, k1, k2 = (int(np.searchsorted(t, v)) for v in (t0, t1, t1 + 60.0 - 0.05))
    speed = np.mean([np.hypot(x["u"], x["v"])[k0:k1].mean() for x in c])
    d = speed * (t1 - t0)
    sigma_psi = np.mean([x["psi_hat_sd"][k0:k1].mean() for x in c])
    sigma_v = 0.05 * speed + 0.01
    budget = 3.0 * math.sqrt((d * sigma_psi) ** 2 + sigma_v ** 2 * 0.2 * (t1 - t0))
    growth = math.sqrt(max(rms[k1] ** 2 - rms[k0] ** 2, 0.0))
    assert rms[k1] > 1.2 * rms[k0]                      # it does drift without fixes
    assert growth <= budget, (growth, budget)
    assert rms[k2] < 0.8 * rms[k1]                       # and fixes pull it back
    sd = np.mean([x["x_hat_sd"] for x in c], axis=0)
    assert sd[k1] > sd[k0] and sd[k2] < sd[k1]


def test_gross_outlier_fixes_are_rejected_and_counted():
    """Outliers of 200 m 1-sigma in 10 % of the fixes: each is rejected by the chi-square gate (one
    within 10 m of the truth would pass, probability 0.1 %), counted, and never pulls the estimate."""
    over = [*NOMINAL, "navigation.sensors.fix.outlier_probability=0.1", "navigation.sensors.fix.outlier_sigma=200"]
    res = _runs(over, range(10), duration=300.0)
    clean = _runs([*NOMINAL, "navigation.sensors.fix.outlier_probability=0"], range(10), duration=300.0)
    drawn = sum(r.metrics["navigation"]["outliers_drawn"] for r in res)
    assert drawn >= 20
    for r in res:
        nav = r.metrics["navigation"]
        assert nav["outliers_rejected"] == nav["outliers_drawn"]
        assert nav["fixes_rejected"] >= nav["outliers_rejected"]
        assert np.nansum(r.log["fix_rejected"]) == nav["fixes_rejected"]
    # the rejected fixes are lost information, nothing more: the error is about the outlier-free one's
    rms = lambda rs: math.sqrt(np.mean([r.metrics["navigation"]["position_error_rms"] ** 2 for r in rs]))  # noqa: E731
    assert rms(res) < 1.25 * rms(clean)


def test_constant_gyro_bias_and_constant_current_are_estimated():
    """A constant gyro bias (0.2 deg/s 1-sigma per seed, no random walk) to within 0.005 deg/s and a
    constant current (0.2, -0.1) m/s to within 0.01 m/s after 300 s on the nominal plant."""
    over = ["navigation.filter=ekf", "navigation.sensors.gyro.bias_deg_s=0.2", "navigation.sensors.gyro.bias_walk=0",
            "disturbance.current=[0.2, -0.1]"]
    for r in _runs(over, range(6), duration=300.0):
        nav = r.metrics["navigation"]["final_estimate"]
        b = r.draws["navigation"]["gyro_bias_initial"]
        assert abs(math.degrees(nav["gyro_bias"] - b)) < 0.005
        assert abs(b) > 0 and nav["current"] == pytest.approx([0.2, -0.1], abs=0.01)


# -- reproducibility, HIL -----------------------------------------------------------------------------

def test_same_seed_same_estimates_whatever_the_batch_or_threads():
    cols = ("x_hat", "y_hat", "psi_hat", "u_hat", "current_x_hat", "gyro_bias_hat", "fix_x")
    a = _runs(ROBUST, [3], duration=60.0)[0].log
    runs = [load_scenario("paper-ellipse", [*ROBUST, "duration=60", f"seed={k}"]) for k in (5, 3, 4)]
    b = simulate(runs, plant="analytic", nthread=2)
    for col in cols:
        np.testing.assert_array_equal(a[col], b[1].log[col])
    assert not np.allclose(a["x_hat"], b[0].log["x_hat"])
    ref = simulate(runs[1:2], plant="analytic", engine="reference")[0].log
    for col in cols:
        np.testing.assert_allclose(ref[col], a[col], rtol=0, atol=1e-9)


def test_filter_on_in_hil_gives_the_offline_commands_for_the_same_packets():
    """The HIL controller (`ControlLaw`) gets the offline run's true states as packets k = 0..K-1:
    its sensors + EKF + autopilot give the offline yaw moments and surge forces."""
    from auv_mj.experiments.hil import _COMMAND_FLOATS, ControlLaw

    over = [*ROBUST, "disturbance.uncertainty_thrust=false", "disturbance.fault_fraction=0"]
    s = load_scenario("paper-ellipse", [*over, "duration=40", "seed=7"])
    log = simulate([s], plant="analytic")[0].log
    law = ControlLaw(s)
    cmds = [dict(zip(_COMMAND_FLOATS, law([log[c][k] for c in ("x", "y", "psi", "u", "v", "r")], k), strict=True))
            for k in range(len(log["t"]))]
    for name in ("N", "thrust_port", "thrust_stbd", "psi_d"):
        np.testing.assert_allclose([c[name] for c in cmds], log[name], rtol=0, atol=1e-9, err_msg=name)


# -- closed loop ---------------------------------------------------------------------------------------

def _heading_theory(s) -> float:
    """Steady-state 1-sigma of the heading estimate's error on a straight line (linear theory of
    docs/model.md §8.7): the filter's gains from its own Riccati recursion for the heading channel
    (psi, r, b_g) with its Q, the actual error covariance from the same gains with the truth's
    process noise (none on psi and r for the nominal plant; the gyro-bias walk), periodic over
    one compass period; the average variance of what the autopilot reads."""
    c, g = s.navigation, s.navigation.sensors
    T = s.control_period
    p = s.vehicle_params()
    m33 = p.inertia_z - p.N_rdot
    F = np.array([[1.0, T, 0.0], [0.0, 1.0 - T * p.N_r / m33, 0.0], [0.0, 0.0, 1.0]])
    walk = math.radians(g.gyro.bias_walk) ** 2 * T
    Qf = np.diag([math.radians(c.q_heading_deg) ** 2 * T, math.radians(c.q_yaw_rate_deg) ** 2 * T, walk])
    Qt = np.diag([0.0, 0.0, walk])
    Rc, Rg = math.radians(g.compass.sigma_deg) ** 2, math.radians(g.gyro.sigma_deg_s) ** 2
    Hc, Hg = np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 1.0]])
    every = round(1.0 / (g.compass.rate * T))
    Pf, Pa = np.diag([1e-4, 1e-4, 1e-6]), np.diag([1e-4, 1e-4, 1e-6])
    var = []
    for k in range(40000):
        Pf, Pa = F @ Pf @ F.T + Qf, F @ Pa @ F.T + Qt
        for H, R, due in ((Hc, Rc, k % every == 0), (Hg, Rg, True)):
            if due:
                K = Pf @ H.T / (H @ Pf @ H.T + R)
                IKH = np.eye(3) - K @ H
                Pf = IKH @ Pf @ IKH.T + R * K @ K.T
                Pa = IKH @ Pa @ IKH.T + R * K @ K.T
        if k >= 40000 - 2 * every:
            var.append(Pa[0, 0])
    return math.sqrt(np.mean(var))


def test_filter_reduces_the_heading_noise_the_controller_sees_by_the_predicted_factor():
    """Straight line, nominal plant: the heading the autopilot reads has the compass's 0.5 deg of
    noise without the filter (the raw-noise configuration) and the linear-theory value with it; the
    measured ratio is the predicted one to within 20 % (40 seeds x 200 s, after 50 s)."""
    on = _runs(["navigation.filter=ekf"], range(40), duration=250.0, scenario="paper-line")
    off = _runs(["navigation.filter=none", "disturbance.noise.heading=0.008726646259971648"], range(10),
                duration=250.0, scenario="paper-line")
    late = on[0].log["t"] >= 50.0
    sd_on = np.sqrt(np.mean([np.mean(_wrap(r.log["psi_hat"] - r.log["psi"])[late] ** 2) for r in on]))
    sd_off = np.sqrt(np.mean([np.mean(_wrap(r.log["psi_hat"] - r.log["psi"])[late] ** 2) for r in off]))
    assert sd_off == pytest.approx(math.radians(0.5), rel=0.03)
    predicted = _heading_theory(on[0].scenario) / math.radians(0.5)
    assert predicted < 0.5
    assert sd_on / sd_off == pytest.approx(predicted, rel=0.2), (sd_on / sd_off, predicted)


# -- configuration and the CLI ------------------------------------------------------------------------

def test_presets_choose_the_filter_and_bad_values_name_their_key():
    assert load_scenario("paper-ellipse", ["disturbance.preset=robust"]).navigation.filter == "ekf"
    assert load_scenario("paper-ellipse", ["disturbance.preset=paper"]).navigation.filter == "none"
    assert load_scenario("paper-ellipse").navigation.filter == "none"
    assert load_scenario("paper-ellipse", ["disturbance.preset=robust", "navigation.filter=none"]
                         ).navigation.filter == "none"
    for option, key in (("navigation.filter=kalman", "navigation.filter"),
                        ("navigation.sensors.dvl.rate=3", "navigation.sensors.dvl.rate"),
                        ("navigation.sensors.fix.latency=9", "navigation.sensors.fix.latency"),
                        ("navigation.sensors.compass.sigma_deg=-1", "navigation.sensors.compass.sigma_deg"),
                        ("navigation.sensors.gps.rate=1", None)):
        with pytest.raises(ConfigError) as exc:
            load_scenario("paper-ellipse", ["disturbance.preset=robust", option])
        assert key is None or exc.value.key == key
        assert "--set" in str(exc.value)


def test_cli_run_under_robust_writes_the_navigation_block_and_the_estimate_track(tmp_path):
    from auv_mj.io import recording

    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "auv_mj.cli", "run", "paper-ellipse", "--set",
                           "disturbance.preset=robust", "--set", "duration=30", "--plant", "analytic", "--out",
                           str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "metrics.json").read_text())
    nav = doc["navigation"]
    assert nav["filter"] == "ekf" and nav["fixes_accepted"] >= 4 and nav["position_error_rms"] < 3.0
    for key in ("position_error_rms", "position_error_max", "heading_error_rms", "heading_error_max", "mean_nees",
                "fixes_rejected", "longest_time_without_fix"):
        assert math.isfinite(nav[key])
    assert "gyro_bias_initial" in doc["draws"]["navigation"]
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert {"x_hat", "y_hat", "psi_hat", "u_hat", "v_hat", "r_hat", "x_hat_sd", "y_hat_sd", "psi_hat_sd"} <= set(header)
    t, series = recording.read_series(out / "run.rrd", "navigation_error")
    assert len(t) == 600 and "position_error [m]" in series
    bad = subprocess.run([sys.executable, "-m", "auv_mj.cli", "run", "paper-ellipse", "--set",
                          "navigation.filter=kalman", "--out", str(tmp_path / "bad")], capture_output=True, text=True)
    assert bad.returncode == 2 and "navigation.filter" in bad.stderr and "Traceback" not in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1 and not (tmp_path / "bad").exists()
