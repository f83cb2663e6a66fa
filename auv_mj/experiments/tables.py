"""Comparison tables over many runs: mean and standard deviation over seeds.

`summarize` turns the results into rows (scenario x controller, mean and standard deviation over
seeds) and `write_table` writes ``table.md`` and ``table.csv``; the runs themselves come from
`auv_mj.batch.runs`, the statistics with confidence intervals and paired tests are
`auv_mj.experiments.statistics`.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from auv_mj.io import atomic_files
from auv_mj.loop.simulation import RunResult

__all__ = ["summarize", "write_table", "METRIC_COLUMNS", "format_markdown"]

#: table columns: (column name, metrics key, error) -- mean and std over seeds of each
METRIC_COLUMNS = (("ise_x", "ise", "x_e"), ("ise_y", "ise", "y_e"), ("iae_x", "iae", "x_e"),
                  ("iae_y", "iae", "y_e"), ("rmse_x", "rmse", "x_e"), ("rmse_y", "rmse", "y_e"))


def summarize(results: Sequence[RunResult]) -> list[dict]:
    """One row per (scenario, controller): mean and std over seeds of every metric column.

    Diverged runs are counted; the statistics use the runs that finished (all diverged -> inf).
    """
    groups: dict[tuple[str, str], list[RunResult]] = defaultdict(list)
    for r in results:
        groups[r.scenario.name, r.scenario.controller.name].append(r)
    rows = []
    for (scenario, controller), runs in groups.items():
        ok = [r for r in runs if r.status == "ok"]
        row = {"scenario": scenario, "controller": controller, "seeds": len(runs), "diverged": len(runs) - len(ok)}
        for col, key, err in METRIC_COLUMNS:
            vals = np.array([r.metrics[key][err] for r in ok])
            row[col] = float(vals.mean()) if vals.size else math.inf
            row[col + "_std"] = float(vals.std(ddof=1)) if vals.size > 1 else 0.0
        for col, err in (("rmse_x_after", "x_e"), ("rmse_y_after", "y_e")):
            vals = np.array([r.metrics["after_transient"]["rmse"][err] for r in ok])
            row[col] = float(vals.mean()) if vals.size else math.inf
            row[col + "_std"] = float(vals.std(ddof=1)) if vals.size > 1 else 0.0
        row["transient_s"] = runs[0].scenario.metrics.transient
        for col, key in (("control_tv", "control_tv"), ("saturation", "saturation_fraction")):
            vals = np.array([r.metrics[key] for r in ok])
            row[col] = float(vals.mean()) if vals.size else math.inf
            row[col + "_std"] = float(vals.std(ddof=1)) if vals.size > 1 else 0.0
        rows.append(row)
    return rows


def _pm(mean: float, std: float) -> str:
    if not math.isfinite(mean):
        return "diverged"
    return f"{mean:.4g} ± {std:.2g}"


def format_markdown(rows: Sequence[dict], title: str = "") -> str:
    tr = rows[0]["transient_s"] if rows else 0.0
    head = ["scenario", "controller", "ISE x_e [m²s]", "ISE y_e [m²s]", "IAE x_e [m s]", "IAE y_e [m s]",
            "RMSE x_e [m]", "RMSE y_e [m]", f"RMSE y_e, t ≥ {tr:g} s [m]", "control TV [N m]", "saturation",
            "seeds", "diverged"]
    lines = [f"### {title}", ""] if title else []
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["scenario"], r["controller"]] + [_pm(r[c], r[c + "_std"]) for c, _, _ in METRIC_COLUMNS]
        cells += [_pm(r["rmse_y_after"], r["rmse_y_after_std"]), _pm(r["control_tv"], r["control_tv_std"]),
                  f"{100 * r['saturation']:.2g} %",
                  str(r["seeds"]), str(r["diverged"])]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_table(rows: Sequence[dict], out: Path, title: str = "", markdown: str | None = None) -> None:
    """``table.md`` (mean ± std, or the given `markdown`) and ``table.csv`` (one column per statistic)."""
    out = Path(out)
    md = format_markdown(rows, title) if markdown is None else markdown
    atomic_files.atomic_write_bytes(out / "table.md", md.encode())
    keys = list(rows[0]) if rows else []
    lines = [",".join(keys)] + [",".join(_csv_cell(r[k]) for k in keys) for r in rows]
    atomic_files.atomic_write_bytes(out / "table.csv", ("\n".join(lines) + "\n").encode())


def _csv_cell(v) -> str:
    return f"{v:.10g}" if isinstance(v, float) else str(v)
