"""The study in one command (``auv-mj reproduce``): (a) the paper's Tables 1-2, (b) a robustness
study, (c) a held-out evaluation, (d) the paper-tuned against the robust-tuned gains.

(a) **paper** -- the paper's set-up, faithfully: the vehicle at rest at the origin with heading 0
    (the paper's initial state), the paper's disturbance set (`disturbance.preset = "paper"`: true
    plant +20 %, bias forces 0.1 m_ii, delta_d sin(0.01 t)), and the paper's reference as a
    function of time (its eq. 17 is trajectory tracking): ``paper-ellipse`` with x_d = 80 sin(0.01 t),
    y_d = 50 (1 - cos(0.01 t)) (the typo-corrected "circular" path), ``sinusoid`` with x_d = t,
    y_d = 20 sin(2 pi t / 200) ("nonlinear"), ``bulb-turn`` at 1 m/s (Table 2), and, beside the
    tables, ``paper-trajectory`` (the literal x_d = 80 sin(0.01 t), y_d = 50 sin(0.01 t)). Our
    medians stand beside the published values; only the ranking can be compared (the paper's
    tables are internally inconsistent, docs/model.md §5.2). Gains: the shipped paper-tuned ones
    (``tuned_gains.toml``), as the paper tunes on its own set.
(b) **robust** -- the four controllers on the paper's three paths, from the paper's start and from
    a reaching start (10 m to the left of the path, 45 deg heading error, at rest), in path
    following and in trajectory tracking (reference at 1 m/s), over `StudyConfig.seeds` seeds per
    pair under `disturbance.preset = "robust"` (per-seed uncertainty of every coefficient, random
    current + Gauss-Markov, sensor noise, a thruster fault, the paper's bias and delta_d). Seed k
    is the same draw for every controller, so controllers are compared paired on common seeds.
    Gains: every controller's robust-tuned gains (``robust_gains.toml``, the same budget for all,
    docs/model.md §4.4).
(c) **heldout** -- the robust-tuned gains scored with their tuning cost on the training set, on
    held-out seeds of the training paths, on held-out random paths and on the survey missions
    (`auv_mj.experiments.heldout`; seeds disjoint from training): J, failure rate and the
    generalisation gap per controller.
(d) the same evaluation with the shipped paper-tuned gains, side by side with (c).

Statistics (`auv_mj.experiments.statistics`: failed runs rank worst, small samples are
"untestable") go to ``stats.csv`` and ``comparisons.csv``; tables to ``table.md`` and
``table.csv``; figures (`auv_mj.experiments.figures`) to ``figures/`` as PNG and PDF; every run's
``metrics.json`` (with its draws) to ``runs/<study>/<scenario>/<controller>/seed<k>/``, plus
``trajectory.csv`` and ``run.rrd`` for seed 0.

Plant and step: the study runs on `StudyConfig.plant` (MuJoCo by default; ``--plant analytic`` is
the fast option) at physics step `StudyConfig.dt`. Every study cell (scenario x controller, all
parts) re-runs its first `StudyConfig.cross_seeds` seeds on the other plant and the largest metric
difference is reported (``checks.json``, ``table.md``); seed 0 of part (a) is also re-run at
dt = 0.01 s to measure the error of the step. ``timing.json`` has the phases, the plant and the
physics bound: before simulating, every worker loads the compiled kernels (compiling them on a
cold cache: ``compile_or_load_s``, not simulation time); the four parts then run as one stream of
jobs, longest first, with probes between them that time the bare plant on the same workers while
the study runs (`auv_mj.experiments.throughput`); ``physics_bound_s`` is the study's physics steps
over the probes' rate (with ``--plant analytic`` also ``kernel_bound_s``, over the compiled closed
loop's rate on runs of the study's kind).
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

from auv_mj.batch import runs
from auv_mj.batch.executors import running
from auv_mj.config import read_toml
from auv_mj.data import tuned
from auv_mj.data.paper import PAPER_TABLES_FILE, TABLES, load_paper_tables
from auv_mj.experiments import heldout, tables
from auv_mj.experiments import statistics as stx
from auv_mj.io import artifacts, atomic_files
from auv_mj.loop.scenario import load_scenario

__all__ = ["StudyConfig", "FULL", "QUICK", "SMOKE", "run_study", "PAPER_TABLES_FILE", "load_paper_tables",
           "PAPER_CASES", "ROBUST_PATHS", "STARTS", "MODES", "CONTROLLERS"]

CONTROLLERS = ("pd", "smc", "tsmc", "sta-sosmc")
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
CROSS_PLANT_TOLERANCE = 1e-3   # [m] stated bound on an error metric's difference between the two plants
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
    plant : {"mujoco", "analytic"}
    record_seeds : int
        Robust runs with seed < this keep a (thinned) log for the median/band figures: seed 0 its
        whole log (written to ``trajectory.csv`` and ``run.rrd``), the others only the bands' columns
        (`figures.BAND`, cut in the worker; kept in memory, so a resumed study simulates them again).
    decimate : int
        Log thinning of the robust runs (every k-th control update).
    check_plant, check_step : bool
        Re-run `cross_seeds` seeds of every cell on the other plant, and seed 0 of part (a) at
        dt = 0.01 s.
    cross_seeds : int
        Seeds per study cell re-run on the other plant.
    heldout_seeds : int
        Held-out seeds per scenario of part (c) (and (d)).
    heldout_horizon : float or None
        Caps the tuning's duration in part (c) (None: the tuning's own, from the gains file).
    """

    seeds: int = 100
    paper_seeds: int = 10
    horizon: float = 300.0
    paper_horizon: float | None = None
    dt: float = 0.05
    plant: str = "mujoco"
    record_seeds: int = 20
    decimate: int = 4
    check_plant: bool = True
    check_step: bool = True
    cross_seeds: int = 2
    heldout_seeds: int = 50
    heldout_horizon: float | None = None


