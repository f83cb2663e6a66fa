"""The closed-loop runner: tracking on both plants, batch = singles, divergence, metrics."""

import numpy as np
import pytest

from auv_mj.loop import metrics as M
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import simulate

TRANSIENT = ["metrics.transient=60"]


@pytest.fixture(scope="module")
def pd_runs():
    out = {}
    for name in ("circle", "paper-ellipse"):
        s = load_scenario(name, TRANSIENT)
        for plant in ("mujoco", "analytic"):
            out[name, plant] = simulate([s], plant=plant)[0]
    return out


@pytest.mark.parametrize("name", ["circle", "paper-ellipse"])
@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
def test_pd_keeps_the_vehicle_on_the_path(pd_runs, name, plant):
    r = pd_runs[name, plant]
    assert r.status == "ok"
    assert r.metrics["after_transient"]["rmse"]["y_e"] < 0.5
    assert r.metrics["after_transient"]["rmse"]["x_e"] < 0.5
    # and it really travelled the path at the set speed: target arc length ~ U_d * duration
    assert r.log["s"][-1] == pytest.approx(1.0 * r.scenario.duration, rel=0.05)


@pytest.mark.parametrize("name", ["circle", "paper-ellipse"])
def test_plants_agree_on_the_metrics(pd_runs, name):
    a, b = pd_runs[name, "mujoco"].metrics, pd_runs[name, "analytic"].metrics
    for key in ("ise", "iae", "rmse"):
        for e in ("x_e", "y_e"):
            assert a[key][e] == pytest.approx(b[key][e], rel=0.01), (key, e)
    assert a["control_tv"] == pytest.approx(b["control_tv"], rel=0.01)


def test_metrics_from_the_log_equal_the_online_accumulator(pd_runs):
    r = pd_runs["paper-ellipse", "mujoco"]
    log = r.log
    recomputed = M.from_log(log["t"], log["x_e"], log["y_e"], log["N"], log["saturated"] > 0,
                            r.scenario.control_period, r.scenario.metrics, log["sigma"])
    for key in ("ise", "iae", "rmse"):
        for e in ("x_e", "y_e"):
            assert recomputed[key][e] == pytest.approx(r.metrics[key][e], rel=1e-12)
            assert recomputed["after_transient"][key][e] == pytest.approx(
                r.metrics["after_transient"][key][e], rel=1e-12)
    for key in ("control_tv", "saturation_fraction", "settling_time", "control_rate_ise"):
        assert recomputed[key] == pytest.approx(r.metrics[key], rel=1e-12)
    # RMSE = sqrt(ISE / T) and the Cauchy-Schwarz bound T >= IAE^2 / ISE (docs/model.md §5.2)
    T = len(log["t"]) * r.scenario.control_period
    for e in ("x_e", "y_e"):
        assert r.metrics["rmse"][e] == pytest.approx(np.sqrt(r.metrics["ise"][e] / T), rel=1e-12)
        assert T >= r.metrics["iae"][e] ** 2 / r.metrics["ise"][e] - 1e-9


DISTURBED = ["duration=120", "disturbance.preset=paper", "disturbance.current=[0.1, -0.05]",
             "disturbance.current_sigma=0.05", "disturbance.current_tau=30",
             "disturbance.noise.position=0.1", "disturbance.noise.heading=0.01"]


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
def test_batch_of_seeds_equals_single_runs(plant):
    scenarios = [load_scenario("paper-ellipse", DISTURBED + [f"seed={k}"]) for k in range(8)]
    batch = simulate(scenarios, plant=plant)
    singles = [simulate([s], plant=plant)[0] for s in scenarios]
    for b, s in zip(batch, singles, strict=False):
        for col in ("x", "y", "psi", "u", "N", "y_e", "tau_x", "current_x"):
            np.testing.assert_allclose(b.log[col], s.log[col], rtol=0, atol=1e-9)
        assert b.metrics["ise"]["y_e"] == pytest.approx(s.metrics["ise"]["y_e"], abs=1e-9)
    # the seeds really differ
    assert len({round(r.metrics["ise"]["y_e"], 9) for r in batch}) == 8


def test_divergence_is_reported_and_the_batch_finishes():
    good = load_scenario("paper-ellipse", ["duration=400"])
    off = load_scenario("paper-ellipse", ["duration=400", "controller.gains.k_p=0", "controller.gains.k_d=0"])
    spinning = load_scenario("paper-ellipse", ["duration=400", "initial_state=[0, 0, 0, 0, 0, 100]"])
    results = simulate([good, off, spinning])
    assert [r.status for r in results] == ["ok", "diverged", "diverged"]
    assert "path error beyond" in results[1].reason and results[1].diverged_at > 0
    assert "yaw rate" in results[2].reason and results[2].diverged_at == 0.0
    for r in results[1:]:
        assert r.metrics["ise"]["y_e"] == float("inf") and r.metrics["rmse"]["x_e"] == float("inf")
    assert len(results[0].log["t"]) == good.updates
    assert np.isfinite(results[0].metrics["ise"]["y_e"])


def test_metrics_only_mode_gives_the_same_metrics():
    s = load_scenario("circle", ["duration=100"])
    full = simulate([s])[0]
    lean = simulate([s], record=False)[0]
    assert lean.log is None
    assert lean.metrics == full.metrics


def test_saturation_is_counted_and_applied_thrust_stays_in_limits():
    s = load_scenario("circle", ["duration=60", "guidance.speed=2.0"])  # faster than the hull can go
    r = simulate([s])[0]
    assert r.metrics["saturation_fraction"] > 0.9
    assert r.log["thrust_port"].max() <= 150.0 and r.log["thrust_stbd"].min() >= -150.0
    np.testing.assert_allclose(r.log["F_u_applied"], r.log["thrust_port"] + r.log["thrust_stbd"])
