"""The paper's study in one command (``auv-mj reproduce``): Tables 1 and 2, ranking, figures.

Table 1: ``paper-ellipse`` ("circular") and ``sinusoid`` ("nonlinear") and Table 2: ``bulb-turn``,
each for PD, SMC, TSMC and STA-SOSMC, under the paper's disturbance set (true plant +20 %, bias
forces 0.1 m_ii, delta_d sin(0.01 t); `auv_mj.loop.disturbances`), over several seeds. All controllers
use the same guidance, surge loop and allocation, and the gains in ``auv_mj/data/tuned_gains.toml``
(every controller tuned by the same procedure with the same budget).

The published values stand beside ours, but only the *ranking* can be compared: the paper's
tables are internally inconsistent (RMSE^2 T = ISE fails for every entry) and leave the horizon,
the sampling and the error definitions unstated (docs/model.md §5.2).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from auv_mj.io import outputs
from auv_mj.experiments import study
from auv_mj.io import artifacts
from auv_mj.experiments import tuned
from auv_mj.config import read_toml
from auv_mj.loop.scenario import load_scenario

__all__ = ["StudyConfig", "FULL", "QUICK", "run_study", "PAPER_TABLES_FILE", "load_paper_tables"]

PAPER_TABLES_FILE = Path(__file__).parent.parent / "data" / "paper_tables.toml"
CONTROLLERS = ("pd", "smc", "tsmc", "sta-sosmc")
TABLES = {"table1": ("paper-ellipse", "sinusoid"), "table2": ("bulb-turn",)}
TRANSIENT = 60.0  # [s] start of the "after the transient" RMSE column (the paper's metrics use the whole run)


@dataclass(frozen=True)
class StudyConfig:
    """How much of the study to run."""

    seeds: int = 10
    duration: float | None = None     # None: each scenario's own (630 s, 630 s, 330 s)
    record: str = "first"             # logs/recordings: "first" seed of each pair, "all", "none"
    decimate: int = 1                 # keep every k-th control update in trajectory.csv and run.rrd


FULL = StudyConfig()
QUICK = StudyConfig(seeds=2, duration=150.0)


def load_paper_tables() -> dict:
    return read_toml(PAPER_TABLES_FILE)


def _scenarios(cfg: StudyConfig, plant: str, gains: dict, extra: list[str]):
    runs = []
    for table, names in TABLES.items():
        for name in names:
            for ctrl in CONTROLLERS:
                for seed in range(cfg.seeds):
                    overrides = [f"controller.name={ctrl}", *tuned.gain_overrides(ctrl, gains),
                                 "disturbance.preset=paper", f"seed={seed}",
                                 f"metrics.transient={TRANSIENT if cfg.duration is None else cfg.duration / 4}",
                                 *extra]
                    if cfg.duration is not None:
                        overrides.append(f"duration={cfg.duration}")
                    runs.append((table, load_scenario(name, overrides)))
    return runs


def _ranking(values: dict[str, float]) -> list[str]:
    return sorted(values, key=lambda c: values[c])


def ranking_report(rows: list[dict], paper: dict) -> tuple[str, list[dict]]:
    """Markdown comparing our table with the paper's, and the per-column ranking agreement."""
    from scipy.stats import kendalltau

    columns = paper["columns"]
    lines, agreement = [], []
    for table, names in TABLES.items():
        lines += [f"### {paper[table]['title']} -- ours vs. paper", ""]
        head = ["scenario", "controller"] + [f"{c} ours / paper" for c in columns]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for name in names:
            published = paper[table][name]
            ours = {r["controller"]: r for r in rows if r["scenario"] == name}
            for ctrl in CONTROLLERS:
                if ctrl not in ours:
                    continue
                cells = [f"{ours[ctrl][c]:.4g} / {published[ctrl][j]:.4g}" for j, c in enumerate(columns)]
                lines.append(f"| {name} ({published['paper_name']}) | {ctrl} | " + " | ".join(cells) + " |")
            for j, c in enumerate(columns):
                mine = {k: ours[k][c] for k in CONTROLLERS if k in ours}
                theirs = {k: published[k][j] for k in mine}
                a, b = _ranking(mine), _ranking(theirs)
                tau = kendalltau([a.index(k) for k in mine], [b.index(k) for k in mine]).statistic
                agreement.append({"table": table, "scenario": name, "column": c, "ours": a, "paper": b,
                                  "same_order": a == b, "same_best": a[0] == b[0], "kendall_tau": float(tau)})
        lines.append("")
    lines += ["### Ranking (best first) per column", "",
              "| scenario | column | ours | paper | same order | same best | Kendall tau |",
              "|---|---|---|---|---|---|---|"]
    for a in agreement:
        lines.append(f"| {a['scenario']} | {a['column']} | {' < '.join(a['ours'])} | {' < '.join(a['paper'])} | "
                     f"{'yes' if a['same_order'] else 'no'} | {'yes' if a['same_best'] else 'no'} | "
                     f"{a['kendall_tau']:.2f} |")
    n_same = sum(a["same_order"] for a in agreement)
    n_best = sum(a["same_best"] for a in agreement)
    lines += ["", f"Same order in {n_same} of {len(agreement)} columns; same best controller in {n_best} of "
              f"{len(agreement)}. The paper's tables are internally inconsistent (docs/model.md §5.2), "
              "so the ranking is the only comparable quantity.", ""]
    return "\n".join(lines), agreement