FULL = StudyConfig()
QUICK = StudyConfig(seeds=10, paper_seeds=8, horizon=150.0, paper_horizon=150.0, record_seeds=10, heldout_seeds=20)
SMOKE = StudyConfig(seeds=3, paper_seeds=2, horizon=30.0, paper_horizon=30.0, record_seeds=3, heldout_seeds=2,
                    heldout_horizon=30.0, cross_seeds=1)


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
                tau = kendalltau([a.index(k) for k in mine], [b.index(k) for k in mine]).statistic  # pyright: ignore[reportAttributeAccessIssue]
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
    worst_abs, worst_rel, where = 0.0, 0.0, ""
    for a, b in zip(a_results, b_results, strict=False):
        if a.status != "ok" or b.status != "ok":
            continue
        for m in ("rmse_x", "rmse_y", "iae_x", "iae_y", "rmse_x_after", "rmse_y_after"):
            x, y = stx.metric_value(a.metrics, m), stx.metric_value(b.metrics, m)
            if abs(x - y) > worst_abs:
                s = a.scenario
                where = f"{s.name} {s.guidance.mode} {s.controller.name} seed {s.seed} {m}"
            worst_abs = max(worst_abs, abs(x - y))
            worst_rel = max(worst_rel, abs(x - y) / max(abs(y), 1e-12))
    return {"max_abs": worst_abs, "max_rel": worst_rel, "runs": len(a_results), "worst": where}


def _folder(out: Path, study_name: str, label: str, ctrl: str, seed: int) -> Path:
    return out / "runs" / study_name / label.replace("/", "_") / ctrl / f"seed{seed}"


