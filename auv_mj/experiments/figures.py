"""Figures of a study, per scenario (PNG and PDF, one colour per controller everywhere).

``<scenario>_tracks``
    The path with the seed-0 track of every controller and two zoomed insets (the start, and the
    sharpest turn the reference passes); x_e and y_e against time and the wrapped heading error
    wrap(psi - psi_d), each as the median over the logged seeds with a 5-95 % band.
``<scenario>_signals``
    Seed 0 of every controller: u, v, r; the yaw moment N with its limit +-2 b T_max; both
    applied thrusts with the thruster limits.
``<scenario>_metrics``
    Box plots across seeds by controller of RMSE y_e, RMSE x_e, the reaching time and the control
    total variation (diverged and never-reached runs counted in the titles).

Figures are drawn in worker processes (the study's executor) and written here atomically.
"""

from __future__ import annotations

import io
from collections import defaultdict
from pathlib import Path

import numpy as np

from auv_mj.batch.executors import Pool, map_ordered, running
from auv_mj.io import atomic_files

__all__ = ["COLORS", "color", "write_study_figures", "draw_scenario", "draw_figure", "KINDS"]

COLORS = {"pd": "#1f77b4", "smc": "#ff7f0e", "tsmc": "#2ca02c", "sta-sosmc": "#d62728"}
_EXTRA = ("#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
SIGNALS = ("t", "x", "y", "psi", "psi_d", "u", "v", "r", "N", "thrust_port", "thrust_stbd", "x_e", "y_e", "s")
BAND = ("t", "x_e", "y_e", "psi", "psi_d")
BOX_METRICS = (("rmse_y", "RMSE y_e [m]"), ("rmse_x", "RMSE x_e [m]"), ("reaching_time", "reaching time [s]"),
               ("control_tv", "control TV [N m]"))


def color(ctrl: str, order: list[str] | None = None) -> str:
    if ctrl in COLORS:
        return COLORS[ctrl]
    order = order or []
    return _EXTRA[(order.index(ctrl) if ctrl in order else len(ctrl)) % len(_EXTRA)]


def _wrap(a):
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def write_study_figures(out: Path, parts, executor: str | Pool = "serial") -> list[Path]:
    """Draw the figures of every scenario into ``out/figures``; returns the files.

    `parts` is a list of (study name, [(label, scenario)], results); `executor` a spec or a running
    pool (`auv_mj.batch.executors.running`): the scenarios are drawn in parallel.
    """
    jobs = [j for name, pairs, results in parts for j in _jobs(name, pairs, results)]
    tasks = [(kind, job) for job in jobs for kind in KINDS]   # one figure per task: balanced over the workers
    with running(executor) as pool:
        parts = map_ordered(draw_figure, tasks, pool, desc=None)
    written = []
    figdir = Path(out) / "figures"
    for files in parts:
        for name, data in files.items():
            written.append(atomic_files.atomic_write_bytes(figdir / name, data))
    return written


def _jobs(study_name, pairs, results) -> list[dict]:
    by: dict[str, dict] = defaultdict(lambda: {"logs": defaultdict(list), "metrics": defaultdict(list),
                                               "seed0": {}, "scenario": None})
    for (label, s), r in zip(pairs, results, strict=False):
        job = by[label]
        ctrl = s.controller.name
        job["scenario"] = job["scenario"] or s
        job["metrics"][ctrl].append(r.metrics)
        if r.log is not None:
            job["logs"][ctrl].append({k: r.log[k] for k in BAND})
            if s.seed == 0:
                job["seed0"][ctrl] = {k: r.log[k] for k in SIGNALS}
    jobs = []
    for label, job in by.items():
        s = job["scenario"]
        path = s.make_path()
        # the reference over the arc lengths the targets visited (seed 0 logs), else the horizon's
        visited = [log["s"] for log in job["seed0"].values() if len(log["s"])]
        if visited:
            lo, hi = min(float(v.min()) for v in visited), max(float(v.max()) for v in visited)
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
        s0 = float(next(iter(job["seed0"].values()))["s"][0]) if job["seed0"] else 0.0
        p0 = path.at_arc_length(s0)
        jobs.append({"study": study_name, "label": label, "ref": ref, "logs": dict(job["logs"]),
                     "start_ref": (float(p0.x), float(p0.y)),
                     "seed0": job["seed0"], "metrics": dict(job["metrics"]),
                     "kappa": _zoom_point(path, grid, job["seed0"]),
                     "thrust_limits": (p.thrust_min, p.thrust_max), "N_max": 2 * p.lever_arm * p.thrust_max})
    return jobs


def _zoom_point(path, grid: np.ndarray, seed0: dict) -> tuple[str, float, float]:
    """The second zoom: the sharpest turn of the reference on the visited arc, or, on a straight
    path, where the seed-0 tracks stray farthest from it."""
    pt = path.at_arc_length(grid)
    k = np.abs(pt.kappa)
    if k.size and k.max() > 1e-4:
        i = int(np.argmax(k))
        return "sharpest turn", float(pt.x[i]), float(pt.y[i])
    best, where = -1.0, (float(pt.x[0]), float(pt.y[0]))
    for log in seed0.values():
        if len(log["y_e"]):
            j = int(np.argmax(np.abs(log["y_e"])))
            if abs(log["y_e"][j]) > best:
                best, where = abs(float(log["y_e"][j])), (float(log["x"][j]), float(log["y"][j]))
    return "largest cross-track error", *where


KINDS = ("tracks", "signals", "metrics")


def draw_scenario(job: dict) -> dict[str, bytes]:
    """The three figures of one scenario as {file name: bytes} (PNG and PDF)."""
    files = {}
    for kind in KINDS:
        files.update(draw_figure((kind, job)))
    return files


def draw_figure(task: tuple[str, dict]) -> dict[str, bytes]:
    """One figure (`task` = (kind in `KINDS`, scenario job)) as {file name: bytes} (PNG and PDF); a
    top-level function of picklable data, so that a pool's workers draw the figures in parallel."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kind, job = task
    stem = f"{job['study']}_{job['label'].replace('/', '_')}"
    files = {}
    ctrls = sorted(set(job["metrics"]), key=lambda c: list(COLORS).index(c) if c in COLORS else 99)
    draw = {"tracks": _tracks, "signals": _signals, "metrics": _boxes}[kind]
    for fig in (draw(plt, job, ctrls),):
        if fig is None:
            continue
        for fmt in ("png", "pdf"):
            buf = io.BytesIO()
            fig.savefig(buf, format=fmt, dpi=100)
            files[f"{stem}_{kind}.{fmt}"] = buf.getvalue()
        plt.close(fig)
    return files


def _band(ax, t, rows, c, label):
    a = np.vstack(rows)
    lo, med, hi = np.nanpercentile(a, [5, 50, 95], axis=0)
    ax.fill_between(t, lo, hi, color=c, alpha=0.18, lw=0)
    ax.plot(t, med, color=c, lw=1.0, label=label)


def _tracks(plt, job, ctrls):
    from matplotlib.gridspec import GridSpec

    fig = plt.figure(figsize=(14, 8))
    gs = GridSpec(3, 3, figure=fig, width_ratios=(0.6, 0.6, 1.0), hspace=0.4, wspace=0.28, left=0.05,
                  right=0.985, bottom=0.07, top=0.95)
    ax = fig.add_subplot(gs[:2, :2])
    ref = job["ref"]
    ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1.0, label="reference path")
    xs, ys = [ref[:, 0]], [ref[:, 1]]
    for c in ctrls:
        log = job["seed0"].get(c)
        if log is not None:
            ax.plot(log["x"], log["y"], color=color(c, ctrls), lw=1.0, label=c)
            xs.append(log["x"])
            ys.append(log["y"])
    x, y = np.concatenate(xs), np.concatenate(ys)
    pad = 0.05 * max(np.ptp(x), np.ptp(y), 1.0)
    ax.set_xlim(x.min() - pad, x.max() + pad)
    ax.set_ylim(y.min() - pad, y.max() + pad)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x [m]", ylabel="y [m]", title=f"{job['label']}: tracks (seed 0)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    # zooms: the start and the sharpest turn of the reference
    starts = [(float(job["seed0"][c]["x"][0]), float(job["seed0"][c]["y"][0])) for c in ctrls if c in job["seed0"]]
    rx, ry = job["start_ref"]   # the reference point at the start
    half0 = max([8.0] + [1.2 * np.hypot(px - rx, py - ry) for px, py in starts])
    cx0 = np.mean([p[0] for p in starts] + [rx])
    cy0 = np.mean([p[1] for p in starts] + [ry])
    for k, (title, cx, cy, half) in enumerate((("start", cx0, cy0, half0), (*job["kappa"], 4.0))):
        z = fig.add_subplot(gs[2, k])
        z.plot(ref[:, 0], ref[:, 1], "k--", lw=0.8)
        for c in ctrls:
            log = job["seed0"].get(c)
            if log is not None:
                z.plot(log["x"], log["y"], color=color(c, ctrls), lw=0.9)
        z.set_xlim(cx - half, cx + half)
        z.set_ylim(cy - half, cy + half)
        z.set_aspect("equal", adjustable="box")
        z.set_title(f"zoom: {title}", fontsize=9)
        z.tick_params(labelsize=7)
        z.grid(alpha=0.3)
        ax.indicate_inset([cx - half, cy - half, 2 * half, 2 * half], inset_ax=None, edgecolor="0.3")
        right = cx > 0.5 * (x.min() + x.max())
        ax.annotate(title, (cx + half if not right else cx - half, cy + half), fontsize=7, color="0.3",
                    ha="right" if right else "left", va="bottom")
    axes = [fig.add_subplot(gs[i, 2]) for i in range(3)]
    for c in ctrls:
        rows = job["logs"].get(c, [])
        if not rows:
            continue
        n = min(len(r["t"]) for r in rows)
        t = rows[0]["t"][:n]
        col = color(c, ctrls)
        _band(axes[0], t, [r["x_e"][:n] for r in rows], col, c)
        _band(axes[1], t, [r["y_e"][:n] for r in rows], col, c)
        _band(axes[2], t, [np.degrees(_wrap(r["psi"][:n] - r["psi_d"][:n])) for r in rows], col, c)
    nseeds = max((len(v) for v in job["logs"].values()), default=0)
    axes[0].set(ylabel="x_e [m]", title=f"median and 5-95 % band over {nseeds} seeds" if nseeds > 1
                else "seed 0 (logged); the statistics over all seeds are in stats.csv")
    axes[1].set(ylabel="y_e [m]")
    axes[2].set(ylabel="heading error [deg]", xlabel="t [s]")
    for a in axes:
        a.grid(alpha=0.3)
    axes[0].legend(ncol=4, fontsize=8, loc="upper right")
    return fig


def _signals(plt, job, ctrls):
    if not job["seed0"]:
        return None
    fig, axes = plt.subplots(6, 1, figsize=(11, 12), sharex=True)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.05, top=0.96, hspace=0.12)
    tmin, tmax = job["thrust_limits"]
    for c in ctrls:
        log = job["seed0"].get(c)
        if log is None:
            continue
        col, t = color(c, ctrls), log["t"]
        axes[0].plot(t, log["u"], color=col, lw=0.8, label=c)
        axes[1].plot(t, log["v"], color=col, lw=0.8)
        axes[2].plot(t, log["r"], color=col, lw=0.8)
        axes[3].plot(t, log["N"], color=col, lw=0.6)
        axes[4].plot(t, log["thrust_port"], color=col, lw=0.6)
        axes[5].plot(t, log["thrust_stbd"], color=col, lw=0.6)
    for a, lim in ((axes[3], job["N_max"]),):
        for v in (-lim, lim):
            a.axhline(v, color="k", ls=":", lw=0.8)
    for a in axes[4:]:
        for v in (tmin, tmax):
            a.axhline(v, color="k", ls=":", lw=0.8)
        a.set_ylim(1.08 * tmin, 1.08 * tmax)
    axes[3].set_ylim(-1.08 * job["N_max"], 1.08 * job["N_max"])
    labels = ("u [m/s]", "v [m/s]", "r [rad/s]", "N command [N m]", "port thrust [N]", "stbd thrust [N]")
    for a, lab in zip(axes, labels, strict=False):
        a.set_ylabel(lab)
        a.grid(alpha=0.3)
    axes[0].set_title(f"{job['label']}: velocities, yaw moment and thrusts (seed 0; dotted: limits)")
    axes[0].legend(ncol=4, fontsize=8)
    axes[-1].set_xlabel("t [s]")
    return fig


def _boxes(plt, job, ctrls):
    from auv_mj.experiments.statistics import metric_value

    fig, axes = plt.subplots(1, len(BOX_METRICS), figsize=(14, 4.2))
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.2, top=0.85, wspace=0.3)
    for a, (m, lab) in zip(axes, BOX_METRICS, strict=False):
        data, never = [], 0
        for c in ctrls:
            v = np.array([metric_value(x, m) for x in job["metrics"][c]], dtype=float)
            never += int(np.sum(~np.isfinite(v)))
            data.append(v[np.isfinite(v)])
        bp = a.boxplot(data, patch_artist=True, widths=0.6)
        for patch, c in zip(bp["boxes"], ctrls, strict=False):
            patch.set_facecolor(color(c, ctrls))
            patch.set_alpha(0.5)
        a.set_xticks(range(1, len(ctrls) + 1), ctrls, rotation=20)
        what = "never reached" if m == "reaching_time" else "diverged"
        a.set_title(lab + (f" ({never} {what})" if never else ""), fontsize=9)
        a.grid(alpha=0.3, axis="y")
    n = max(len(v) for v in job["metrics"].values())
    fig.suptitle(f"{job['label']}: metrics across {n} seeds")
    return fig
