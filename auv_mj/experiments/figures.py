"""Figures of a study, per scenario (PNG and PDF, one colour per controller everywhere).

``<scenario>_tracks``
    The path with the seed-0 track of every controller (tracks that coincide at the map's scale are
    drawn once and say so), two labelled zooms (A: the reaching transient, from the start to where
    the tracks have reached the path; B: the sharpest turn the reference passes) marked on the map;
    x_e and y_e against time and the wrapped heading error wrap(psi - psi_d), each as the median
    over the logged seeds (at most `BAND_SEEDS`, the lowest) with a 5-95 % band, and y_e zoomed on the
    reaching transient.
``<scenario>_signals``
    Seed 0, one column per controller (the chattering laws' traces would hide the others on one
    axis), rows sharing their y axis: u, v, r; the yaw moment N with its limit +-2 b T_max; both
    delivered thrusts with the rated limits and, where the run draws thrust effectiveness or a
    thruster fault, the effective limit (rated limit x effectiveness x (1 - fault) from the fault on).
``<scenario>_metrics``
    Box plots across seeds by controller of RMSE y_e, RMSE x_e, the reaching time and the control
    total variation, with the median's 95 % CI (bar) and, for the paper's set-up, the published
    value (Tables 1-2, ``auv_mj/data/paper_tables.toml``); a log axis where the controllers' medians
    and the published values span more than `LOG_SPAN`, else a linear axis clipped at Q3 + `CLIP_IQR`
    IQR with the runs beyond it marked at the top edge (count and largest value); the runs without
    a value (diverged, never reached) counted under each controller.

Content (what is sent to a worker): figures are drawn from the data they show, decimated to their
plotting resolution in the parent (`envelope`: per pixel column, the minimum and the maximum in
time order, so every drawn pixel column covers the same values as the full-rate
trace; tracks thinned so that the chords deviate less than a quarter pixel from the full-rate track
in the finest view they are drawn in, `thin_track`).
Dense artists (signal traces, bands) are rasterised in the PDF. `draw_figure` is a plain call on a
picklable job dict; it draws its figure once for both files (`auv_mj.experiments.render`), into a
frame (the figure with its axes, labels and grids) that the process keeps for the next figure of the
kind (`_FRAMES`; building a frame and laying out its ticks the first time is about a third of a
figure's cost). `write_study_figures` maps it over (job, kind) pairs with the study's executor and
writes the files atomically.

Longer than 600 lines because it holds every figure kind of a study together with its shared
layout helpers (colours, zoom windows, limits), which each kind uses.
"""

from __future__ import annotations

import math
from array import array
from pathlib import Path

import numpy as np

from auv_mj.batch.executors import Pool, map_ordered, running
from auv_mj.data.paper import TABLES, load_paper_tables
from auv_mj.io import atomic_files

__all__ = ["COLORS", "KINDS", "BAND_SEEDS", "FigureInput", "color", "write_study_figures", "figure_jobs",
           "draw_figure", "draw_scenario", "build_figure", "envelope", "thin_track"]