def run_study(out: Path, cfg: StudyConfig = FULL, executor="local", gains_file: str | None = "robust",
              extra: list[str] | None = None, figures: bool = True, resume: bool = False,
              paper_gains_file: str | None = None) -> dict:
    """Run parts (a)-(d) and write everything into `out`; returns a summary dict.

    `gains_file`: the gains of (b) and (c) (default: the shipped robust-tuned ones);
    `paper_gains_file`: those of (a) and (d) (default: the shipped paper-tuned ones).
    Each run is written into its folder (`_folder`) as soon as it finishes; with `resume`, runs
    whose folders are complete for the same configuration are read back, not rerun.
    """

    out = Path(out)
    extra = list(extra or [])
    gains = tuned.load_gains(gains_file)
    paper_gains = tuned.load_gains(paper_gains_file)
    t_start = time.perf_counter()
    paper_pairs = paper_scenarios(cfg, paper_gains, extra)
    robust_pairs = robust_scenarios(cfg, gains, extra)
    prov = heldout.provenance(gains_file)
    held = {"heldout": heldout.heldout_scenarios(prov, gains, CONTROLLERS, cfg.heldout_seeds, cfg.heldout_horizon,
                                                 cfg.dt, extra)}
    if tuned.named_gains_file(paper_gains_file) != tuned.named_gains_file(gains_file):
        held["heldout-paper-gains"] = heldout.heldout_scenarios(prov, paper_gains, CONTROLLERS, cfg.heldout_seeds,
                                                                cfg.heldout_horizon, cfg.dt, extra)
    names = {"gains": gains_file, "paper_gains": paper_gains_file}
    with running(executor) as pool:
        return _run(out, cfg, pool, names, extra, figures, t_start, paper_pairs, robust_pairs, held, prov, resume)


def _cross_sample(pairs_by_study: dict[str, list], k: int) -> list[tuple[str, int]]:
    """(study, index) of the first `k` seeds of every study cell (label x controller)."""
    seen: dict[tuple, list[tuple[int, int]]] = {}
    for study_name, pairs in pairs_by_study.items():
        for i, (label, s) in enumerate(pairs):
            seen.setdefault((study_name, label, s.controller.name), []).append((s.seed, i))
    out = []
    for (study_name, _, _), items in seen.items():
        out += [(study_name, i) for _, i in sorted(items)[:k]]
    return out


