"""The analytic fast path's check: re-run a sample of a study's runs on the MuJoCo plant.

Studies, comparisons and tuning accept ``--plant analytic``: the independent analytic 3-DOF model
(`auv_mj.physics.dynamics`) in the compiled loop, several times faster than MuJoCo. Both plants
integrate the same equations (docs/model.md §1.1 and §7; RK4 at dt 0.01 s keeps both within ~1e-7 m
of the exact solution), so the results should agree to a small fraction of a per cent; this
module measures that on a sample of the runs (by default seed 0 of every scenario and controller)
and reports the metric differences.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from auv_mj.batch.executors import Pool
from auv_mj.batch.runs import run_many
from auv_mj.loop.simulation import RunResult

__all__ = ["plant_check", "format_check", "METRICS"]

#: the metrics compared (paths into the metrics dict)
METRICS = (("ise", "y_e"), ("ise", "x_e"), ("rmse", "y_e"), ("control_tv",), ("saturation_fraction",))


def _get(m: Any, path: tuple[str, ...]) -> float:
    for k in path:
        m = m[k]
    return float(m)


def plant_check(results: Sequence[RunResult], executor: str | Pool = "local", max_runs: int = 64) -> dict:
    """Re-run on MuJoCo the seed-0 run (the first seed present) of each scenario x controller of the
    analytic `results`, at most `max_runs` of them; returns per-run and worst relative differences."""
    first: dict[tuple[str, str], RunResult] = {}
    for r in results:
        key = (r.scenario.name, r.scenario.controller.name)
        if key not in first or r.scenario.seed < first[key].scenario.seed:
            first[key] = r
    sample = list(first.values())[:max_runs]
    again = run_many([r.scenario for r in sample], plant="mujoco", record=False, executor=executor)
    rows, worst = [], 0.0
    for a, m in zip(sample, again, strict=False):
        row = {"scenario": a.scenario.name, "controller": a.scenario.controller.name, "seed": a.scenario.seed,
               "status": {"analytic": a.status, "mujoco": m.status}}
        if a.status == m.status == "ok":
            for path in METRICS:
                x, y = _get(a.metrics, path), _get(m.metrics, path)
                rel = (y - x) / abs(x) if x else (0.0 if y == x else math.inf)
                row[".".join(path)] = {"analytic": x, "mujoco": y, "relative_difference": rel}
                worst = max(worst, abs(rel))
        elif a.status != m.status:
            worst = math.inf
        rows.append(row)
    return {"plant": "mujoco", "runs": len(rows), "max_abs_relative_difference": worst, "sample": rows}


def format_check(check: dict) -> str:
    return (f"MuJoCo check of {check['runs']} run(s) (seed 0 of each scenario x controller): largest relative "
            f"metric difference {100 * check['max_abs_relative_difference']:.3g} %")