COLORS = {"pd": "#1f77b4", "smc": "#ff7f0e", "tsmc": "#2ca02c", "sta-sosmc": "#d62728"}
_EXTRA = ("#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
KINDS = ("tracks", "signals", "metrics")
SIGNALS = ("t", "x", "y", "psi", "psi_d", "u", "v", "r", "N", "thrust_port", "thrust_stbd", "x_e", "y_e", "s")
BAND = ("t", "x_e", "y_e", "psi", "psi_d")
#: logged runs per scenario and controller whose errors make the median/band panels (the lowest seeds;
#: a study logging more keeps only these in memory for its figures)
BAND_SEEDS = 100
BOX_METRICS = (("rmse_y", "RMSE y_e [m]"), ("rmse_x", "RMSE x_e [m]"), ("reaching_time", "reaching time [s]"),
               ("control_tv", "control TV [N m]"))
#: the paper's Tables 1-2 columns drawn beside our boxes
PAPER_COLUMNS = {"rmse_y": "rmse_y", "rmse_x": "rmse_x"}
LOG_SPAN = 30.0     # medians (and published values) spanning more than this ratio (all > 0): a log axis
CLIP_IQR = 3.0      # linear axes end at Q3 + CLIP_IQR * IQR (runs beyond are marked at the edge)
DPI = 100
#: figure sizes [in] and (upper bounds of) the pixel widths of their panels: the decimation's bins
TRACKS_SIZE, SIGNALS_WIDTH, SIGNALS_HEIGHT = (15.0, 9.5), 4.0, 12.0
BAND_PX, MAP_PX, ZOOM_PX, PANEL_PX = 560, 800, 260, 480
SAME_TRACK_PX = 2.5  # tracks closer than this (at the map's scale) are drawn as one


def color(ctrl: str, order: list[str] | None = None) -> str:
    if ctrl in COLORS:
        return COLORS[ctrl]
    order = order or []
    return _EXTRA[(order.index(ctrl) if ctrl in order else len(ctrl)) % len(_EXTRA)]


def _wrap(a):
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def _order(ctrls) -> list[str]:
    return sorted(set(ctrls), key=lambda c: (list(COLORS).index(c) if c in COLORS else 99, c))


# -- decimation to plotting resolution ------------------------------------------------------------

def envelope(t: np.ndarray, y: np.ndarray, t0: float, t1: float, px: int) -> tuple[np.ndarray, np.ndarray]:
    """The samples of (t, y) in [t0, t1] reduced to the minimum and maximum of each of `px` bins
    (one per pixel column, in time order), plus the first and last sample; a line through them covers, in every pixel
    column of a `px`-wide axis over [t0, t1], the values the full-rate line covers. NaN samples are
    dropped (a run without the quantity gives empty arrays)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    keep = (t >= t0) & (t <= t1) & np.isfinite(y)
    t, y = t[keep], y[keep]
    nbins = int(px)
    if t.size <= 2 * nbins + 2:
        return t, y
    edges = np.searchsorted(t, np.linspace(t[0], t[-1], nbins + 1)[1:-1])
    starts = np.unique(np.concatenate([[0], edges]))
    starts = starts[starts < t.size]
    lo = np.minimum.reduceat(y, starts)
    hi = np.maximum.reduceat(y, starts)
    seg = np.repeat(np.arange(starts.size), np.diff(np.append(starts, t.size)))
    # index of the first minimum and of the first maximum in each bin
    idx = np.arange(t.size)
    big = t.size + 1
    imin = np.minimum.reduceat(np.where(y == lo[seg], idx, big), starts)
    imax = np.minimum.reduceat(np.where(y == hi[seg], idx, big), starts)
    pick = np.unique(np.concatenate([[0, t.size - 1], imin, imax]))
    return t[pick], y[pick]


def nan_percentiles(a: np.ndarray, qs) -> np.ndarray:
    """``np.nanpercentile(a, qs, axis=0)`` (linear interpolation, NaN ignored; all-NaN columns NaN)
    in one sort: NumPy's NaN path loops over the columns in Python (`apply_along_axis`), 48 s of a
    quick study's 200 s of figures for a few thousand columns."""
    srt = np.sort(a, axis=0)   # NaN last
    valid = np.count_nonzero(~np.isnan(a), axis=0)
    out = np.full((len(qs), a.shape[1]), np.nan)
    ok = valid > 0
    cols = np.flatnonzero(ok)
    for j, q in enumerate(qs):
        pos = q / 100.0 * (valid[ok] - 1)
        lo = np.floor(pos).astype(int)
        hi = np.minimum(lo + 1, valid[ok] - 1)
        w = pos - lo
        a_lo, a_hi = srt[lo, cols], srt[hi, cols]
        out[j, ok] = a_lo + w * (a_hi - a_lo)
    return out


def _band_env(t, lo, med, hi, t0, t1, px) -> dict:
    tl, l_ = envelope(t, lo, t0, t1, px)
    th, h_ = envelope(t, hi, t0, t1, px)
    tm, m_ = envelope(t, med, t0, t1, px)
    # the band's lower edge: the bins' minima of lo, upper edge: the maxima of hi, on one time grid
    grid = np.union1d(tl, th)
    return {"t": grid, "lo": np.interp(grid, tl, l_) if tl.size else grid * np.nan,
            "hi": np.interp(grid, th, h_) if th.size else grid * np.nan, "tm": tm, "med": m_}


def thin_track(x: np.ndarray, y: np.ndarray, tol: float, boxes=(), box_tol=()) -> np.ndarray:
    """Indices of the track points to draw, so that the thinned polyline stays within `tol` of the
    full-rate one: a chord of length L over a stretch of curvature kappa deviates by about
    L^2 kappa / 8, so points are kept every L = sqrt(8 tol / kappa) along the track (kappa: the
    largest local turn rate of the polyline within 3 points, L between tol and 200 tol); inside each
    (cx, cy, half) box of `boxes` with that box's tolerance from `box_tol`. First, last and
    non-finite points, and where the track enters or leaves a box, always."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size < 3 or tol <= 0:
        return np.arange(x.size)
    ok = np.isfinite(x) & np.isfinite(y)
    dx, dy = np.diff(x), np.diff(y)
    seg = np.nan_to_num(np.hypot(dx, dy))
    turn = np.abs(_wrap(np.diff(np.arctan2(dy, dx))))
    kappa = np.zeros(x.size)
    kappa[1:-1] = np.nan_to_num(turn / np.maximum(0.5 * (seg[:-1] + seg[1:]), 1e-12), nan=np.inf)
    for shift in (1, 2, 3):                 # the largest within 3 points either side
        kappa = np.maximum(kappa, np.maximum(np.roll(kappa, shift), np.roll(kappa, -shift)))
    keep = np.zeros(x.size, bool)
    keep[[0, -1]] = True
    whole = np.ones(x.size, bool)
    for step, inside in ((tol, whole), *((bt, (np.abs(x - cx) <= h * 1.05) & (np.abs(y - cy) <= h * 1.05))
                                         for (cx, cy, h), bt in zip(boxes, box_tol, strict=True))):
        length = np.clip(np.sqrt(8.0 * step / np.maximum(kappa, 1e-12)), step, 200.0 * step)
        cum = np.concatenate([[0.0], np.cumsum(seg / length[1:])])
        cell = np.floor(cum)
        first = np.concatenate([[True], cell[1:] != cell[:-1]])
        keep |= first & inside
        keep |= inside & ~np.roll(inside, 1)     # where the track enters a box
        keep |= inside & ~np.roll(inside, -1)    # and leaves it
    keep |= ~ok | ~np.roll(ok, 1) | ~np.roll(ok, -1)
    return np.flatnonzero(keep)


# -- jobs (parent side) ----------------------------------------------------------------------------

def write_study_figures(out: Path, parts, executor: str | Pool = "serial", stats=None) -> list[Path]:
    """Draw the figures of every scenario into ``out/figures``; returns the files.

    `parts` is a list of (study name, [(label, scenario)], results) or of `FigureInput` (a study
    that streams its runs); `executor` a spec or a running
    pool (`auv_mj.batch.executors.running`): the figures are drawn in parallel, one figure per task.
    `stats` (the rows of `auv_mj.experiments.statistics.summarize`) gives the medians' CIs drawn;
    without it they are bootstrapped here the same way.
    """
    tasks = figure_jobs(parts, stats)
    with running(executor) as pool:
        drawn = map_ordered(_draw_task, tasks, pool, desc=None)
    written = []
    figdir = Path(out) / "figures"
    for files in drawn:
        for name, data in files.items():
            written.append(atomic_files.atomic_write_bytes(figdir / name, data))
    return written


def _draw_task(task) -> dict[str, bytes]:
    job, kind = task
    return draw_figure(job, kind)


def figure_jobs(parts, stats=None, decimate: bool = True) -> list[tuple[dict, str]]:
    """(job, kind) pairs, one per figure: plain picklable data, decimated to plotting resolution
    (`decimate` False: the full-rate data, for the tests that compare both). A part is a
    (study name, [(label, scenario)], results) triple or a `FigureInput`."""
    paper = _paper_values()
    ci = {(r["study"], r["scenario"], r["controller"], r["metric"]): (r["ci_low"], r["ci_high"])
          for r in (stats or [])}
    jobs = [j for part in parts for j in (part.jobs(paper, ci, decimate) if isinstance(part, FigureInput)
                                          else _jobs(part[0], part[1], part[2], paper, ci, decimate))]
    return [(j, k) for j in jobs for k in KINDS if k != "signals" or j["seed0"]]


def _paper_values() -> dict:
    try:
        tables = load_paper_tables()
    except Exception:   # pragma: no cover - the shipped file is tested elsewhere
        return {}
    cols = tables["columns"]
    out = {}
    for table, names in TABLES.items():
        for name in names:
            for ctrl, row in tables[table][name].items():
                if isinstance(row, list):
                    out[name, ctrl] = {c: float(v) for c, v in zip(cols, row, strict=True)}
    return out


def _draws_limits(draws, t: np.ndarray, tmin: float, tmax: float) -> dict | None:
    """The effective thrust limits over `t` of a run with thrust effectiveness or a fault drawn."""
    if not draws:
        return None
    gain = dict(draws.get("thrust_effectiveness") or {})
    fault = draws.get("fault") or {}
    if not gain and not fault:
        return None
    out = {}
    for th, name in (("port", "thrust_port"), ("stbd", "thrust_stbd")):
        g = np.full(t.size, float(gain.get(th, 1.0)))
        if fault.get("thruster") == th and fault.get("fraction"):
            g = np.where(t >= float(fault["time"]) - 1e-9, g * (1.0 - float(fault["fraction"])), g)
        if np.all(np.abs(g - 1.0) < 1e-9):
            continue
        # delivered = clip(g * commanded, tmin, tmax), commanded within [tmin, tmax]
        out[name] = {"t": t, "hi": np.minimum(g * tmax, tmax), "lo": np.maximum(g * tmin, tmin),
                     "fault_time": float(fault["time"]) if fault.get("thruster") == th else None}
    return out or None


class FigureInput:
    """What the figures of one study keep of its runs, collected one run at a time (`add`), so that
    a study of many seeds need not keep its results: per scenario label and controller the box
    metrics (`BOX_METRICS`, 8 bytes a run each), the band columns of at most `BAND_SEEDS` logged
    runs (the lowest seeds), and seed 0's signals and draws. Whatever order the runs are added in,
    the figures are those of the runs in the order of their `order` keys (input order).

    Parameters
    ----------
    study : str
        The study's name (the figures' file-name prefix).
    """

    def __init__(self, study: str):
        self.study = study
        self.by: dict[str, dict] = {}

    def add(self, label: str, scenario, result, order: int) -> None:
        """Keep what the figures need of run `result` of `scenario` (`order`: its input index)."""
        job = self.by.get(label)
        if job is None:
            job = self.by[label] = {"scenario": (order, scenario), "metrics": {}, "logs": {}, "logged": {},
                                    "seed0": {}}
        elif order < job["scenario"][0]:
            job["scenario"] = (order, scenario)
        ctrl = scenario.controller.name
        m = job["metrics"].setdefault(ctrl, {"order": array("q"), **{k: array("d") for k, _ in BOX_METRICS}})
        m["order"].append(order)
        for k, _ in BOX_METRICS:
            m[k].append(_metric(result.metrics, k))
        if result.log is None:
            return
        job["logged"][ctrl] = job["logged"].get(ctrl, 0) + 1
        logs = job["logs"].setdefault(ctrl, {})
        key = (scenario.seed, order)
        if len(logs) < BAND_SEEDS or key < max(logs):
            logs[key] = {k: np.array(result.log[k], dtype=float) for k in BAND}   # copies: the run's log can go
            if len(logs) > BAND_SEEDS:
                del logs[max(logs)]
        if scenario.seed == 0 and order >= job["seed0"].get(ctrl, (-1,))[0]:
            job["seed0"][ctrl] = (order, {k: np.array(result.log[k], dtype=float) for k in SIGNALS}, result.draws)

    def jobs(self, paper: dict | None = None, ci: dict | None = None, decimate: bool = True) -> list[dict]:
        """The figure jobs of every label (`_job`), in order of the labels' first runs."""
        out = []
        for label, job in sorted(self.by.items(), key=lambda kv: kv[1]["scenario"][0]):
            metrics = {}
            for c, m in job["metrics"].items():
                order = np.argsort(np.frombuffer(m["order"], dtype=np.int64), kind="stable")
                metrics[c] = {k: np.frombuffer(m[k], dtype=float)[order] for k, _ in BOX_METRICS}
            flat = {"scenario": job["scenario"][1], "metrics": metrics, "logged": job["logged"],
                    "logs": {c: [logs[k] for k in sorted(logs)] for c, logs in job["logs"].items()},
                    "seed0": {c: v[1] for c, v in job["seed0"].items()},
                    "draws0": {c: v[2] for c, v in job["seed0"].items()}}
            out.append(_job(self.study, label, flat, paper or {}, ci or {}, decimate))
        return out


