"""``auv-mj compare``'s study: scenarios x controllers x seeds run into one folder per run, then the
mean ± std table, the statistics with confidence intervals and paired tests, the figures, the
combined recording, and (on the analytic plant) a MuJoCo re-run of a sample (`plant_check`).

The command line (`auv_mj.cli`) builds and validates the scenarios and prints the outcome.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from auv_mj.batch import runs
from auv_mj.batch.executors import running
from auv_mj.experiments import figures, statistics, tables
from auv_mj.experiments.plant_check import plant_check
from auv_mj.io import artifacts, atomic_files
from auv_mj.loop.scenario import Scenario

__all__ = ["run_compare", "STATS_METRICS"]

#: metrics of the median/CI table in table.md (all are in stats.csv)
STATS_METRICS = ("rmse_y", "rmse_x", "rmse_y_after", "reaching_time", "control_tv")


def run_compare(scenarios: Sequence[Scenario], out: Path, *, plant: str, seeds: int, record: Sequence[bool],
                executor: str = "local", resume: bool = False) -> dict:
    """Run `scenarios` into ``out/runs/<scenario>/<controller>/seed<k>`` and write the study's files
    into `out`; one worker pool serves the runs, the figures and the plant check.

    Returns ``markdown`` (table.md), ``plant_check`` (None unless `plant` is analytic), ``reused``
    (runs read back on `resume`), ``results`` and ``combined`` (whether combined.rrd was written)."""
    with running(executor) as pool:   # one worker pool for the command
        folders = [out / "runs" / s.name / s.controller.name / f"seed{s.seed}" for s in scenarios]
        results, reused = runs.run_into_folders(scenarios, folders, plant=plant, record=record,
                                                 executor=pool, desc="compare", resume=resume)
        rows = tables.summarize(results)
        samples = [statistics.Sample("compare", r.scenario.name, r.scenario.controller.name, r.scenario.seed,
                                     r.metrics, r.status != "ok"
                                     or r.metrics["saturation_fraction"] > statistics.SATURATION_FAILURE)
                   for r in results]
        stats, comparisons, rankings = statistics.summarize(samples)
        statistics.write_stats(stats, comparisons, out)
        md = tables.format_markdown(rows, f"auv-mj compare ({plant}, {seeds} seed(s), mean ± std)")
        md += "\n### Median [95 % CI] over seeds, paired tests\n\n" + statistics.stats_markdown(
            stats, rankings, "compare", STATS_METRICS)
        tables.write_table(rows, out, markdown=md)
        figures.write_study_figures(out, [("compare", [(r.scenario.name, r.scenario) for r in results], results)],
                                    pool, stats=stats)
        combined = artifacts.write_combined(results, out)
        check = None
        if plant == "analytic":   # the fast path: re-run a sample on MuJoCo and report the difference
            check = plant_check(results, pool)
            atomic_files.write_json(out / "plant_check.json", check)
    return {"markdown": md, "plant_check": check, "reused": reused, "results": results, "combined": combined}
