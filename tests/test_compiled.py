"""The compiled loop gives the reference loop's trajectories and metrics (every scenario, controller, plant)."""

import numpy as np
import pytest

from auv_mj.controllers.registry import BUILTIN_NAMES
from auv_mj.loop.scenario import builtin_scenarios, load_scenario
from auv_mj.loop.simulation import simulate

CONTROLLERS = BUILTIN_NAMES   # every built-in law (auv_mj.controllers.registry)
DISTURBED = ["disturbance.preset=paper", "disturbance.current=[0.1, -0.05]", "disturbance.current_sigma=0.05",
             "disturbance.current_tau=30", "disturbance.noise.position=0.1", "disturbance.noise.heading=0.01",
             "disturbance.noise.yaw_rate=0.001"]
TOL = 1e-9


def _flat(d, prefix=""):
    for k, v in (enumerate(d) if isinstance(d, list) else d.items()):
        if isinstance(v, (dict, list)):
            yield from _flat(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def assert_same(ref, new):
    for a, b in zip(ref, new, strict=True):
        assert (a.status, a.reason, a.diverged_at) == (b.status, b.reason, b.diverged_at)
        ma, mb = dict(_flat(a.metrics)), dict(_flat(b.metrics))
        assert ma.keys() == mb.keys()
        for k, x in ma.items():
            if x is None or isinstance(x, str) or not np.isfinite(x):
                assert x == mb[k], k
            else:
                assert mb[k] == pytest.approx(x, rel=TOL, abs=TOL), k
        if a.log is None:
            assert b.log is None
            continue
        assert a.log.keys() == b.log.keys()
        for col, values in a.log.items():
            np.testing.assert_allclose(b.log[col], values, rtol=0, atol=TOL, err_msg=col)


@pytest.mark.parametrize("name", builtin_scenarios())
def test_compiled_loop_equals_the_reference_loop(name):
    """Every controller on both plants, undisturbed and with every disturbance source on."""
    for controller in CONTROLLERS:
        for extra in ([], DISTURBED):
            fixed = ["path.seed=3"] if name == "random" else []   # a random path is drawn per seed: one batch
            runs = [load_scenario(name, ["duration=6", f"controller.name={controller}", f"seed={k}", *fixed, *extra])
                    for k in range(2)]
            for plant in ("analytic", "mujoco"):
                assert_same(simulate(runs, plant=plant, engine="reference"), simulate(runs, plant=plant))


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
def test_controller_internals_match(plant):
    """The logged controller states (surge integral, STA-SOSMC's int e, w, tau_hat and its adapted
    gain) are the same in both loops, with every disturbance source on (noise, saturation); they are
    filled where the law has them and NaN where it has not."""
    runs = [load_scenario("paper-ellipse", ["duration=10", f"controller.name={c}", *g, *DISTURBED])
            for c, g in (("sta-sosmc", ["controller.gains.adaptive=1"]), ("pd", []))]
    for run in runs:
        ref, new = simulate([run], plant=plant, engine="reference"), simulate([run], plant=plant)
        assert_same(ref, new)
        law = ("int_e_psi", "sta_w", "tau_hat", "adaptive_gain")
        sta = run.controller.name == "sta-sosmc"
        assert np.isfinite(new[0].log["int_e_u"]).all()
        for col in law:
            assert (np.isfinite(new[0].log[col]).all() if sta else np.isnan(new[0].log[col]).all()), col
        if sta:   # the gain adapted (away from k1 = 0.1)
            assert np.ptp(new[0].log["adaptive_gain"]) > 1e-3


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
def test_divergence_and_partial_recording_match(plant):
    good = load_scenario("paper-ellipse", ["duration=30", "controller.name=sta-sosmc", "disturbance.preset=paper"])
    off = load_scenario("paper-ellipse", ["duration=30", "controller.gains.k_p=0", "controller.gains.k_d=0",
                                          "metrics.divergence_distance=3"])
    spinning = load_scenario("paper-ellipse", ["duration=30", "initial_state=[0, 0, 0, 0, 0, 100]",
                                               "metrics.divergence_distance=3"])
    batch = [off, spinning]
    record = [True, False]
    ref = simulate(batch, plant=plant, record=record, engine="reference")
    new = simulate(batch, plant=plant, record=record)
    assert [r.status for r in new] == ["diverged", "diverged"]
    assert "path error beyond" in new[0].reason and "yaw rate" in new[1].reason
    assert_same(ref, new)
    assert_same(simulate([good], plant=plant, record=False, engine="reference"),
                simulate([good], plant=plant, record=False))


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
def test_threads_and_batching_do_not_change_the_numbers(plant):
    runs = [load_scenario("circle", ["duration=10", "disturbance.preset=paper", "disturbance.noise.heading=0.01",
                                     f"seed={k}"]) for k in range(4)]
    serial = simulate(runs, plant=plant, nthread=1)
    threaded = simulate(runs, plant=plant, nthread=0)
    singles = [simulate([s], plant=plant)[0] for s in runs]
    for a, b, c in zip(serial, threaded, singles, strict=False):
        for col in ("x", "y", "psi", "N", "y_e"):
            np.testing.assert_array_equal(a.log[col], b.log[col])
            np.testing.assert_array_equal(a.log[col], c.log[col])


def test_uncertainty_per_run_reaches_the_mujoco_plant():
    """Runs that differ in their true parameters (per-run MjModel copies) match the reference Batch."""
    runs = [load_scenario("paper-ellipse", ["duration=10", f"disturbance.uncertainty={u}"]) for u in (0.0, 0.3, -0.2)]
    ref = simulate(runs, plant="mujoco", engine="reference")
    new = simulate(runs, plant="mujoco")
    assert_same(ref, new)
    assert abs(new[1].log["y"][-1] - new[0].log["y"][-1]) > 1e-4   # the plants really differ


def test_reused_mujoco_models_carry_nothing_over_from_earlier_batches():
    """A process reuses its MjModel / MjData pairs across batches (`compiled._MujocoRuns`): a batch
    run after batches with other true parameters, a current and thruster lag states gives the
    numbers it gives in a fresh process (each run's plant fields, state and current rewritten)."""
    import subprocess
    import sys

    robust = ["duration=8", "disturbance.preset=robust"]
    first = [load_scenario("circle", [*robust, f"seed={k}"]) for k in range(3)]
    other = [load_scenario("circle", [*robust, "disturbance.uncertainty=0.4", "disturbance.current=[0.3, 0.2]",
                                      f"seed={k}"]) for k in range(10, 14)]
    a = simulate(first, plant="mujoco")
    simulate(other, plant="mujoco")
    b = simulate(first, plant="mujoco")
    for x, y in zip(a, b, strict=True):
        for col in ("x", "y", "psi", "u", "r", "N"):
            np.testing.assert_array_equal(x.log[col], y.log[col])
    code = ("from auv_mj.loop.scenario import load_scenario; from auv_mj.loop.simulation import simulate; "
            f"r = simulate([load_scenario('circle', {[*robust, 'seed=0']!r})], plant='mujoco')[0]; "
            "print(repr(float(r.log['x'][-1])), repr(float(r.log['r'][-1])))")
    fresh = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert [float(v) for v in fresh] == [float(b[0].log["x"][-1]), float(b[0].log["r"][-1])]


def test_progress_is_reported_between_blocks():
    calls = []
    simulate([load_scenario("circle", ["duration=60"])], plant="analytic", progress=lambda k, K: calls.append((k, K)))
    assert calls and calls[-1][0] == calls[-1][1] == 1200


@pytest.mark.parametrize("law", ["los", "ilos", "alos"])
def test_waypoint_switching_and_leg_metrics_match(law):
    runs = [load_scenario("lawnmower", ["duration=120", f"guidance.law={law}", "guidance.switching=along-track",
                                        "controller.name=sta-sosmc", "disturbance.preset=paper", f"seed={k}"])
            for k in range(2)]
    for plant in ("analytic", "mujoco"):
        ref, new = simulate(runs, plant=plant, engine="reference"), simulate(runs, plant=plant)
        assert_same(ref, new)
        assert new[0].metrics["legs"][0]["time_s"] > 0


def test_tune_on_the_analytic_fast_path_reports_the_mujoco_cost(tmp_path):
    import tomllib

    from auv_mj import cli

    out = tmp_path / "t"
    assert cli.main(["tune", "circle", "--controller", "pd", "--population", "4", "--iterations", "2",
                     "--plant", "analytic", "--set", "duration=30", "--executor", "serial", "--out", str(out)]) == 0
    check = tomllib.loads((out / "best.toml").read_text())["tuning"]["plant_check"]
    assert check["plant"] == "mujoco" and np.isfinite(check["cost"])
    # the two plants integrate the same model (to ~1e-7 m with RK4 at dt 0.01 s): the costs agree closely
    assert check["relative_difference"] == pytest.approx((check["cost"] - check["cost_analytic"])
                                                         / check["cost_analytic"])
    assert abs(check["relative_difference"]) < 1e-6


def test_compare_on_the_analytic_fast_path_checks_a_sample_on_mujoco(tmp_path):
    import json

    from auv_mj import cli

    out = tmp_path / "c"
    assert cli.main(["compare", "circle", "--controllers", "pd,sta-sosmc", "--seeds", "2", "--duration", "40",
                     "--plant", "analytic", "--executor", "serial", "--out", str(out)]) == 0
    check = json.loads((out / "plant_check.json").read_text())
    assert check["runs"] == 2 and {r["controller"] for r in check["sample"]} == {"pd", "sta-sosmc"}
    assert all(r["seed"] == 0 for r in check["sample"])
    # the same model integrated by both plants (RK4, dt 0.01 s: ~1e-8 m): the metrics agree to < 1e-6
    assert check["max_abs_relative_difference"] < 1e-6


def test_thruster_effectiveness_and_fault_reach_the_plant(monkeypatch):
    """Per-run thruster effectiveness and a partial fault (as `Disturbances` draws them per seed):
    the plant receives the commanded thrust times the effectiveness, and the faulty thruster loses
    its fraction from the fault time on."""
    from auv_mj.loop import disturbances

    init = disturbances.Disturbances.__init__

    def impaired(self, *args, **kw):
        init(self, *args, **kw)
        self.thrust_gain = np.array([[0.8, 1.0]])
        self.fault_thruster, self.fault_time, self.fault_fraction = np.array([1]), np.array([5.0]), np.array([0.5])

    monkeypatch.setattr(disturbances.Disturbances, "__init__", impaired)
    s = load_scenario("circle", ["duration=10"])
    for plant in ("analytic", "mujoco"):
        r = simulate([s], plant=plant)[0]
        cmd_p = r.log["F_u_applied"] / 2 - r.log["N_applied"] / (2 * s.vehicle_params().lever_arm)
        cmd_s = r.log["F_u_applied"] - cmd_p
        late = r.log["t"] >= 5.0
        np.testing.assert_allclose(r.log["thrust_port"], np.clip(0.8 * cmd_p, -150, 150), atol=1e-9)
        np.testing.assert_allclose(r.log["thrust_stbd"][late], np.clip(0.5 * cmd_s[late], -150, 150), atol=1e-9)
        np.testing.assert_allclose(r.log["thrust_stbd"][~late], cmd_s[~late], atol=1e-9)


def test_tuning_candidates_are_the_scenarios_the_set_options_give():
    from auv_mj.tuning.problem import TuningProblem

    problem = TuningProblem(("paper-ellipse", "circle"), "sta-sosmc", ("K", "Lambda", "surge.k_p"), seeds=2,
                            overrides=("duration=30", "disturbance.preset=paper"))
    X = np.array([[1.5, 0.7, 0.9], [3.0, 1.2, 1.1]])
    expected = [load_scenario(name, ["controller.name=sta-sosmc", "duration=30", "disturbance.preset=paper",
                                     f"controller.gains.K={float(x[0])!r}", f"controller.gains.Lambda={float(x[1])!r}",
                                     f"controller.surge.k_p={float(x[2])!r}", f"seed={seed}"])
                for x in X for name in problem.scenarios for seed in range(2)]
    assert problem.candidate_scenarios(X) == expected