def _run(out, cfg, executor, names, extra, figures, t_start, paper_pairs, robust_pairs, held, prov, resume) -> dict:
    from auv_mj.experiments import figures as figs
    from auv_mj.experiments import throughput

    # start-up apart from simulation: every worker loads (or compiles) the compiled kernels
    t_up = time.perf_counter()
    warm = throughput.warm_workers(executor, cfg.plant, cfg.dt)
    startup_wall = time.perf_counter() - t_up
    held_pairs = {k: [(lab, s) for _, lab, s in v] for k, v in held.items()}
    # all four parts as one stream of jobs, longest first (no worker idles at the end of a part),
    # with the probes of the physics bound between them (`throughput`: sampled while the study runs)
    # per part: its (label, scenario) pairs, which runs keep a log, which of those write it (the
    # others: the bands' columns, in memory), the log thinning
    parts = [("paper", paper_pairs, lambda s: s.seed == 0, lambda s: True, 1),
             ("robust", robust_pairs, lambda s: s.seed < cfg.record_seeds, lambda s: s.seed == 0, cfg.decimate),
             *[(name, pairs, lambda s: False, lambda s: False, 1) for name, pairs in held_pairs.items()]]
    scen, folders, record, write_log, thin = [], [], [], [], []
    for name, pairs, rec, wlog, dec in parts:
        for lab, s in pairs:
            scen.append(s)
            folders.append(_folder(out, name, lab, s.controller.name, s.seed))
            record.append(rec(s))
            write_log.append(rec(s) and wlog(s))
            thin.append(dec)
    kernel_run = robust_pairs[0][1] if cfg.plant == "analytic" and robust_pairs else None
    probes = throughput.ProbeLog(warm["workers"])
    probe_cycle = throughput.probes_for(cfg.plant, cfg.dt, kernel_run)
    t0, c0 = time.perf_counter(), time.process_time()
    every, reused = runs.run_into_folders(
        scen, folders, plant=cfg.plant, executor=executor, record=record, write_log=write_log, decimate=thin,
        band_columns=figs.BAND, desc="reproduce (a)-(d)", resume=resume,   # memory-only logs: the bands' columns
        probe=probe_cycle, probes=throughput.PROBES, on_probe=probes.add)
    sim_wall, sim_main_cpu = time.perf_counter() - t0, time.process_time() - c0
    probes.fill(executor, probe_cycle)   # (only if every run was read back: none ran)
    by_part, i0 = {}, 0
    for name, pairs, *_ in parts:
        by_part[name] = every[i0:i0 + len(pairs)]
        i0 += len(pairs)
    paper_res, robust_res = by_part["paper"], by_part["robust"]
    held_res = {name: by_part[name] for name in held}
    all_pairs = paper_pairs + robust_pairs + [p for v in held_pairs.values() for p in v]
    steps = sum(s.updates * s.substeps for _, s in all_pairs)
    updates = sum(s.updates for _, s in all_pairs)

    # the checks' runs go to the workers from a side thread while this one computes the statistics
    # (they need only the results): the checks' jobs and the bootstrap overlap instead of each
    # leaving cores idle in turn
    def run_checks() -> tuple[dict, float]:
        other = "analytic" if cfg.plant == "mujoco" else "mujoco"
        checks: dict = {"plant": cfg.plant, "dt": cfg.dt}
        t1 = time.perf_counter()
        if cfg.check_plant and cfg.cross_seeds > 0:
            by_study = {"paper": paper_pairs, "robust": robust_pairs, **held_pairs}
            res_by = {"paper": paper_res, "robust": robust_res, **held_res}
            sample = _cross_sample(by_study, cfg.cross_seeds)
            again = runs.run_many([by_study[st][i][1] for st, i in sample], plant=other, executor=executor,
                                   desc=f"reproduce: {other} re-run of {cfg.cross_seeds} seed(s) per cell")
            mine = [res_by[st][i] for st, i in sample]
            diff = _metric_diffs(mine, again)
            cells: dict[str, float] = {}
            for (st, i), a, b in zip(sample, mine, again, strict=True):
                d = _metric_diffs([a], [b])["max_abs"]
                key = f"{st}/{by_study[st][i][0]}/{a.scenario.controller.name}"
                cells[key] = max(cells.get(key, 0.0), d)
            worst = max(cells, key=lambda k: cells[k]) if cells else ""
            diff.update({"other_plant": other, "cells": len(cells), "seeds_per_cell": cfg.cross_seeds,
                         "worst_cell": worst, "status_mismatches": sum(a.status != b.status for a, b in
                                                                       zip(mine, again, strict=True))})
            checks["mujoco_vs_analytic"] = diff
        if cfg.check_step and cfg.dt != 0.01:
            fine_pairs = paper_scenarios(cfg, tuned.load_gains(names["paper_gains"]), extra, dt=0.01, seeds=(0,))
            fine = runs.run_many([s for _, s in fine_pairs], plant="mujoco", executor=executor,
                                  desc="reproduce: dt = 0.01 s re-run of (a), seed 0")
            coarse = {(label, s.controller.name): r
                      for (label, s), r in zip(paper_pairs, paper_res, strict=False) if s.seed == 0}
            checks["step_dt_vs_0.01"] = _metric_diffs([coarse[label, s.controller.name] for label, s in fine_pairs],
                                                      fine)
        return checks, time.perf_counter() - t1

    t2 = time.perf_counter()
    side_thread = ThreadPoolExecutor(1, thread_name_prefix="auv_mj-checks")
    checks_done = side_thread.submit(run_checks)
    samples = _samples("paper", paper_pairs, paper_res) + _samples("robust", robust_pairs, robust_res)
    stats, comparisons, rankings = stx.summarize(samples)
    held_samples = {k: heldout.samples(k, held[k], held_res[k], float(prov["max_saturation"])) for k in held}
    held_summaries = {}
    for k, smp in held_samples.items():
        st_k, cmp_k, rk_k = stx.summarize(smp, metrics=(*TABLE_METRICS, "cost"))
        stats += st_k
        comparisons += cmp_k
        rankings.update(rk_k)
        held_summaries[k] = heldout.summarize_sets(smp)
    stats_wall = time.perf_counter() - t2
    stx.write_stats(stats, comparisons, out)

    artifacts.write_combined([r for r in paper_res if r.log is not None], out)   # part (a), seed 0 of each pair
    try:
        checks, check_wall = checks_done.result()
    finally:
        side_thread.shutdown()
    checks_and_stats_wall = time.perf_counter() - t2

    paper = load_paper_tables()
    md_rank, agreement = ranking_report(stats, paper)
    held_md = heldout.heldout_markdown(
        {("robust-tuned (" + _gains_status(names["gains"]) + ")" if k == "heldout" else
          "paper-tuned (" + _gains_status(names["paper_gains"]) + ")"): v for k, v in held_summaries.items()},
        CONTROLLERS, prov)
    side = _side_by_side(held_summaries)

    t3 = time.perf_counter()
    written = []
    if figures:
        written = figs.write_study_figures(out, [("paper", paper_pairs, paper_res),
                                                 ("robust", robust_pairs, robust_res)], executor, stats=stats)
    figures_wall = time.perf_counter() - t3
    # the bare rate of the plant sampled on the study's own workers while it ran (throughput)
    bare = probes.bare_steps_per_s()
    slow, fast = probes.spread()
    total = time.perf_counter() - t_start
    timing = {"plant": cfg.plant, "physics_bound_s": steps / bare, "bare_batch_steps_per_s": bare,
              "bare_probes": len(probes.items), "bare_probe_range_steps_per_s": [slow, fast],
              "workers": warm["workers"], "simulation_s": sim_wall,
              # CPU seconds of this (the main) process during the simulation: receiving the results,
              # writing every run's folder; on a machine with as many cores as workers it is taken
              # from them
              "simulation_main_cpu_s": sim_main_cpu, "startup_s": startup_wall,
              "compile_or_load_s": warm["startup_s"], "checks_s": check_wall, "stats_s": stats_wall,
              # the checks and the statistics run at the same time (checks on the workers): together
              "checks_and_stats_s": checks_and_stats_wall,
              "figures_s": figures_wall, "total_s": total, "physics_steps": steps, "steps_per_s": steps / sim_wall,
              "control_updates": updates, "runs": len(all_pairs),
              "simulation_over_physics_bound": sim_wall / (steps / bare),
              # what is not simulation, as a share of the wall time; Numba's one-time compilation of
              # a cold cache (compile_or_load_s, reported apart) counted in neither
              "outside_simulation_share": (total - sim_wall - warm["startup_s"]) / (total - warm["startup_s"])}
    if kernel_run is not None:   # analytic: the compiled closed loop's rate x workers, sampled likewise
        timing["kernel_bound_s"] = steps / probes.kernel_steps_per_s()
        timing["simulation_over_kernel_bound"] = sim_wall / timing["kernel_bound_s"]
    md = _report(cfg, names, stats, rankings, md_rank, checks, timing, held_md, side, prov)
    rows = [{k: r[k] for k in stx.STATS_COLUMNS} for r in stats]
    tables.write_table(rows, out, markdown=md)
    atomic_files.write_json(out / "ranking.json", agreement)
    atomic_files.write_json(out / "checks.json", checks)
    atomic_files.write_json(out / "heldout.json", {k: {f"{c}/{s}": v for (c, s), v in summ.items()}
                                              for k, summ in held_summaries.items()})
    timing["writing_s"] = time.perf_counter() - t2 - stats_wall - figures_wall
    atomic_files.write_json(out / "timing.json", timing)
    n_runs = len(paper_res) + len(robust_res) + sum(len(v) for v in held_res.values())
    diverged = sum(r.status != "ok" for r in paper_res + robust_res + [r for v in held_res.values() for r in v])
    return {"stats": stats, "comparisons": comparisons, "rankings": rankings, "agreement": agreement,
            "checks": checks, "wall_s": sim_wall, "total_s": total, "markdown": md, "steps_per_s": steps / sim_wall,
            "runs": n_runs, "diverged": diverged, "figures": written, "reused": reused,
            "heldout": held_summaries, "timing": timing}