def run_study(out: Path, cfg: StudyConfig = FULL, plant: str = "mujoco", executor="local",
              gains_file: str | None = None, extra: list[str] | None = None, resume: bool = False) -> dict:
    """Run the study and write everything into `out`; returns a summary dict.

    Each run is written into ``runs/<scenario>/<controller>/seed<k>/`` as soon as it finishes; with
    `resume`, runs whose folders are complete for the same configuration are read back, not rerun.
    """
    import time

    out = Path(out)
    gains = tuned.load_gains(gains_file)
    pairs = _scenarios(cfg, plant, gains, list(extra or []))
    scenarios = [s for _, s in pairs]
    record = [cfg.record == "all" or (cfg.record == "first" and s.seed == 0) for s in scenarios]
    t0 = time.perf_counter()
    folders = [out / "runs" / s.name / s.controller.name / f"seed{s.seed}" for s in scenarios]
    results, reused = study.run_into_folders(scenarios, folders, plant=plant, record=record, executor=executor,
                                             desc="reproduce", resume=resume, decimate=cfg.decimate)
    wall = time.perf_counter() - t0
    artifacts.write_combined(results, out)   # every controller on one map and in each plot
    rows = study.summarize(results)
    paper = load_paper_tables()
    md_rank, agreement = ranking_report(rows, paper)
    status = _gains_status(gains_file)
    header = (f"# auv-mj reproduce\n\nPlant: {plant}; seeds: {cfg.seeds}; horizon: "
              f"{'per scenario' if cfg.duration is None else f'{cfg.duration:g} s'}; disturbance: the paper's "
              f"set (+20 % plant, bias 0.1 m_ii, delta_d sin(0.01 t)); gains: {status}.\n"
              f"Metrics over the whole run, control period {scenarios[0].control_period:g} s, physics dt "
              f"{scenarios[0].dt:g} s. Wall time of the simulations: {wall:.1f} s.\n\n")
    tables_md = ""
    for table, names in TABLES.items():
        tables_md += study.format_markdown([r for r in rows if r["scenario"] in names],
                                           paper[table]["title"] + " -- ours")
        tables_md += "\n"
    study.write_table(rows, out, markdown=header + tables_md + md_rank)
    outputs.write_json(out / "ranking.json", agreement)
    study.write_figures(results, out)
    return {"rows": rows, "agreement": agreement, "wall_s": wall, "markdown": header + tables_md + md_rank,
            "runs": len(results), "diverged": sum(r.status != "ok" for r in results), "reused": reused}


def _gains_status(gains_file) -> str:
    if gains_file == "defaults":
        return "the controllers' hand-tuned defaults"
    path = Path(gains_file) if gains_file else tuned.TUNED_GAINS_FILE
    data = read_toml(path)
    return f"{data.get('status', 'from file')} ({path.name})"


def disk_usage(path: Path) -> int:
    return sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file())
