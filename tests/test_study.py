"""`auv-mj compare` and `auv-mj reproduce`: tables, figures, run folders, executors, sizes."""

import json
import subprocess
import sys

import numpy as np
import pytest

from auv_mj import cli
from auv_mj.experiments import study
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import simulate


def _csv(path):
    lines = path.read_text().strip().splitlines()
    keys = lines[0].split(",")
    return [dict(zip(keys, line.split(","))) for line in lines[1:]]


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
    assert "| circle | sta-sosmc |" in md and "±" in md
    for name in ("circle", "sinusoid"):
        for kind in ("paths", "errors", "heading_thrust"):
            png = out / "figures" / f"{name}_{kind}.png"
            assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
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
    serial = study.run_many(scenarios, executor="serial")
    local = study.run_many(scenarios, executor="local:2")
    single = [simulate([s], record=False)[0] for s in scenarios[:3]]
    for a, b in zip(serial, local):
        assert a.scenario == b.scenario and a.metrics == b.metrics
    for a, b in zip(serial, single):
        assert a.metrics == b.metrics


def test_summary_counts_diverged_runs():
    ok = load_scenario("paper-ellipse", ["duration=400"])
    bad = load_scenario("paper-ellipse", ["duration=400", "controller.gains.k_p=0", "controller.gains.k_d=0", "seed=1"])
    rows = study.summarize(simulate([ok, bad], record=False))
    assert rows[0]["seeds"] == 2 and rows[0]["diverged"] == 1
    assert np.isfinite(rows[0]["ise_y"])


def test_reproduce_quick_is_fast_small_and_complete(tmp_path):
    out = tmp_path / "rq"
    res = subprocess.run([sys.executable, "-m", "auv_mj.cli", "reproduce", "--quick", "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    md = (out / "table.md").read_text()
    assert "Table 1" in md and "Table 2" in md and "Ranking" in md
    assert "ours / paper" in md and "7.522" in md   # the paper's published PD value beside ours
    ranking = json.loads((out / "ranking.json").read_text())
    assert len(ranking) == 18 and all(r["ours"] and r["paper"] for r in ranking)
    rows = _csv(out / "table.csv")
    assert len(rows) == 12 and all(r["diverged"] == "0" for r in rows)
    runs = list((out / "runs").rglob("metrics.json"))
    assert len(runs) == 3 * 4 * 2
    assert len(list((out / "runs").rglob("run.rrd"))) == 3 * 4   # representative runs only
    size = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
    assert size < 40e6, size   # the full study scales this to well under 300 MB
    assert len(list((out / "figures").glob("*.png"))) == 9


@pytest.mark.parametrize("args, fragment", [
    (["compare", "circle", "--controllers", "pd,lqr"], "unknown controller 'lqr'"),
    (["compare", "circle", "--seeds", "0"], "--seeds must be in [1, 10000]"),
    (["compare", "nowhere"], "unknown scenario 'nowhere'"),
    (["compare", "circle", "--executor", "gpu"], "executor"),
    (["reproduce", "--seeds", "0"], "--seeds must be >= 1"),
])
def test_bad_study_input_exits_2(tmp_path, args, fragment):
    res = subprocess.run([sys.executable, "-m", "auv_mj.cli", *args, "--out", str(tmp_path / "o")],
                         capture_output=True, text=True)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], res.stderr