def _metric(metrics: dict, name: str) -> float:
    from auv_mj.experiments.statistics import metric_value

    return metric_value(metrics, name)


def _jobs(study_name, pairs, results, paper=None, ci=None, decimate: bool = True) -> list[dict]:
    data = FigureInput(study_name)
    for i, ((label, s), r) in enumerate(zip(pairs, results, strict=False)):
        data.add(label, s, r, i)
    return data.jobs(paper, ci, decimate)


def _transient_end(job: dict, duration: float) -> float:
    """End of the reaching-transient zoom [s]: 1.5 times the median reaching time over the controllers'
    runs that reached, at least 10 s, at most the horizon (a quarter of it when none reached)."""
    reach = [float(v) for ms in job["metrics"].values() for v in ms["reaching_time"]]
    reach = [v for v in reach if math.isfinite(v)]
    if not reach:
        return max(min(duration, 10.0), 0.25 * duration)
    return float(min(duration, max(10.0, 1.5 * float(np.median(reach)))))


def _job(study_name: str, label: str, job: dict, paper: dict, ci: dict, decimate: bool = True) -> dict:
    s = job["scenario"]
    path = s.make_path()
    ctrls = _order(job["metrics"])
    seed0 = job["seed0"]
    # the reference over the arc lengths the targets visited (seed 0 logs), else the horizon's
    visited = [log["s"] for log in seed0.values() if np.isfinite(log["s"]).any()]
    if visited:
        lo, hi = min(float(np.nanmin(v)) for v in visited), max(float(np.nanmax(v)) for v in visited)
    else:
        lo, hi = 0.0, s.duration * s.guidance.speed
    pad = 0.03 * max(hi - lo, 10.0)
    lo, hi = lo - pad, hi + pad
    if not path.closed:
        lo, hi = max(lo, -50.0), min(hi, path.length + 50.0)
    grid = np.linspace(lo, hi, max(int((hi - lo) / 0.5), 2))
    pt = path.at_arc_length(grid)
    ref = np.column_stack([pt.x, pt.y])
    p = s.vehicle_params()
    duration = float(max((float(np.nanmax(lg["t"])) for lg in seed0.values()), default=s.duration))
    t_tr = _transient_end(job, duration)

    # map extent and zoom boxes (on full-rate data), then the thinned tracks
    xs = [ref[:, 0]] + [lg["x"] for lg in seed0.values()]
    ys = [ref[:, 1]] + [lg["y"] for lg in seed0.values()]
    x_all, y_all = np.concatenate(xs), np.concatenate(ys)
    fin = np.isfinite(x_all) & np.isfinite(y_all)
    x_all, y_all = x_all[fin], y_all[fin]
    extent = float(max(np.ptp(x_all), np.ptp(y_all), 1.0))
    boxes = [_transient_box(seed0, path, t_tr), _zoom_box(path, grid, seed0, extent)]
    scale = 1.0 if decimate else 0.0     # 0: tolerances of zero and bins without end keep every sample
    tol = scale * extent / (4.0 * MAP_PX)
    box_tol = [scale * 2.0 * b[3] / (4.0 * ZOOM_PX) for b in boxes]
    band_px, panel_px = (BAND_PX, PANEL_PX) if decimate else (1 << 40, 1 << 40)
    tracks = {}
    for c, lg in seed0.items():
        idx = thin_track(lg["x"], lg["y"], tol, [b[1:] for b in boxes], box_tol)
        tracks[c] = {"x": lg["x"][idx], "y": lg["y"][idx]}
    same = _same_tracks(seed0, extent / MAP_PX * SAME_TRACK_PX)

    # bands over seeds: percentiles on the full-rate logs, then decimated (whole run and transient)
    bands, bands_tr = {}, {}
    nseeds = 0
    for c in ctrls:
        rows = job["logs"].get(c, [])
        if not rows:
            continue
        nseeds = max(nseeds, len(rows))
        n = min(len(r["t"]) for r in rows)
        t = rows[0]["t"][:n]
        q = {}
        series = {"x_e": [r["x_e"][:n] for r in rows], "y_e": [r["y_e"][:n] for r in rows],
                  "e_psi": [np.degrees(_wrap(r["psi"][:n] - r["psi_d"][:n])) for r in rows]}
        for name, stack in series.items():
            a = np.vstack(stack)
            with np.errstate(all="ignore"):
                q[name] = nan_percentiles(a, (5.0, 50.0, 95.0)) if np.isfinite(a).any() else \
                    np.full((3, n), np.nan)
        t1 = float(t[-1]) if t.size else 0.0
        bands[c] = {k: _band_env(t, *v, 0.0, t1, band_px) for k, v in q.items()}  # pyright: ignore[reportCallIssue]  (v: 3 rows)
        bands_tr[c] = {"y_e": _band_env(t, *q["y_e"], 0.0, t_tr, band_px)}  # pyright: ignore[reportCallIssue]

    # signals: seed 0, decimated per panel; effective thrust limits from the draws
    tmin, tmax = p.thrust_min, p.thrust_max
    signals, limits = {}, {}
    for c, lg in seed0.items():
        t = lg["t"]
        signals[c] = {k: envelope(t, lg[k], 0.0, duration, panel_px)
                      for k in ("u", "v", "r", "N", "thrust_port", "thrust_stbd")}
        lim = _draws_limits(job["draws0"].get(c), t, tmin, tmax)
        if lim:
            limits[c] = {k: {"hi": envelope(t, v["hi"], 0.0, duration, panel_px),
                             "lo": envelope(t, v["lo"], 0.0, duration, panel_px), "fault_time": v["fault_time"]}
                         for k, v in lim.items()}

    from auv_mj.experiments.statistics import bootstrap_median_ci

    values, cis, published = {}, {}, {}
    for c in ctrls:
        for m, _ in BOX_METRICS:
            v = np.array(job["metrics"][c][m], dtype=float)
            values[c, m] = v
            if (study_name, label, c, m) in ci:
                cis[c, m] = tuple(float(z) for z in ci[study_name, label, c, m])
            else:
                fin_v = v[np.isfinite(v)]
                cis[c, m] = bootstrap_median_ci(fin_v, np.random.default_rng(0)) if fin_v.size else (math.nan,) * 2
            col = PAPER_COLUMNS.get(m)
            if study_name == "paper" and col and (label, c) in paper:
                published[c, m] = paper[label, c][col]
    s0 = float(next(iter(seed0.values()))["s"][0]) if seed0 else 0.0
    p0 = path.at_arc_length(s0)
    return {"study": study_name, "label": label, "ctrls": ctrls, "ref": ref, "extent": extent,
            "tracks": tracks, "same_tracks": same, "boxes": boxes, "start_ref": (float(p0.x), float(p0.y)),
            "bands": bands, "bands_transient": bands_tr, "transient_s": t_tr, "nseeds": nseeds,
            "signals": signals, "limits": limits, "seed0": sorted(seed0), "duration": duration,
            "values": values, "cis": cis, "published": published,
            "n_runs": {c: len(job["metrics"][c]["rmse_y"]) for c in ctrls},
            "logged": max(job["logged"].values(), default=0),
            "thrust_limits": (tmin, tmax), "N_max": 2 * p.lever_arm * tmax}


