"""Equal-budget robust tuning (docs/model.md §4.4): the expected-cost objective, the saturation
constraint, reproducibility, and the same budget for every controller."""

from __future__ import annotations

import tomllib
from types import SimpleNamespace

import numpy as np
import pytest

from auv_mj import cli
from auv_mj.data import tuned
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import simulate
from auv_mj.tuning.problem import CostWeights, TuningProblem, penalty, run_cost
from auv_mj.tuning.session import tune

OVER = ("disturbance.preset=robust", "duration=20", "dt=0.05")


def _problem(controller="sta-sosmc", **kw):
    return TuningProblem(("circle", "sinusoid"), controller, seeds=2, plant="analytic", overrides=OVER,
                         max_saturation=0.05, **kw)


def test_the_expected_cost_is_the_mean_of_the_per_run_costs_it_is_built_from():
    problem = _problem()
    x = np.array([2.0, 0.5])
    J = problem.evaluate(x[None, :], "serial")[0]
    singles = []
    for name in ("circle", "sinusoid"):
        for seed in range(2):   # each run on its own, loaded as a user would with --set
            s = load_scenario(name, ["controller.name=sta-sosmc", *OVER, f"seed={seed}", "controller.gains.K=2.0",
                                     "controller.gains.Lambda=0.5"])
            singles.append(run_cost(simulate([s], plant="analytic", record=False)[0], CostWeights(), 0.05))
    assert len(set(singles)) == 4                        # the seeds and scenarios do differ under robust
    assert J == pytest.approx(np.mean(singles), rel=1e-12)


def test_saturation_constraint_penalises_above_the_limit_below_divergence():
    s = load_scenario("circle", ["duration=20", "dt=0.05"])
    w = CostWeights()
    ok = {"saturation_fraction": 0.04, "sigma_ise": 0.0, "ise": {"x_e": 1.0, "y_e": 2.0}, "control_rate_ise": 5.0}

    def cost(sat, status="ok", lim=0.05):
        return run_cost(SimpleNamespace(metrics={**ok, "saturation_fraction": sat}, status=status, scenario=s,
                                        diverged_at=10.0), w, lim)

    feasible = cost(0.04)
    assert feasible == pytest.approx(10 * 3.0 + 1e-4 * 5.0)
    assert feasible < cost(0.06) < cost(0.5) < cost(0.99) <= penalty(s, w, None) < cost(0.0, "diverged")
    assert cost(0.06) > 0.5 * penalty(s, w, None) > 1e3 * feasible
    assert cost(0.5, lim=0.95) == feasible                # the default limit only penalises saturated throughout


def test_tuning_with_the_same_seed_and_budget_is_reproducible_and_budgets_are_equal(tmp_path):
    runs = {}
    for ctrl in ("pd", "smc", "tsmc", "sta-sosmc"):
        problem = _problem(ctrl)
        counted = []
        evaluate = problem.evaluate

        def counting(X, executor="local", evaluate=evaluate, counted=counted):
            counted.append(len(np.atleast_2d(X)))
            return evaluate(X, executor)

        object.__setattr__(problem, "evaluate", counting)
        summary = tune(problem, tmp_path / ctrl, "ssa", population=3, iterations=2, seed=5, executor="serial")
        runs[ctrl] = (summary["nfev"], sum(counted))
        if ctrl == "sta-sosmc":
            again = tune(_problem(ctrl), tmp_path / "again", "ssa", population=3, iterations=2, seed=5,
                         executor="serial")
            assert np.array_equal(again["best_x"], summary["best_x"]) and again["best_cost"] == summary["best_cost"]
    assert set(runs.values()) == {(6, 6)}, runs


def test_tune_cli_robust_flags_and_the_shipped_robust_gains_file(tmp_path, capsys):
    out = tmp_path / "t"
    assert cli.main(["tune", "circle", "--controller", "pd", "--preset", "robust", "--seeds", "2",
                     "--max-saturation", "0.05", "--population", "2", "--iterations", "1", "--plant", "analytic",
                     "--executor", "serial", "--set", "duration=10", "--set", "dt=0.05", "--out", str(out)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("auv-mj tune: plant analytic, disturbance preset robust, gains pd tuned over k_p, k_d")
    assert "saturation constraint 5 %" in first
    best = tomllib.loads((out / "best.toml").read_text())
    assert "disturbance.preset=robust" in best["tuning"]["command"] or "--preset robust" in best["tuning"]["command"]
    # the shipped robust gains load for every controller and carry their provenance
    gains = tuned.load_gains("robust")
    assert set(gains) == {"pd", "smc", "tsmc", "sta-sosmc"}
    prov = tomllib.loads(tuned.ROBUST_GAINS_FILE.read_text())["provenance"]
    assert prov["training_seeds"] and prov["training_scenarios"] and prov["version"]
    assert len({prov[c]["evaluations"] for c in gains}) == 1     # the same budget for every controller
    for c in gains:
        assert np.isfinite(prov[c]["best_cost"]) and prov[c]["command"].startswith("auv-mj tune ")


def test_compare_says_plant_preset_and_gains_first_and_warns_about_seeds_that_draw_nothing(tmp_path, capsys):
    argv = ["compare", "circle", "--controllers", "pd,sta-sosmc", "--seeds", "2", "--duration", "5", "--plant",
            "analytic", "--record", "none", "--executor", "serial", "--gains", "robust"]
    assert cli.main([*argv, "--out", str(tmp_path / "a")]) == 0
    cap = capsys.readouterr()
    first = cap.out.splitlines()[0]
    assert first.startswith("auv-mj compare: plant analytic, disturbance preset none, gains robust-tuned "
                            "(robust_gains.toml)"), first
    assert "--seeds 2: preset none draws nothing from the seed" in cap.err
    assert "untestable (n = 2)" in (tmp_path / "a" / "comparisons.csv").read_text()
    assert cli.main([*argv, "--set", "disturbance.preset=robust", "--out", str(tmp_path / "b")]) == 0
    cap = capsys.readouterr()
    assert "disturbance preset robust" in cap.out.splitlines()[0] and "draws nothing" not in cap.err