def _side_by_side(held_summaries: dict) -> str:
    """Part (d): per controller, the paper-tuned and the robust-tuned gains on the same runs."""
    if "heldout-paper-gains" not in held_summaries:
        return "(the paper-tuned and the robust-tuned gains are the same file: nothing to set side by side)\n"
    a, b = held_summaries["heldout-paper-gains"], held_summaries["heldout"]
    head = ["controller", "gains", "J train", "J held-out seeds", "J held-out paths (gap)", "failed held-out seeds",
            "failed held-out paths"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in CONTROLLERS:
        for label, summ in (("paper-tuned", a), ("robust-tuned", b)):
            if (c, "train") not in summ:
                continue
            g = summ[c, "gap"]
            n_fail = round(g["paths_failure_rate"] * g["paths_runs"])
            lines.append(f"| {c} | {label} | {heldout._j(summ[c, 'train'])} | {heldout._j(summ[c, 'seeds'])} | "
                         f"× {g['paths']:.3g} of train | "
                         f"{stx.fmt_failures(summ[c, 'seeds']['failures'], summ[c, 'seeds']['runs'])} | "
                         f"{stx.fmt_failures(n_fail, g['paths_runs'])} |")
    return "\n".join(lines) + "\n"


def _gains_status(gains_file) -> str:
    if gains_file == "defaults":
        return "the controllers' hand-tuned defaults"
    path = tuned.named_gains_file(gains_file)
    data = read_toml(path)
    return f"{data.get('status', 'from file')}, {path.name}"


def _report(cfg, names, stats, rankings, md_rank, checks, timing, held_md, side, prov) -> str:
    check_lines = []
    if "mujoco_vs_analytic" in checks:
        c = checks["mujoco_vs_analytic"]
        check_lines.append(f"- Cross-plant check: {c['runs']} runs ({c['seeds_per_cell']} seed(s) of each of the "
                           f"{c['cells']} study cells) re-run on the {c['other_plant']} plant at the same step: "
                           f"largest difference of an error metric {c['max_abs']:.2g} m (relative "
                           f"{c['max_rel']:.2g}; cell `{c['worst_cell']}`; tolerance {CROSS_PLANT_TOLERANCE:g} m: "
                           f"{'within' if c['max_abs'] <= CROSS_PLANT_TOLERANCE else 'EXCEEDED'}), "
                           f"{c['status_mismatches']} run(s) with a different outcome.")
    if "step_dt_vs_0.01" in checks:
        c = checks["step_dt_vs_0.01"]
        check_lines.append(f"- Step error: part (a) seed 0 at dt = {cfg.dt:g} s against dt = 0.01 s "
                           f"({c['runs']} runs): largest difference of an error metric {c['max_abs']:.2g} m "
                           f"(relative {c['max_rel']:.2g}).")
    t = timing
    head = (f"# auv-mj reproduce\n\n"
            f"Plant: {cfg.plant}, physics step {cfg.dt:g} s (RK4), controllers at 20 Hz; gains: (a) "
            f"{_gains_status(names['paper_gains'])}, (b)-(c) {_gains_status(names['gains'])}. {t['runs']} runs, "
            f"{t['physics_steps']:.3g} physics steps ({t['control_updates']:.3g} control updates) in "
            f"{t['simulation_s']:.1f} s of simulation wall time ({t['steps_per_s']:.3g} steps/s); physics bound "
            f"{t['physics_bound_s']:.1f} s (the same steps at the bare batch rate of the {cfg.plant} plant, "
            f"{t['bare_batch_steps_per_s']:.3g} steps/s, sampled by {t['bare_probes']} probes on the workers while "
            f"the study ran; single probes {t['bare_probe_range_steps_per_s'][0]:.3g}-"
            f"{t['bare_probe_range_steps_per_s'][1]:.3g} steps/s): the simulation ran at "
            f"{1 / t['simulation_over_physics_bound']:.2f} x the bound's rate"
            + (f"; kernel bound {t['kernel_bound_s']:.1f} s (the compiled closed loop on runs of the study's kind, "
               f"sampled likewise): {1 / t['simulation_over_kernel_bound']:.2f} x the kernel's rate"
               if "kernel_bound_s" in t else "")
            + f". Outside the simulation (checks, statistics, figures, files): "
              f"{100 * t['outside_simulation_share']:.1f} % of the wall time.\n\n"
            + "\n".join(check_lines) + "\n\n"
            "Statistics over seeds: median [95 % bootstrap CI of the median] among the successful runs, beside "
            "the failures (diverged, or saturated more than "
            f"{100 * stx.SATURATION_FAILURE:g} % of the run); `stats.csv` has n, mean, IQR, p95 and worst for "
            "every metric, `comparisons.csv` the paired Wilcoxon signed-rank tests (a failed run ranks worse than "
            "any successful one; Holm-corrected; `~` = tied, `?` = untestable at this n).\n\n")
    part_a = (f"## (a) The paper's set-up (Tables 1-2)\n\n"
              f"At rest at the origin, heading 0; the paper's disturbance set (true plant +20 %, bias 0.1 m_ii, "
              f"delta_d sin(0.01 t)); trajectory tracking of the paper's reference in time; {cfg.paper_seeds} "
              f"seeds per pair; horizon "
              f"{'per scenario (630 / 630 / 330 s)' if cfg.paper_horizon is None else f'{cfg.paper_horizon:g} s'}."
              "\n\n" + md_rank + "\n"
              + stx.stats_markdown(stats, rankings, "paper", TABLE_METRICS))
    part_b = (f"\n## (b) Robustness: {cfg.seeds} seeds per pair under `robust`, robust-tuned gains\n\n"
              f"Scenarios `path/mode/start`: PF = path following, TT = trajectory tracking (reference at "
              f"1 m/s); origin = at rest at the path's start, reach = 10 m left of it, 45 deg heading error. "
              f"Horizon {cfg.horizon:g} s (bulb-turn: its own if shorter); after-transient metrics from "
              f"{TRANSIENT if cfg.horizon >= 4 * TRANSIENT else cfg.horizon / 4:g} s. Seeds 0..{cfg.seeds - 1}: "
              "the three PF/origin cells share their first seeds' draws with the tuning's training runs (over a "
              "longer horizon); the held-out evaluation is (c).\n\n"
              + stx.stats_markdown(stats, rankings, "robust", TABLE_METRICS))
    part_c = (f"\n## (c) Held-out evaluation: {cfg.heldout_seeds} held-out seeds per scenario\n\n" + held_md
              + "\nPer scenario (`stats.csv` study `heldout`):\n\n"
              + stx.stats_markdown(stats, rankings, "heldout", ("cost", "rmse_y", "rmse_y_after")))
    part_d = "\n## (d) Shipped paper-tuned gains vs robust-tuned gains (the runs of (c))\n\n" + side
    return head + part_a + part_b + part_c + part_d


def disk_usage(path: Path) -> int:
    return sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file())

