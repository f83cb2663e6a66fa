"""`auv-mj compare` and `auv-mj reproduce`: tables, figures, run folders, executors, sizes."""

import json
import subprocess
import sys

import numpy as np
import pytest

from auv_mj import cli
from auv_mj.batch import runs
from auv_mj.experiments import tables
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import simulate


def _csv(path):
    lines = path.read_text().strip().splitlines()
    keys = lines[0].split(",")
    return [dict(zip(keys, line.split(","), strict=False)) for line in lines[1:]]


def test_compare_writes_table_figures_and_runs(tmp_path):
    out = tmp_path / "cmp"
    args = ["compare", "circle", "sinusoid", "--controllers", "pd,sta-sosmc", "--seeds", "2", "--duration", "30",
            "--set", "disturbance.preset=paper", "--set", "disturbance.noise.position=0.05",
            "--executor", "serial", "--out", str(out)]
    assert cli.main(args) == 0
    rows = _csv(out / "table.csv")
    assert {(r["scenario"], r["controller"]) for r in rows} == {
        (s, c) for s in ("circle", "sinusoid") for c in ("pd", "sta-sosmc")}
    md = (out / "table.md").read_text()
    assert "| circle | sta-sosmc |" in md and "±" in md and "[" in md   # mean ± std and median [CI]
    for name in ("circle", "sinusoid"):
        for kind in ("tracks", "signals", "metrics"):
            png = out / "figures" / f"compare_{name}_{kind}.png"
            assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
            assert (out / "figures" / f"compare_{name}_{kind}.pdf").read_bytes()[:5] == b"%PDF-"
    stats = _csv(out / "stats.csv")
    assert {(r["scenario"], r["controller"]) for r in stats} == {(r["scenario"], r["controller"]) for r in rows}
    # every run has its folder; the table is the mean and std of the per-run metrics
    for r in rows:
        ise = [json.loads((out / "runs" / r["scenario"] / r["controller"] / f"seed{k}" / "metrics.json").read_text())
               ["ise"]["y_e"] for k in range(2)]
        assert float(r["ise_y"]) == pytest.approx(np.mean(ise), rel=1e-9)
        assert float(r["ise_y_std"]) == pytest.approx(np.std(ise, ddof=1), rel=1e-6, abs=1e-15)
        assert (out / "runs" / r["scenario"] / r["controller"] / "seed0" / "run.rrd").exists()


def test_run_many_gives_the_same_numbers_on_every_executor():
    scenarios = [load_scenario(n, ["duration=40", "disturbance.preset=paper", f"seed={k}", f"controller.name={c}"])
                 for n in ("circle", "paper-ellipse") for c in ("smc", "tsmc") for k in range(3)]
    serial = runs.run_many(scenarios, executor="serial")
    local = runs.run_many(scenarios, executor="local:2")
    single = [simulate([s], record=False)[0] for s in scenarios[:3]]
    for a, b in zip(serial, local, strict=False):
        assert a.scenario == b.scenario and a.metrics == b.metrics
    for a, b in zip(serial, single, strict=False):
        assert a.metrics == b.metrics


def test_summary_counts_diverged_runs():
    ok = load_scenario("paper-ellipse", ["duration=400"])
    bad = load_scenario("paper-ellipse", ["duration=400", "controller.gains.k_p=0", "controller.gains.k_d=0", "seed=1"])
    rows = tables.summarize(simulate([ok, bad], record=False))
    assert rows[0]["seeds"] == 2 and rows[0]["diverged"] == 1
    assert np.isfinite(rows[0]["ise_y"])


