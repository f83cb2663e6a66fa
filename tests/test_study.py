"""`auv-mj compare` and `auv-mj reproduce`: tables, figures, run folders, executors, sizes."""

import json
import subprocess
import sys
from dataclasses import replace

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
    # the bound from the probes between the jobs; the checks ran beside the statistics
    from auv_mj.experiments import throughput

    assert timing["bare_probes"] == throughput.PROBES
    lo, hi = timing["bare_probe_range_steps_per_s"]
    assert 0 < lo <= timing["bare_batch_steps_per_s"] <= hi
    assert max(timing["checks_s"], timing["stats_s"]) <= timing["checks_and_stats_s"] <= (
        timing["checks_s"] + timing["stats_s"] + 5.0)
    assert 0 < timing["outside_simulation_share"] < 1 and 0 < timing["simulation_main_cpu_s"]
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


def _same(a, b, path="") -> None:
    """a == b exactly, through dicts, sequences and arrays (NaN equals NaN)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), path
        for k in a:
            _same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), path
        for j, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{path}[{j}]")
    elif isinstance(a, np.ndarray):
        assert np.array_equal(a, b, equal_nan=True), path
    elif isinstance(a, float):
        assert a == b or (np.isnan(a) and np.isnan(b)), (path, a, b)
    else:
        assert a == b, (path, a, b)


def test_streamed_compare_equals_the_in_memory_study(tmp_path, monkeypatch):
    """`run_compare` keeps a few columns per cell instead of its results (here in chunks of 3 runs);
    its table rows, statistics, figure data and plant check equal those computed from the results
    kept in memory, exactly, whatever order the runs arrive in."""
    from auv_mj.experiments import compare, figures, statistics
    from auv_mj.experiments.plant_check import plant_check
    from auv_mj.experiments.run_columns import RunColumns
    from auv_mj.io import atomic_files

    seeds = 5
    bases = [load_scenario(n, ["duration=20", "disturbance.preset=robust", f"controller.name={c}", "seed=0"])
             for n in ("circle", "sinusoid") for c in ("pd", "smc")]
    grid = compare.SeedGrid(bases, seeds)
    assert [s.seed for s in grid] == list(range(seeds)) * len(bases) and len(grid) == 20
    record = [i % seeds == 0 for i in range(len(grid))]            # --record first
    got: dict = {}
    monkeypatch.setattr(compare.statistics, "write_stats", lambda s, c, out: got.update(stats=s, comparisons=c))
    monkeypatch.setattr(compare.tables, "write_table", lambda rows, out, markdown: got.update(rows=rows))
    monkeypatch.setattr(compare.figures, "write_study_figures", lambda out, parts, pool, stats: got.update(fig=parts))
    out = tmp_path / "s"
    out.mkdir()
    res = compare.run_compare(grid, out, plant="analytic", seeds=seeds, record=record, executor="serial", chunk=3)
    assert res["runs"] == 20 and len(list((out / "runs").rglob("metrics.json"))) == 20

    results = runs.run_many(list(grid), plant="analytic", executor="serial", record=record)   # in memory
    samples = [statistics.Sample("compare", r.scenario.name, r.scenario.controller.name, r.scenario.seed, r.metrics,
                                 r.status != "ok" or r.metrics["saturation_fraction"] > statistics.SATURATION_FAILURE)
               for r in results]
    stats, comparisons, rankings = statistics.summarize(samples)
    _same(got["stats"], stats)
    _same(got["comparisons"], comparisons)
    rows = tables.summarize(results)
    _same(got["rows"], rows)
    md = tables.format_markdown(rows, f"auv-mj compare (analytic, {seeds} seed(s), mean ± std)")
    md += "\n### Median [95 % CI] over seeds, paired tests\n\n" + statistics.stats_markdown(
        stats, rankings, "compare", compare.STATS_METRICS)
    assert res["markdown"] == md
    pairs = [(s.name, s) for s in grid]
    ref_jobs = figures.figure_jobs([("compare", pairs, results)], stats)
    _same(figures.figure_jobs(got["fig"], stats), ref_jobs)
    check = json.loads((out / "plant_check.json").read_text())
    assert check == json.loads(json.dumps(atomic_files.to_jsonable(plant_check(results, "serial"))))

    # the same reductions fed in a shuffled order (a pool returns jobs as they finish)
    order = np.random.default_rng(0).permutation(len(results))
    cols, fig, firsts = RunColumns(grid), figures.FigureInput("compare"), compare._Firsts()
    for i in order.tolist():
        cols.add(i, results[i])
        fig.add(results[i].scenario.name, results[i].scenario, results[i], i)
        firsts.add(i, results[i])
    assert cols.complete()
    _same(statistics.summarize_groups(cols.groups("compare")), (stats, comparisons, rankings))
    _same(tables.summarize_columns(cols), rows)
    _same(figures.figure_jobs([fig], stats), ref_jobs)
    assert [(r.scenario, r.log) for r in firsts.sample()] == [(results[i].scenario, None) for i in range(0, 20, seeds)]
    assert [r is results[i] for r, i in zip(firsts.logged_runs(), range(0, 20, seeds), strict=True)] == [True] * 4


def test_the_bands_keep_the_lowest_logged_seeds(monkeypatch):
    """With more logged seeds than `figures.BAND_SEEDS`, the bands are those of the lowest seeds
    (whatever order they come in) and the figure says how many of how many logged."""
    from auv_mj.experiments import figures

    base = load_scenario("circle", ["duration=15", "disturbance.preset=robust", "controller.name=pd"])
    cell = [replace(base, seed=k) for k in range(5)]
    results = runs.run_many(cell, plant="analytic", executor="serial", record=True)
    monkeypatch.setattr(figures, "BAND_SEEDS", 2)
    fig = figures.FigureInput("t")
    for i in (3, 0, 4, 2, 1):
        fig.add("circle", cell[i], results[i], i)
    (job,) = fig.jobs()
    monkeypatch.setattr(figures, "BAND_SEEDS", 100)
    two = [r if r.scenario.seed < 2 else replace(r, log=None) for r in results]   # only seeds 0 and 1 logged
    (ref,) = figures._jobs("t", [("circle", s) for s in cell], two)
    assert job["nseeds"] == 2 and job["logged"] == 5 and ref["logged"] == 2
    _same({k: v for k, v in job.items() if k != "logged"}, {k: v for k, v in ref.items() if k != "logged"})
