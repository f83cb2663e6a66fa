"""Correctness of the study's fast paths (issue 16); their speed is measured by `auv-mj bench`.

- the seeds of a cell simulated as one batch give each run's numbers alone (1e-12);
- streamed results (`study.run_stream`) give the statistics of the in-memory ones, exactly;
- the vectorised bootstrap and small-n Wilcoxon equal SciPy's computations exactly;
- metrics.json and run keys made from a cell's cached configuration text equal plain dumps, byte for byte;
- `auv-mj bench` from the repository root after a non-editable install (slow).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from auv_mj.batch import runs as study
from auv_mj.experiments import statistics as stx
from auv_mj.io import artifacts, atomic_files, manifests
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import simulate

ROOT = Path(__file__).resolve().parent.parent


def _cell(n: int, duration: float = 20.0, ctrl: str = "sta-sosmc"):
    base = load_scenario("sinusoid", [f"duration={duration}", "dt=0.05", "disturbance.preset=robust",
                                      f"controller.name={ctrl}", "start.cross_track=10.0"])
    return [replace(base, seed=k) for k in range(n)]


def _leaves(d, prefix=""):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _leaves(v, f"{prefix}.{k}")
    elif isinstance(d, (int, float)) and not isinstance(d, bool):
        yield prefix, float(d)


def _close(a: dict, b: dict, tol: float) -> None:
    la, lb = dict(_leaves(a)), dict(_leaves(b))
    assert la.keys() == lb.keys()
    for k in la:
        x, y = la[k], lb[k]
        if math.isinf(x) or math.isinf(y) or math.isnan(x):
            assert x == y or (math.isnan(x) and math.isnan(y)), k
        else:
            assert abs(x - y) <= tol * max(1.0, abs(y)), (k, x, y)


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
def test_batched_cell_equals_single_runs(plant):
    cell = _cell(4)
    batch = simulate(cell, plant=plant, record=False, nthread=1)
    for s, r in zip(cell, batch, strict=True):
        alone = simulate([s], plant=plant, record=False)[0]
        assert r.status == alone.status
        _close(r.metrics, alone.metrics, 1e-12)


def test_streamed_statistics_equal_in_memory():
    cells = _cell(6) + _cell(6, ctrl="pd")
    results = study.run_many(cells, plant="analytic", executor="serial")
    kept: dict[int, object] = {}
    n = study.run_stream(iter(cells), plant="analytic", executor="serial", chunk=5,
                         on_result=lambda i, r: kept.__setitem__(i, r))
    assert n == len(cells) and sorted(kept) == list(range(len(cells)))

    def samples(rs):
        return [stx.Sample("t", r.scenario.name, r.scenario.controller.name, r.scenario.seed, r.metrics,
                           r.status != "ok") for r in rs]
    a = stx.summarize(samples(results))
    b = stx.summarize(samples(kept[i] for i in range(len(cells))))
    assert json.dumps(atomic_files.to_jsonable(a[:2]), allow_nan=True) == json.dumps(atomic_files.to_jsonable(b[:2]),
                                                                                 allow_nan=True)
    assert a[2] == b[2]


def test_vectorised_bootstrap_and_wilcoxon_equal_scipy():
    from scipy.stats import bootstrap, wilcoxon

    g = np.random.default_rng(7)
    for trial in range(60):
        n = int(g.integers(2, 90))
        x = g.lognormal(size=n)
        if trial % 3 == 0:
            x = np.round(x, 1)   # ties
        seed = int(g.integers(2**31))
        ref = bootstrap((x,), np.median, confidence_level=0.95, n_resamples=stx.BOOTSTRAP_RESAMPLES,
                        method="percentile", vectorized=True, rng=np.random.default_rng(seed)).confidence_interval
        assert stx.bootstrap_median_ci(x, np.random.default_rng(seed)) == (float(ref.low), float(ref.high))
    checked = 0
    for _ in range(200):
        n = int(g.integers(2, 14))
        a, b = np.round(g.normal(size=n), 1), np.round(g.normal(size=n), 1)
        b[: n // 3] = a[: n // 3]          # zero differences
        d = a - b
        if np.all(d == 0):
            continue
        assert stx.wilcoxon_p(a, b) == float(wilcoxon(d).pvalue)
        checked += 1
    assert checked > 150


def test_cached_config_text_equals_plain_dumps():
    cell = _cell(3) + [load_scenario("bulb-turn", ["duration=5"])]
    r = simulate(cell[:1], plant="analytic", record=False)[0]
    for s in cell:
        res = replace(r, scenario=s)
        plain = json.dumps(atomic_files.to_jsonable(res.metrics_document()), indent=2, allow_nan=True) + "\n"
        assert artifacts.metrics_text(res) == plain
        key = manifests.content_key({"config": s.to_dict(), "plant": "mujoco", "record": False, "decimate": 4,
                                   "auv_mj": manifests.versions()["auv-mj"]})
        assert artifacts.run_key(s, "mujoco", False, 4) == key


@pytest.mark.slow
def test_bench_from_repo_root_after_non_editable_install(tmp_path):
    """`pip install .` (here into a target folder), then `auv-mj bench` from the repository root:
    its subprocesses must import the installed package, not the source tree beside them."""
    target = tmp_path / "site"
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation", "-q",
                          "--target", str(target), str(ROOT)], capture_output=True, text=True)
    assert pip.returncode == 0, pip.stderr[-2000:]
    env = dict(os.environ, PYTHONPATH=str(target))
    code = "import sys; from auv_mj.cli import main; sys.exit(main(sys.argv[1:]))"
    # sys.path[0] is the target (as for the installed console script), the working directory the repo root
    res = subprocess.run([sys.executable, "-P", "-c", code, "bench", "--quick", "--only", "memory", "--json"],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-2000:]
    mem = json.loads(res.stdout)["memory"]
    assert set(mem["peak_rss_mb_by_seeds"]) == {"100", "1000"}