def _square(xs, ys, minimum: float) -> tuple[float, float, float]:
    x, y = np.concatenate(xs), np.concatenate(ys)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    cx, cy = 0.5 * (x.min() + x.max()), 0.5 * (y.min() + y.max())
    half = max(minimum, 0.55 * max(np.ptp(x), np.ptp(y)))
    return float(cx), float(cy), float(half)


def _transient_box(seed0: dict, path, t_tr: float) -> tuple:
    """Zoom A: the tracks from the start to the end of the reaching transient, with the path there."""
    if not seed0:
        return ("A: reaching transient", 0.0, 0.0, 8.0)
    xs, ys = [], []
    for lg in seed0.values():
        m = lg["t"] <= t_tr
        xs.append(lg["x"][m])
        ys.append(lg["y"][m])
    cx, cy, half = _square(xs, ys, 4.0)
    return (f"A: reaching transient (0-{t_tr:.0f} s)", cx, cy, half)


def _zoom_box(path, grid: np.ndarray, seed0: dict, extent: float) -> tuple:
    """Zoom B: the sharpest turn of the reference on the visited arc, or, on a straight path, where the
    seed-0 tracks stray farthest from it."""
    pt = path.at_arc_length(grid)
    k = np.abs(pt.kappa)
    half = max(4.0, 0.04 * extent)
    if k.size and k.max() > 1e-4:
        i = int(np.argmax(k))
        return ("B: sharpest turn", float(pt.x[i]), float(pt.y[i]), half)
    best, where = -1.0, (float(pt.x[0]), float(pt.y[0]))
    for lg in seed0.values():
        ye = np.abs(np.nan_to_num(lg["y_e"]))
        if ye.size:
            j = int(np.argmax(ye))
            if ye[j] > best:
                best, where = float(ye[j]), (float(lg["x"][j]), float(lg["y"][j]))
    return ("B: largest cross-track error", *where, half)


