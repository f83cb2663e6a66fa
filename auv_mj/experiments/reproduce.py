"""The study in one command (``auv-mj reproduce``): (a) the paper's Tables 1-2, (b) a robustness study.

(a) **paper** -- the paper's set-up, faithfully: the vehicle at rest at the origin with heading 0
    (the paper's initial state), the paper's disturbance set (`disturbance.preset = "paper"`: true
    plant +20 %, bias forces 0.1 m_ii, delta_d sin(0.01 t)), and the paper's reference as a
    function of time (its eq. 17 is trajectory tracking): ``paper-ellipse`` with x_d = 80 sin(0.01 t),
    y_d = 50 (1 - cos(0.01 t)) (the typo-corrected "circular" path), ``sinusoid`` with x_d = t,
    y_d = 20 sin(2 pi t / 200) ("nonlinear"), ``bulb-turn`` at 1 m/s (Table 2), and, beside the
    tables, ``paper-trajectory`` (the literal x_d = 80 sin(0.01 t), y_d = 50 sin(0.01 t)). Our
    medians stand beside the published values; only the ranking can be compared (the paper's
    tables are internally inconsistent, docs/model.md §5.2).
(b) **robust** -- the four controllers on the paper's three paths, from the paper's start and from
    a reaching start (10 m to the left of the path, 45 deg heading error, at rest), in path
    following and in trajectory tracking (reference at 1 m/s), over `StudyConfig.seeds` seeds per
    pair under `disturbance.preset = "robust"` (per-seed uncertainty of every coefficient, random
    current + Gauss-Markov, sensor noise, a thruster fault, the paper's bias and delta_d). Seed k
    is the same draw for every controller, so controllers are compared paired on common seeds.

Statistics (`auv_mj.experiments.statistics`) go to ``stats.csv`` and ``comparisons.csv``; tables
to ``table.md`` and ``table.csv``; figures (`auv_mj.experiments.figures`) to ``figures/`` as PNG
and PDF; every run's ``metrics.json`` (with its draws) to ``runs/<study>/<scenario>/<controller>/
seed<k>/``, plus ``trajectory.csv`` and ``run.rrd`` for seed 0.

Plant and step: the study runs on `StudyConfig.plant` at physics step `StudyConfig.dt`. With the
analytic plant, part (a) is re-run on MuJoCo at the same step and the largest metric difference
is reported (``checks.json``); seed 0 of part (a) is also re-run at dt = 0.01 s to measure the
error of the step (the bound stated in ``table.md``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

from auv_mj.config import read_toml
from auv_mj.experiments import statistics as stx
from auv_mj.experiments import study, tuned
from auv_mj.io import artifacts, outputs
from auv_mj.loop.scenario import load_scenario

__all__ = ["StudyConfig", "FULL", "QUICK", "SMOKE", "run_study", "PAPER_TABLES_FILE", "load_paper_tables",
           "PAPER_CASES", "ROBUST_PATHS", "STARTS", "MODES", "CONTROLLERS"]

PAPER_TABLES_FILE = Path(__file__).parent.parent / "data" / "paper_tables.toml"
CONTROLLERS = ("pd", "smc", "tsmc", "sta-sosmc")
TABLES = {"table1": ("paper-ellipse", "sinusoid"), "table2": ("bulb-turn",)}
TT = ["guidance.mode=trajectory-tracking"]
#: part (a): scenario -> overrides giving the paper's reference as a function of time
PAPER_CASES = {
    "paper-ellipse": TT + ["guidance.time_law=parameter", "guidance.omega=0.01"],
    "sinusoid": TT + ["guidance.time_law=parameter", "guidance.omega=1.0"],
    "bulb-turn": TT + ["guidance.time_law=speed"],
    "paper-trajectory": [],   # trajectory tracking of the literal reference is the scenario itself
}
ROBUST_PATHS = ("paper-ellipse", "sinusoid", "bulb-turn")
STARTS = {"origin": [], "reach": ["start.cross_track=10.0", "start.heading_error_deg=45.0"]}
MODES = {"PF": ["guidance.mode=path-following"], "TT": TT + ["guidance.time_law=speed"]}
TRANSIENT = 60.0   # [s] start of the "after the transient" metrics (when the horizon allows)
#: metrics shown in table.md (all of statistics.METRICS are in stats.csv)
TABLE_METRICS = ("rmse_y", "rmse_x", "rmse_y_after", "rmse_x_after", "reaching_time", "control_tv")


@dataclass(frozen=True)
class StudyConfig:
    """How much of the study to run.

    Attributes
    ----------
    seeds : int
        Seeds per (scenario, controller) of the robustness study (b).
    paper_seeds : int
        Seeds per pair of part (a) (the paper's set varies only delta_d <= 0.0707 N per seed). At
        least 8, so that a consistent paired difference can be significant after Holm's correction
        over the 6 pairs (the exact two-sided Wilcoxon p is at least 2 / 2^n).
    horizon : float
        Horizon of the robustness runs [s] (each scenario's own duration if shorter).
    paper_horizon : float or None
        Horizon of part (a) (None: each scenario's own, 630 / 630 / 330 / 630 s).
    dt : float
        Physics step [s] (the controllers run at 0.05 s).
    plant : {"analytic", "mujoco"}
    record_seeds : int
        Robust runs with seed < this keep a (thinned) log for the median/band figures.
    decimate : int
        Log thinning of the robust runs (every k-th control update).
    check_plant, check_step : bool
        Re-run part (a) on MuJoCo (if the plant is analytic), and seed 0 of part (a) at dt = 0.01 s.
    """

    seeds: int = 100
    paper_seeds: int = 10
    horizon: float = 300.0
    paper_horizon: float | None = None
    dt: float = 0.05
    plant: str = "analytic"
    record_seeds: int = 20
    decimate: int = 4
    check_plant: bool = True
    check_step: bool = True


FULL = StudyConfig()
QUICK = StudyConfig(seeds=10, paper_seeds=8, horizon=150.0, paper_horizon=150.0, record_seeds=10)
SMOKE = StudyConfig(seeds=3, paper_seeds=2, horizon=30.0, paper_horizon=30.0, record_seeds=3)


def load_paper_tables() -> dict:
    return read_toml(PAPER_TABLES_FILE)


def _horizon(name: str, cap: float | None) -> float:
    own = load_scenario(name).duration
    return own if cap is None else min(own, cap)


def _common(ctrl: str, gains: dict, duration: float, dt: float) -> list[str]:
    return [f"controller.name={ctrl}", *tuned.gain_overrides(ctrl, gains), f"duration={duration}",
            f"dt={dt}", f"metrics.transient={TRANSIENT if duration >= 4 * TRANSIENT else duration / 4}"]


def _seeded(name: str, overrides: list[str], seeds) -> list:
    """The scenario once (validated), then one copy per seed (the seed is a plain field)."""
    base = load_scenario(name, overrides)
    return [replace(base, seed=int(k)) for k in seeds]


def paper_scenarios(cfg: StudyConfig, gains: dict, extra: list[str], dt: float | None = None, seeds=None):
    """Part (a): [(label, scenario)] (label = the scenario name)."""
    runs = []
    for name, over in PAPER_CASES.items():
        duration = _horizon(name, cfg.paper_horizon)
        for ctrl in CONTROLLERS:
            o = [*over, "disturbance.preset=paper", "initial_state=[0, 0, 0, 0, 0, 0]",
                 *_common(ctrl, gains, duration, dt or cfg.dt), *extra]
            runs += [(name, s) for s in _seeded(name, o, range(cfg.paper_seeds) if seeds is None else seeds)]
    return runs


def robust_scenarios(cfg: StudyConfig, gains: dict, extra: list[str]):
    """Part (b): [(label, scenario)], label = ``path/mode/start`` (e.g. ``sinusoid/TT/reach``)."""
    runs = []
    for name in ROBUST_PATHS:
        duration = _horizon(name, cfg.horizon)
        for mode, mo in MODES.items():
            for start, so in STARTS.items():
                for ctrl in CONTROLLERS:
                    o = [*mo, *so, "disturbance.preset=robust", *_common(ctrl, gains, duration, cfg.dt), *extra]
                    runs += [(f"{name}/{mode}/{start}", s) for s in _seeded(name, o, range(cfg.seeds))]
    return runs


def _samples(study_name: str, pairs, results) -> list[stx.Sample]:
    out = []
    for (label, s), r in zip(pairs, results, strict=False):
        failed = r.status != "ok" or r.metrics["saturation_fraction"] > stx.SATURATION_FAILURE
        out.append(stx.Sample(study_name, label, s.controller.name, s.seed, r.metrics, failed))
    return out


def ranking_report(stats: list[dict], paper: dict) -> tuple[str, list[dict]]:
    """Markdown comparing our medians with the paper's values, and the per-column ranking agreement."""
    from scipy.stats import kendalltau

    columns = paper["columns"]
    name_of = {"ise_x": "ise_x", "ise_y": "ise_y", "iae_x": "iae_x", "iae_y": "iae_y", "rmse_x": "rmse_x",
               "rmse_y": "rmse_y"}
    med = {(r["scenario"], r["controller"], r["metric"]): r for r in stats if r["study"] == "paper"}
    lines, agreement = [], []
    for table, names in TABLES.items():
        lines += [f"### {paper[table]['title']} -- ours (median [95 % CI] over seeds) / paper", ""]
        head = ["scenario", "controller"] + [f"{c} ours / paper" for c in columns]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for name in names:
            published = paper[table][name]
            for ctrl in CONTROLLERS:
                if (name, ctrl, "rmse_y") not in med:
                    continue
                cells = [f"{stx.fmt_ci(med[name, ctrl, name_of[c]])} / {published[ctrl][j]:.4g}"
                         for j, c in enumerate(columns)]
                lines.append(f"| {name} ({published['paper_name']}) | {ctrl} | " + " | ".join(cells) + " |")
            for j, c in enumerate(columns):
                mine = {k: med[name, k, name_of[c]]["median"] for k in CONTROLLERS if (name, k, "rmse_y") in med}
                theirs = {k: published[k][j] for k in mine}
                a = sorted(mine, key=lambda k: mine[k])
                b = sorted(theirs, key=lambda k: theirs[k])
                tau = kendalltau([a.index(k) for k in mine], [b.index(k) for k in mine]).statistic
                agreement.append({"table": table, "scenario": name, "column": c, "ours": a, "paper": b,
                                  "same_order": a == b, "same_best": a[0] == b[0], "kendall_tau": float(tau)})
        lines.append("")
    lines += ["### Ranking (best first) per column: ours (medians) vs. the paper", "",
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
              "so the ranking is the only comparable quantity; whether our differences are significant is "
              "in the paired tests (`comparisons.csv`).", ""]
    return "\n".join(lines), agreement


def _metric_diffs(a_results, b_results) -> dict:
    """Largest absolute and relative differences of the error metrics between two sets of runs."""
    worst_abs, worst_rel = 0.0, 0.0
    for a, b in zip(a_results, b_results, strict=False):
        if a.status != "ok" or b.status != "ok":
            continue
        for m in ("rmse_x", "rmse_y", "iae_x", "iae_y", "rmse_x_after", "rmse_y_after"):
            x, y = stx.metric_value(a.metrics, m), stx.metric_value(b.metrics, m)
            worst_abs = max(worst_abs, abs(x - y))
            worst_rel = max(worst_rel, abs(x - y) / max(abs(y), 1e-12))
    return {"max_abs": worst_abs, "max_rel": worst_rel, "runs": len(a_results)}


def _folder(out: Path, study_name: str, label: str, ctrl: str, seed: int) -> Path:
    return out / "runs" / study_name / label.replace("/", "_") / ctrl / f"seed{seed}"


def run_study(out: Path, cfg: StudyConfig = FULL, executor="local", gains_file: str | None = None,
              extra: list[str] | None = None, figures: bool = True, resume: bool = False) -> dict:
    """Run parts (a) and (b) and write everything into `out`; returns a summary dict.

    Each run is written into its folder (`_folder`) as soon as it finishes; with `resume`, runs
    whose folders are complete for the same configuration are read back, not rerun.
    """
    from auv_mj.tuning.executors import running

    out = Path(out)
    extra = list(extra or [])
    gains = tuned.load_gains(gains_file)
    t_start = time.perf_counter()
    paper_pairs = paper_scenarios(cfg, gains, extra)
    robust_pairs = robust_scenarios(cfg, gains, extra)
    with running(executor) as pool:
        return _run(out, cfg, pool, gains_file, gains, extra, figures, t_start, paper_pairs, robust_pairs, resume)


def _run(out, cfg, executor, gains_file, gains, extra, figures, t_start, paper_pairs, robust_pairs, resume) -> dict:
    from auv_mj.experiments import figures as figs

    t0 = time.perf_counter()
    paper_res, reused_a = study.run_into_folders(
        [s for _, s in paper_pairs], [_folder(out, "paper", lab, s.controller.name, s.seed) for lab, s in paper_pairs],
        plant=cfg.plant, executor=executor, record=[s.seed == 0 for _, s in paper_pairs],
        desc="reproduce (a) paper", resume=resume)
    robust_res, reused_b = study.run_into_folders(
        [s for _, s in robust_pairs],
        [_folder(out, "robust", lab, s.controller.name, s.seed) for lab, s in robust_pairs],
        plant=cfg.plant, executor=executor, record=[s.seed < cfg.record_seeds for _, s in robust_pairs],
        desc="reproduce (b) robust", resume=resume, decimate=cfg.decimate,
        write_log=[s.seed == 0 for _, s in robust_pairs])
    sim_wall = time.perf_counter() - t0
    all_pairs = paper_pairs + robust_pairs
    steps = sum(s.updates * s.substeps for _, s in all_pairs)
    updates = sum(s.updates for _, s in all_pairs)

    checks = {"plant": cfg.plant, "dt": cfg.dt}
    t1 = time.perf_counter()
    if cfg.check_plant and cfg.plant != "mujoco":
        mj = study.run_many([s for _, s in paper_pairs], plant="mujoco", executor=executor,
                            desc="reproduce: MuJoCo re-run of (a)")
        checks["mujoco_vs_" + cfg.plant] = _metric_diffs(paper_res, mj)
    if cfg.check_step and cfg.dt != 0.01:
        fine_pairs = paper_scenarios(cfg, gains, extra, dt=0.01, seeds=(0,))
        fine = study.run_many([s for _, s in fine_pairs], plant="mujoco", executor=executor,
                              desc="reproduce: dt = 0.01 s re-run of (a), seed 0")
        coarse = {(label, s.controller.name): r
                  for (label, s), r in zip(paper_pairs, paper_res, strict=False) if s.seed == 0}
        checks["step_dt_vs_0.01"] = _metric_diffs([coarse[label, s.controller.name] for label, s in fine_pairs],
                                                  fine)
    check_wall = time.perf_counter() - t1

    t2 = time.perf_counter()
    samples = _samples("paper", paper_pairs, paper_res) + _samples("robust", robust_pairs, robust_res)
    stats, comparisons, rankings = stx.summarize(samples)
    stats_wall = time.perf_counter() - t2
    stx.write_stats(stats, comparisons, out)

    artifacts.write_combined([r for r in paper_res if r.log is not None], out)   # part (a), seed 0 of each pair

    paper = load_paper_tables()
    md_rank, agreement = ranking_report(stats, paper)
    md = _report(cfg, gains_file, stats, rankings, md_rank, checks, sim_wall, steps, updates,
                 len(paper_res) + len(robust_res))
    rows = [{k: r[k] for k in stx.STATS_COLUMNS} for r in stats]
    study.write_table(rows, out, markdown=md)
    outputs.write_json(out / "ranking.json", agreement)
    outputs.write_json(out / "checks.json", checks)
    write_wall = time.perf_counter() - t2 - stats_wall
    t3 = time.perf_counter()
    written = []
    if figures:
        written = figs.write_study_figures(out, [("paper", paper_pairs, paper_res),
                                                 ("robust", robust_pairs, robust_res)], executor, stats=stats)
    figures_wall = time.perf_counter() - t3
    total = time.perf_counter() - t_start
    outputs.write_json(out / "timing.json", {"simulation_s": sim_wall, "checks_s": check_wall, "stats_s": stats_wall,
                                             "writing_s": write_wall, "figures_s": figures_wall, "total_s": total,
                                             "physics_steps": steps, "steps_per_s": steps / sim_wall,
                                             "control_updates": updates, "runs": len(all_pairs)})
    return {"stats": stats, "comparisons": comparisons, "rankings": rankings, "agreement": agreement,
            "checks": checks, "wall_s": sim_wall, "total_s": total, "markdown": md, "steps_per_s": steps / sim_wall,
            "runs": len(all_pairs), "diverged": sum(r.status != "ok" for r in paper_res + robust_res),
            "figures": written, "reused": reused_a + reused_b}


def _gains_status(gains_file) -> str:
    if gains_file == "defaults":
        return "the controllers' hand-tuned defaults"
    path = Path(gains_file) if gains_file else tuned.TUNED_GAINS_FILE
    data = read_toml(path)
    return f"{data.get('status', 'from file')} ({path.name})"


def _report(cfg, gains_file, stats, rankings, md_rank, checks, wall, steps, updates, nruns) -> str:
    check_lines = []
    if "mujoco_vs_" + cfg.plant in checks:
        c = checks["mujoco_vs_" + cfg.plant]
        check_lines.append(f"- MuJoCo re-run of part (a) ({c['runs']} runs, same step): largest difference of an "
                           f"error metric {c['max_abs']:.2g} m (relative {c['max_rel']:.2g}).")
    if "step_dt_vs_0.01" in checks:
        c = checks["step_dt_vs_0.01"]
        check_lines.append(f"- Step error: part (a) seed 0 at dt = {cfg.dt:g} s against dt = 0.01 s "
                           f"({c['runs']} runs): largest difference of an error metric {c['max_abs']:.2g} m "
                           f"(relative {c['max_rel']:.2g}).")
    head = (f"# auv-mj reproduce\n\n"
            f"Plant: {cfg.plant}, physics step {cfg.dt:g} s (RK4), controllers at 20 Hz; gains: "
            f"{_gains_status(gains_file)}. {nruns} runs, {steps:.3g} physics steps ({updates:.3g} control "
            f"updates) in {wall:.1f} s of simulation wall time ({steps / wall:.3g} steps/s).\n\n"
            + "\n".join(check_lines) + "\n\n"
            "Statistics over seeds: median [95 % bootstrap CI of the median]; `stats.csv` has n, mean, IQR, "
            "p95, worst and failures (diverged, or saturated more than "
            f"{100 * stx.SATURATION_FAILURE:g} % of the run) for every metric, `comparisons.csv` the paired "
            "Wilcoxon signed-rank tests (Holm-corrected; `~` = tied).\n\n")
    part_a = (f"## (a) The paper's set-up (Tables 1-2)\n\n"
              f"At rest at the origin, heading 0; the paper's disturbance set (true plant +20 %, bias 0.1 m_ii, "
              f"delta_d sin(0.01 t)); trajectory tracking of the paper's reference in time; {cfg.paper_seeds} "
              f"seeds per pair; horizon "
              f"{'per scenario (630 / 630 / 330 s)' if cfg.paper_horizon is None else f'{cfg.paper_horizon:g} s'}."
              "\n\n" + md_rank + "\n"
              + stx.stats_markdown(stats, rankings, "paper", TABLE_METRICS))
    part_b = (f"\n## (b) Robustness: {cfg.seeds} seeds per pair under `robust`\n\n"
              f"Scenarios `path/mode/start`: PF = path following, TT = trajectory tracking (reference at "
              f"1 m/s); origin = at rest at the path's start, reach = 10 m left of it, 45 deg heading error. "
              f"Horizon {cfg.horizon:g} s (bulb-turn: its own if shorter); after-transient metrics from "
              f"{TRANSIENT if cfg.horizon >= 4 * TRANSIENT else cfg.horizon / 4:g} s.\n\n"
              + stx.stats_markdown(stats, rankings, "robust", TABLE_METRICS))
    return head + part_a + part_b


def disk_usage(path: Path) -> int:
    return sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file())