def _reproduce(out, *flags):
    res = subprocess.run([sys.executable, "-m", "auv_mj.cli", "reproduce", *flags, "--out", str(out)],
                         capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr
    return res


def _check_reproduce_folder(out, seeds, paper_seeds, heldout_seeds):
    from auv_mj.experiments import reproduce

    md = (out / "table.md").read_text()
    assert "Table 1" in md and "Table 2" in md and "Ranking" in md and "(b) Robustness" in md
    assert "ours / paper" in md and "7.522" in md   # the paper's published PD value beside ours
    ranking = json.loads((out / "ranking.json").read_text())
    assert len(ranking) == 18 and all(r["ours"] and r["paper"] for r in ranking)
    head = (out / "stats.csv").read_text().splitlines()[0]
    assert head == "study,scenario,controller,metric,n,median,mean,iqr,ci_low,ci_high,p95,worst,failures"
    stats = _csv(out / "stats.csv")
    robust = {r["scenario"] for r in stats if r["study"] == "robust"}
    assert robust == {f"{p}/{m}/{s}" for p in reproduce.ROBUST_PATHS for m in ("PF", "TT") for s in ("origin", "reach")}
    assert {r["scenario"] for r in stats if r["study"] == "paper"} == set(reproduce.PAPER_CASES)
    assert all(int(r["n"]) + int(r["failures"]) >= seeds for r in stats if r["study"] == "robust"
               and r["metric"] == "rmse_y")
    from auv_mj.experiments import heldout

    prov = heldout.provenance("robust")
    n_held = 4 * (len(prov["training_scenarios"]) * (len(prov["training_seeds"]) + heldout_seeds)
                  + (1 + len(heldout.SURVEY)) * heldout_seeds)
    n_runs = 4 * (len(reproduce.PAPER_CASES) * paper_seeds + 12 * seeds) + 2 * n_held   # (c) and (d)
    assert len(list((out / "runs").rglob("metrics.json"))) == n_runs
    # (c) held-out evaluation: stats rows of study heldout, the gap column, both gain sets side by side
    held = {r["scenario"] for r in stats if r["study"] == "heldout"}
    assert held == {f"{k}/{n}" for k in ("train", "seeds") for n in prov["training_scenarios"]} | {
        "random/random", *(f"survey/{n}" for n in heldout.SURVEY)}
    assert "| gap seeds | gap paths |" in md and "## (d) Shipped paper-tuned gains vs robust-tuned gains" in md
    assert {r["metric"] for r in stats if r["study"] == "heldout"} >= {"cost", "rmse_y"}
    timing = json.loads((out / "timing.json").read_text())
    assert timing["plant"] == "mujoco" and 0 < timing["physics_bound_s"] < timing["simulation_s"]
    assert {"simulation_s", "total_s", "checks_s", "stats_s", "figures_s"} <= set(timing)
    one = json.loads(next((out / "runs" / "robust").rglob("metrics.json")).read_text())
    assert set(one["draws"]) >= {"parameter_factors", "thrust_effectiveness", "current", "fault"}
    figs = {p.name for p in (out / "figures").iterdir()}
    for scen in ("paper_paper-ellipse", "robust_sinusoid_TT_reach"):
        for kind in ("tracks", "signals", "metrics"):
            assert f"{scen}_{kind}.png" in figs and f"{scen}_{kind}.pdf" in figs
    assert len(figs) == 2 * 3 * (len(reproduce.PAPER_CASES) + 12)
    checks = json.loads((out / "checks.json").read_text())
    # every study cell re-ran a seed on the analytic plant; the two plants agree (docs/model.md §1.5)
    assert checks["mujoco_vs_analytic"]["other_plant"] == "analytic"
    assert checks["mujoco_vs_analytic"]["cells"] == 4 * (len(reproduce.PAPER_CASES) + 12) + 2 * 4 * 9
    assert checks["mujoco_vs_analytic"]["max_abs"] < 1e-4 and checks["mujoco_vs_analytic"]["status_mismatches"] == 0
    assert "Cross-plant check:" in md
    assert checks["step_dt_vs_0.01"]["max_abs"] < 1e-3            # dt = 0.05 s against 0.01 s
    return stats


def test_reproduce_smoke_writes_the_two_part_study(tmp_path):
    """The hidden --smoke size (3 seeds, 30 s) of `reproduce`; the full --quick one is marked slow."""
    _reproduce(tmp_path / "rs", "--smoke")
    _check_reproduce_folder(tmp_path / "rs", seeds=3, paper_seeds=2, heldout_seeds=2)


@pytest.mark.slow
def test_reproduce_quick_writes_the_two_part_study(tmp_path):
    _reproduce(tmp_path / "rq", "--quick")
    stats = _check_reproduce_folder(tmp_path / "rq", seeds=10, paper_seeds=8, heldout_seeds=20)
    # under `robust` the metrics spread across seeds (the paper set alone varied them by 1e-6)
    for r in stats:
        if r["study"] == "robust" and r["metric"] == "rmse_y" and int(r["n"]) > 2:
            assert float(r["iqr"]) > 1e-3 * float(r["median"])


@pytest.mark.parametrize("args, fragment", [
    (["compare", "circle", "--controllers", "pd,lqr"], "unknown controller 'lqr'"),
    (["compare", "circle", "--seeds", "0"], "--seeds must be in [1, 10000]"),
    (["compare", "nowhere"], "unknown scenario 'nowhere'"),
    (["compare", "circle", "--executor", "gpu"], "executor"),
    (["reproduce", "--seeds", "0"], "--seeds must be in [1, 100000]"),
])
def test_bad_study_input_exits_2(tmp_path, args, fragment):
    res = subprocess.run([sys.executable, "-m", "auv_mj.cli", *args, "--out", str(tmp_path / "o")],
                         capture_output=True, text=True)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], res.stderr