def _same_tracks(seed0: dict, tol: float) -> list[list[str]]:
    """Groups of controllers whose seed-0 tracks stay within `tol` [m] of each other (sample by sample)."""
    groups: list[list[str]] = []
    for c in _order(seed0):
        for g in groups:
            a, b = seed0[g[0]], seed0[c]
            n = min(len(a["x"]), len(b["x"]))
            if n and len(a["x"]) == len(b["x"]):
                d = np.hypot(a["x"][:n] - b["x"][:n], a["y"][:n] - b["y"][:n])
                if np.all(np.isfinite(d)) and float(d.max()) <= tol:
                    g.append(c)
                    break
        else:
            groups.append([c])
    return groups


# -- drawing (worker side) -------------------------------------------------------------------------
#
# A figure is a frame (the figure, its axes and what never changes: labels, grids, aspect) and the
# job's data drawn into it (`_FILLS`). Building a frame and laying out its ticks the first time is
# about a third of drawing a figure; a worker keeps one frame per (kind, shape) in `_FRAMES` and
# reuses it for the next job of that kind: `_clear` takes the data off again, leaving the frame as
# built (the tests check that a reused frame draws the same image as a new one).

#: this process's frames by (kind, shape): (frame, the rcParams it was built under; under others a new
#: frame is built, as its ticks and texts took their style from them)
_FRAMES: dict[tuple, tuple[dict, dict]] = {}


def draw_figure(job: dict, kind: str) -> dict[str, bytes]:
    """One figure of one scenario as {file name: bytes} (PNG and PDF); {} if it has nothing to show.

    Drawn once into both formats (`auv_mj.experiments.render.png_and_pdf`), in a frame this
    process reuses from figure to figure.
    """
    import matplotlib as mpl

    from auv_mj.experiments.render import png_and_pdf

    shape = _shape(job, kind)
    if shape is None:
        return {}
    key = (kind, shape)
    frame, rc = _FRAMES.pop(key, None) or (None, None)
    if frame is None or rc is None or rc != mpl.rcParams:
        frame, rc = _FRAMES_BUILD[kind](shape), mpl.rcParams.copy()   # (not dict(): resolves the backend)
    _FILLS[kind](frame, job)
    png, pdf = png_and_pdf(frame["fig"], DPI)
    _clear(frame["fig"])
    _FRAMES[key] = (frame, rc)      # only a frame drawn and cleared without an error goes back
    stem = f"{job['study']}_{job['label'].replace('/', '_')}_{kind}"
    return {f"{stem}.png": png, f"{stem}.pdf": pdf}


def draw_scenario(job: dict) -> dict[str, bytes]:
    """The three figures of one scenario (`draw_figure` of each kind)."""
    files = {}
    for kind in KINDS:
        files.update(draw_figure(job, kind))
    return files


def build_figure(job: dict, kind: str):
    """A new matplotlib Figure of one kind (``tracks``, ``signals``, ``metrics``), or None.

    Every artist showing a controller's data has ``gid = "ctrl:<name>"``; zoom axes have
    ``gid = "zoom"`` (they show part of the data by design); the tests check the rest lies inside.
    """
    shape = _shape(job, kind)
    if shape is None:
        return None
    frame = _FRAMES_BUILD[kind](shape)
    _FILLS[kind](frame, job)
    return frame["fig"]


def _shape(job: dict, kind: str):
    """What a frame of `kind` for `job` depends on (None: the job has no such figure)."""
    if kind == "tracks":
        return len(job["boxes"])
    if kind == "signals":
        return len(_signal_ctrls(job)) or None
    if kind == "metrics":
        return len(BOX_METRICS)
    raise ValueError(f"figure kind must be one of {KINDS} (got {kind!r})")


def _new_figure(size):
    """A figure on an Agg canvas, outside pyplot (a worker's frames are not pyplot's to keep)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _no_label_layout(axes) -> None:
    """Fixed positions for the axis labels that are empty: matplotlib would otherwise place each by
    the tick labels' extents on every draw, for nothing (a tenth of drawing the signals and the
    metrics figures)."""
    for ax in axes:
        for axis in (ax.xaxis, ax.yaxis):
            if not axis.get_label_text():
                axis.set_label_coords(0.5, 0.5)


def _clear(fig) -> None:
    """Take what a fill drew off the frame `fig`, leaving it as built: artists, legends, titles,
    the data limits, scales and tick locators, view limits (0-1, autoscaled) and the colour cycle."""
    for ax in fig.axes:
        for container in list(ax.containers):
            container.remove()
        for group in (ax.lines, ax.patches, ax.collections, ax.texts, ax.images, ax.tables, ax.artists):
            for artist in list(group):
                artist.remove()
        if ax.legend_ is not None:
            ax.legend_.remove()
        for loc in ("center", "left", "right"):
            ax.set_title("", loc=loc)
        for axis, set_scale in ((ax.xaxis, ax.set_xscale), (ax.yaxis, ax.set_yscale)):
            if axis.get_scale() != "linear" or not (axis.isDefault_majloc and axis.isDefault_majfmt):
                set_scale("linear")      # also restores the default locators and formatters
        ax.relim()
        ax.set_prop_cycle(None)
    # limits once per group of shared axes (setting one sets them all)
    seen = set()
    for ax in fig.axes:
        for name, shared, set_lim in (("x", ax.get_shared_x_axes(), ax.set_xlim),
                                      ("y", ax.get_shared_y_axes(), ax.set_ylim)):
            group = (name, frozenset(map(id, shared.get_siblings(ax))))
            if group not in seen:
                seen.add(group)
                set_lim(0.0, 1.0, auto=True)


def _band(ax, b, c, label=None):
    if b["t"].size:
        ax.fill_between(b["t"], b["lo"], b["hi"], color=c, alpha=0.18, lw=0, rasterized=True)
    if b["tm"].size:
        ax.plot(b["tm"], b["med"], color=c, lw=1.0, label=label, rasterized=b["tm"].size > 2000)


def _tag(artists, ctrl: str):
    for a in artists if isinstance(artists, (list, tuple)) else [artists]:
        a.set_gid(f"ctrl:{ctrl}")


def _tracks_frame(nboxes: int) -> dict:
    from matplotlib.gridspec import GridSpec

    fig = _new_figure(TRACKS_SIZE)
    gs = GridSpec(4, 3, figure=fig, width_ratios=(0.62, 0.62, 1.0), height_ratios=(1, 1, 1, 1.25), hspace=0.55,
                  wspace=0.3, left=0.05, right=0.985, bottom=0.06, top=0.95)
    ax = fig.add_subplot(gs[:3, :2])
    ax.margins(0.05)
    ax.set_aspect("equal", adjustable="datalim")   # the limits follow the data (all of it drawn)
    ax.set(xlabel="x [m]", ylabel="y [m]")
    ax.grid(alpha=0.3)
    zooms = []
    for k in range(nboxes):
        z = fig.add_subplot(gs[3, k])
        z.set_gid("zoom")
        z.set_aspect("equal", adjustable="box")
        z.set_xlabel("x [m]", fontsize=8)
        z.set_ylabel("y [m]", fontsize=8)
        z.tick_params(labelsize=7)
        z.grid(alpha=0.3)
        zooms.append(z)
    axes = [fig.add_subplot(gs[i, 2]) for i in range(4)]
    axes[0].set(ylabel="x_e [m]")
    axes[1].set(ylabel="y_e [m]")
    axes[2].set(ylabel="heading error [deg]", xlabel="t [s]")
    axes[3].set(ylabel="y_e [m]", xlabel="t [s]")
    axes[3].set_gid("zoom")
    for a in axes:
        a.grid(alpha=0.3)
    _no_label_layout(fig.axes)
    return {"fig": fig, "map": ax, "zooms": zooms, "errors": axes}


def _tracks(frame: dict, job: dict) -> None:
    from matplotlib.patches import Rectangle

    ctrls = job["ctrls"]
    ax, axes = frame["map"], frame["errors"]
    ref = job["ref"]
    ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1.0, label="reference path")
    groups = job["same_tracks"] or [[c] for c in job["tracks"]]
    for k, g in enumerate(groups):   # wider lines first: a track drawn over another leaves its edges visible
        c = g[0]
        tr = job["tracks"][c]
        label = c if len(g) == 1 else f"{', '.join(g)} (one track at this scale: see the zooms, errors)"
        lines = ax.plot(tr["x"], tr["y"], color=color(c, ctrls) if len(g) == 1 else "0.25",
                        lw=max(2.4 - 0.55 * k, 0.8) if len(groups) > 1 else 1.0, label=label)
        for member in g:
            _tag(lines, member)
    for _, cx, cy, half in job["boxes"]:   # the zoom boxes are inside the map
        ax.update_datalim([(cx - half, cy - half), (cx + half, cy + half)])
    ax.set_title(f"{job['label']}: tracks (seed 0)")
    ax.legend(loc="best", fontsize=8, framealpha=0.9)
    for (title, cx, cy, half), z in zip(job["boxes"], frame["zooms"], strict=True):
        ax.add_patch(Rectangle((cx - half, cy - half), 2 * half, 2 * half, fill=False, ec="0.3", lw=0.9, ls="-",
                               clip_on=True, zorder=5))
        ax.annotate(title.split(":")[0], (cx - half, cy + half), fontsize=9, color="0.2", weight="bold",
                    ha="left", va="bottom", annotation_clip=True)
        z.plot(ref[:, 0], ref[:, 1], "k--", lw=0.8)
        for c in ctrls:
            tr = job["tracks"].get(c)
            if tr is not None:
                _tag(z.plot(tr["x"], tr["y"], color=color(c, ctrls), lw=0.9), c)
        z.set_xlim(cx - half, cx + half)
        z.set_ylim(cy - half, cy + half)
        z.set_title(f"zoom {title}", fontsize=9)
    for c in ctrls:
        b = job["bands"].get(c)
        if b is None:
            continue
        col = color(c, ctrls)
        for a, key in zip(axes[:3], ("x_e", "y_e", "e_psi"), strict=True):
            _band(a, b[key], col, c if key == "x_e" else None)
            _tag(a.collections[-1:] + a.lines[-1:], c)
        _band(axes[3], job["bands_transient"][c]["y_e"], col)
        _tag(axes[3].collections[-1:] + axes[3].lines[-1:], c)
    n = job["nseeds"]
    title = f"median and 5-95 % band over {n} seeds" if n > 1 else \
        "seed 0 (logged); the statistics over all seeds are in stats.csv"
    if job.get("logged", n) > n > 1:
        title = f"median and 5-95 % band over the first {n} of {job['logged']} logged seeds"
    axes[0].set_title(title)
    axes[3].set_xlim(0.0, job["transient_s"])
    axes[3].set_title(f"zoom: y_e during the reaching transient (0-{job['transient_s']:.0f} s)", fontsize=9)
    axes[0].legend(ncol=4, fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 1.12), frameon=False)


SIGNAL_ROWS = (("u", "u [m/s]"), ("v", "v [m/s]"), ("r", "r [rad/s]"), ("N", "N command [N m]"),
               ("thrust_port", "port thrust [N]"), ("thrust_stbd", "stbd thrust [N]"))


def _signal_ctrls(job: dict) -> list[str]:
    return [c for c in job["ctrls"] if c in job["signals"]]


def _signals_frame(ncols: int) -> dict:
    fig = _new_figure((SIGNALS_WIDTH * ncols + 1.0, SIGNALS_HEIGHT))
    # not matplotlib-shared axes (every view-limit lookup of a shared axes visits all its siblings: 16 %
    # of drawing this figure): `_share_limits` gives every panel the time span of all of them and
    # every row its value range, as sharex=True, sharey="row" would; only the outer tick labels
    axes = fig.subplots(len(SIGNAL_ROWS), ncols, squeeze=False)
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.08, top=0.93, hspace=0.12, wspace=0.06)
    for a in axes.flat:
        a.label_outer()
    for i, (_, lab) in enumerate(SIGNAL_ROWS):
        axes[i, 0].set_ylabel(lab)
        for a in axes[i]:
            a.grid(alpha=0.3)
    for a in axes[-1]:
        a.set_xlabel("t [s]")
    _no_label_layout(fig.axes)
    return {"fig": fig, "axes": axes}


def _signals(frame: dict, job: dict) -> None:
    fig, axes = frame["fig"], frame["axes"]
    ctrls = _signal_ctrls(job)
    tmin, tmax = job["thrust_limits"]
    nmax = job["N_max"]
    fault_drawn = False
    for j, c in enumerate(ctrls):
        col = color(c, ctrls)
        sig = job["signals"][c]
        for i, (key, _) in enumerate(SIGNAL_ROWS):
            a = axes[i, j]
            t, v = sig[key]
            _tag(a.plot(t, v, color=col, lw=0.6, rasterized=t.size > 1000), c)
            if key == "N":
                for lim in (-nmax, nmax):
                    a.axhline(lim, color="k", ls=":", lw=0.8)
            if key.startswith("thrust"):
                for lim in (tmin, tmax):
                    a.axhline(lim, color="k", ls=":", lw=0.8)
                eff = job["limits"].get(c, {}).get(key)
                if eff is not None:
                    a.plot(*eff["hi"], color="m", ls="--", lw=1.0)
                    a.plot(*eff["lo"], color="m", ls="--", lw=1.0)
                    if eff["fault_time"] is not None:
                        a.axvline(eff["fault_time"], color="m", ls=":", lw=0.8)
                    fault_drawn = True
        axes[0, j].set_title(c, color=col, fontsize=11, weight="bold")
    _share_limits(axes)
    # the limits in view, and every command (a law's command may exceed what the thrusters deliver)
    n_lo = min([-nmax] + [float(np.min(job["signals"][c]["N"][1])) for c in ctrls if job["signals"][c]["N"][1].size])
    n_hi = max([nmax] + [float(np.max(job["signals"][c]["N"][1])) for c in ctrls if job["signals"][c]["N"][1].size])
    for a in axes[3]:
        a.set_ylim(n_lo - 0.08 * (n_hi - n_lo) / 2, n_hi + 0.08 * (n_hi - n_lo) / 2)
    for a in (*axes[4], *axes[5]):
        a.set_ylim(1.08 * tmin, 1.08 * tmax)
    note = ("dotted: rated limits (N: +-2 b T_max); dashed magenta: the effective thrust limit of the run "
            "(rated x drawn effectiveness x (1 - fault), from the fault time, dotted magenta)") if fault_drawn \
        else "dotted: rated limits (N: +-2 b T_max)"
    fig.suptitle(f"{job['label']}: velocities, yaw moment and delivered thrusts, one column per controller "
                 f"(seed 0)\n{note}", fontsize=10)


def _share_limits(axes) -> None:
    """Extend the data limits of every panel of `axes` (rows x columns) to those of all panels in
    time and of its row in value, so that each autoscales to the limits shared axes would have."""
    def span(boxes, which):
        v = np.array([getattr(b, which) for b in boxes], float).ravel()
        v = v[np.isfinite(v)]
        return (float(v.min()), float(v.max())) if v.size else None

    t = span([a.dataLim for a in axes.flat], "intervalx")
    for row in axes:
        y = span([a.dataLim for a in row], "intervaly")
        if t is not None and y is not None:
            for a in row:
                a.update_datalim([(t[0], y[0]), (t[1], y[1])])


def _boxes_frame(npanels: int) -> dict:
    fig = _new_figure((15, 4.4))
    axes = fig.subplots(1, npanels)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.2, top=0.8, wspace=0.32)
    for a in axes:
        a.grid(alpha=0.3, axis="y", which="both")
    _no_label_layout(axes)
    return {"fig": fig, "axes": list(axes)}


def _boxes(frame: dict, job: dict) -> None:
    fig = frame["fig"]
    ctrls = job["ctrls"]
    any_paper = False
    for a, (m, lab) in zip(frame["axes"], BOX_METRICS, strict=True):
        data = [job["values"][c, m] for c in ctrls]
        fin = [v[np.isfinite(v)] for v in data]
        allv = np.concatenate(fin) if fin else np.zeros(0)
        pub = [job["published"].get((c, m)) for c in ctrls]
        extra = [p for p in pub if p is not None]
        # log when the controllers' medians (and the published values) span orders of magnitude; a single
        # outlier does not: the linear axis is clipped instead
        span_v = np.array([float(np.median(v)) for v in fin if v.size] + extra, float)
        log = bool(span_v.size and allv.size and np.all(allv > 0) and np.all(span_v > 0)
                   and span_v.max() / span_v.min() > LOG_SPAN)
        clip_hi = math.inf
        if not log and allv.size:
            q1, q3 = np.quantile(allv, [0.25, 0.75])
            clip_hi = float(q3 + CLIP_IQR * max(q3 - q1, 1e-12 * max(abs(q3), 1.0)))
            if allv.max() <= clip_hi:
                clip_hi = math.inf
        shown = [v[v <= clip_hi] for v in fin]
        positions = np.arange(1, len(ctrls) + 1)
        keep = [k for k, v in enumerate(shown) if v.size]
        if keep:
            bp = a.boxplot([shown[k] for k in keep], positions=positions[keep], patch_artist=True, widths=0.55,
                           showfliers=True, flierprops={"markersize": 4})
            for k, patch in zip(keep, bp["boxes"], strict=True):
                patch.set_facecolor(color(ctrls[k], ctrls))
                patch.set_alpha(0.45)
            for name in ("boxes", "medians", "fliers"):
                for k, art in zip(keep, bp[name], strict=True):
                    _tag(art, ctrls[k])
            for name in ("whiskers", "caps"):
                for i, art in enumerate(bp[name]):
                    _tag(art, ctrls[keep[i // 2]])
        if log:
            a.set_yscale("log")
        lo_data = min([float(v.min()) for v in shown if v.size] + extra, default=0.0)
        hi_data = max([float(v.max()) for v in shown if v.size] + extra, default=1.0)
        # the medians' 95 % CIs (black bars) and the published values (black crosses)
        for k, c in enumerate(ctrls):
            lo_ci, hi_ci = job["cis"][c, m]
            if math.isfinite(lo_ci) and math.isfinite(hi_ci) and hi_ci <= clip_hi:
                _tag(a.errorbar([positions[k] + 0.36], [0.5 * (lo_ci + hi_ci)], yerr=[[0.5 * (hi_ci - lo_ci)]],
                                fmt="none", ecolor="k", elinewidth=2.0, capsize=3).lines[2][0], c)
                lo_data, hi_data = min(lo_data, lo_ci), max(hi_data, hi_ci)
            if pub[k] is not None:
                a.plot([positions[k]], [pub[k]], marker="x", color="k", ms=8, mew=2, ls="none")
                any_paper = True
        if log:
            a.set_ylim(lo_data / 1.5, hi_data * 1.5)
        else:
            span = max(hi_data - lo_data, 1e-9 * max(abs(hi_data), 1.0), 1e-12)
            a.set_ylim(lo_data - 0.08 * span, hi_data + 0.12 * span)
        # runs beyond the clip, marked at the top edge (inside) with their count and largest value
        if any((v > clip_hi).any() for v in fin):
            lo_y, hi_y = a.get_ylim()
            a.set_ylim(lo_y, hi_y + 0.18 * (hi_y - lo_y))
        top = a.get_ylim()[1] - 0.03 * (a.get_ylim()[1] - a.get_ylim()[0])
        for k, (c, v) in enumerate(zip(ctrls, fin, strict=True)):
            over = v[v > clip_hi]
            if over.size:
                _tag(a.plot([positions[k]], [top], marker="^", color=color(c, ctrls), ms=9, ls="none"), c)
                a.annotate(f"{over.size} beyond the clip\n(max {over.max():.3g})", (positions[k], top), fontsize=7,
                           ha="left", va="center", xytext=(7, -2), textcoords="offset points")
        ticks = []
        for c, v in zip(ctrls, data, strict=True):
            missing = int(np.sum(~np.isfinite(v)))
            what = "never reached" if m == "reaching_time" else "diverged"
            ticks.append(f"{c}\nn={int(np.isfinite(v).sum())}" + (f"\n{missing} {what}" if missing else ""))
        a.set_xticks(positions, ticks, fontsize=8)
        a.set_xlim(0.4, len(ctrls) + 0.75)
        scale = "log axis" if log else (f"clipped at Q3 + {CLIP_IQR:g} IQR" if math.isfinite(clip_hi) else "linear")
        a.set_title(f"{lab}\n({scale})", fontsize=9)
    n = max(job["n_runs"].values(), default=0)
    legend = "box: quartiles, whiskers 1.5 IQR; black bar: 95 % CI of the median"
    if any_paper:
        legend += "; x: the paper's published value (Tables 1-2; only the ranking is comparable)"
    fig.suptitle(f"{job['label']}: metrics across {n} seeds\n{legend}", fontsize=10)


_FRAMES_BUILD = {"tracks": _tracks_frame, "signals": _signals_frame, "metrics": _boxes_frame}
_FILLS = {"tracks": _tracks, "signals": _signals, "metrics": _boxes}
