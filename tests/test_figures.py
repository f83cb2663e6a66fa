"""Study figures: every figure kind drawn from a small real study shows every controller's data inside
its axes, figures drawn from the decimated logs match the full-rate ones within a plotted pixel, the
one-draw PNG and PDF match savefig's, and a reused frame draws what a new figure does."""

from __future__ import annotations

import io
import math
import re
import zlib
from dataclasses import replace

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.collections import Collection
from matplotlib.lines import Line2D

from auv_mj.batch import runs
from auv_mj.experiments import figures, render, reproduce

CTRLS = list(reproduce.CONTROLLERS)


@pytest.fixture(scope="module")
def parts():
    """Part (a) on paper-ellipse and the robust reach case (thruster fault drawn), 4 controllers x 2 seeds."""
    cfg = replace(reproduce.SMOKE, seeds=2, paper_seeds=2, horizon=100.0, paper_horizon=40.0, record_seeds=2)
    gains = reproduce.tuned.load_gains(None)
    pa = [p for p in reproduce.paper_scenarios(cfg, gains, []) if p[0] == "paper-ellipse"]
    rb = [p for p in reproduce.robust_scenarios(cfg, gains, []) if p[0] == "sinusoid/PF/reach"]
    ra = runs.run_many([s for _, s in pa], plant="analytic", executor="serial", record=True)
    rr = runs.run_many([s for _, s in rb], plant="analytic", executor="serial", record=True)
    return [("paper", pa, ra), ("robust", rb, rr)]


def _points(artist) -> np.ndarray:
    """Display coordinates of the data an artist draws (N, 2)."""
    if isinstance(artist, Line2D):
        xy = np.asarray(artist.get_xydata(), float)
        return artist.get_transform().transform(xy[np.isfinite(xy).all(axis=1)])
    if isinstance(artist, Collection):
        pts = [artist.get_transform().transform(p.vertices) for p in artist.get_paths() if len(p.vertices)]
        return np.vstack(pts) if pts else np.zeros((0, 2))
    return np.zeros((0, 2))


def _controller_artists(fig):
    for ax in fig.axes:
        for art in [*ax.lines, *ax.collections, *ax.patches]:
            gid = art.get_gid() or ""
            if gid.startswith("ctrl:"):
                yield ax, gid[5:], art


@pytest.mark.parametrize("kind", figures.KINDS)
def test_every_controller_is_drawn_inside_the_axes(parts, kind):
    tasks = [(j, k) for j, k in figures.figure_jobs(parts) if k == kind]
    assert {j["label"] for j, _ in tasks} == {"paper-ellipse", "sinusoid/PF/reach"}
    for job, _ in tasks:
        fig = figures.build_figure(job, kind)
        fig.canvas.draw()
        seen_inside, seen_zoom = set(), set()
        for ax, ctrl, art in _controller_artists(fig):
            pts = _points(art)
            if not len(pts):
                continue
            box = ax.get_window_extent()
            inside = ((pts[:, 0] >= box.x0 - 1) & (pts[:, 0] <= box.x1 + 1)
                      & (pts[:, 1] >= box.y0 - 1) & (pts[:, 1] <= box.y1 + 1))
            if ax.get_gid() == "zoom":       # a zoom shows part of the data by design: some of it
                if inside.any():
                    seen_zoom.add(ctrl)
                continue
            assert inside.all(), (job["label"], kind, ctrl, ax.get_title(), pts[~inside][:3], box)
            seen_inside.add(ctrl)
        assert seen_inside == set(CTRLS), (job["label"], kind, seen_inside)
        if kind == "tracks":
            assert seen_zoom == set(CTRLS)
        plt.close(fig)


def test_the_metrics_figure_draws_cis_published_values_and_counts(parts):
    job = next(j for j, k in figures.figure_jobs(parts) if k == "metrics" and j["study"] == "paper")
    fig = figures.build_figure(job, "metrics")
    ax = fig.axes[0]                                    # RMSE y_e: ours ~0.05 m, the paper's 1.3-3.4 m
    assert ax.get_yscale() == "log" and "log axis" in ax.get_title()
    crosses = [ln for ln in ax.lines if ln.get_marker() == "x"]
    published = sorted(float(ln.get_ydata()[0]) for ln in crosses)
    assert published == sorted(figures._paper_values()["paper-ellipse", c]["rmse_y"] for c in CTRLS)
    labels = [t.get_text() for t in ax.get_xticklabels()]
    assert all(lab.startswith(c) and "n=2" in lab for lab, c in zip(labels, CTRLS, strict=True))
    assert "95 % CI of the median" in fig._suptitle.get_text()
    plt.close(fig)


def test_a_single_outlier_is_clipped_and_marked():
    job = {"label": "x", "ctrls": ["pd", "smc"], "n_runs": {"pd": 8, "smc": 8}, "published": {},
           "values": {}, "cis": {}}
    rng = np.random.default_rng(1)
    for c in job["ctrls"]:
        for m, _ in figures.BOX_METRICS:
            v = 1.0 + 0.1 * rng.standard_normal(8)
            if c == "pd" and m == "rmse_y":
                v[3] = 32.0                                 # the 32 m PD run
            if c == "smc" and m == "reaching_time":
                v[:3] = math.inf                            # never reached
            job["values"][c, m] = v
            job["cis"][c, m] = (0.95, 1.05)
    fig = figures.build_figure(job, "metrics")
    ax = fig.axes[0]
    assert ax.get_yscale() == "linear" and ax.get_ylim()[1] < 3.0    # the boxes are not squashed
    marks = [ln for ln in ax.lines if ln.get_marker() == "^"]
    assert len(marks) == 1 and marks[0].get_gid() == "ctrl:pd"
    assert any("1 beyond the clip" in t.get_text() and "32" in t.get_text() for t in ax.texts)
    reach_labels = [t.get_text() for t in fig.axes[2].get_xticklabels()]
    assert reach_labels[0] == "pd\nn=8" and reach_labels[1] == "smc\nn=5\n3 never reached"
    plt.close(fig)


def test_the_signals_figure_draws_the_effective_limit_under_the_fault(parts):
    job = next(j for j, k in figures.figure_jobs(parts) if k == "signals" and j["study"] == "robust")
    results = parts[1][2]
    for c in CTRLS:
        r = next(r for (_, s), r in zip(parts[1][1], results, strict=True) if s.controller.name == c and s.seed == 0)
        draws = r.draws
        gain = draws["thrust_effectiveness"]
        for th, key in (("port", "thrust_port"), ("stbd", "thrust_stbd")):
            lim = job["limits"][c][key]["hi"][1]
            g = gain[th] * ((1 - draws["fault"]["fraction"]) if draws["fault"]["thruster"] == th
                            and draws["fault"]["time"] <= r.log["t"][-1] else 1.0)
            assert min(lim) == pytest.approx(min(150.0, 150.0 * g), rel=1e-9) or g > 1
            # the delivered thrust never exceeds the effective limit drawn
            assert np.max(r.log[key]) <= 150.0 * max(gain[th], 1.0) + 1e-9
    fig = figures.build_figure(job, "signals")
    assert len(fig.axes) == 6 * 4 and [a.get_title() for a in fig.axes[:4]] == CTRLS
    plt.close(fig)


def _render(job, kind) -> np.ndarray:
    with matplotlib.rc_context({"lines.antialiased": False, "patch.antialiased": False, "text.antialiased": False}):
        fig = figures.build_figure(job, kind)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=figures.DPI)
        plt.close(fig)
    buf.seek(0)
    return plt.imread(buf)[..., :3]


def _dilate(mask: np.ndarray, r: int = 1) -> np.ndarray:
    out = mask.copy()
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            out |= np.roll(np.roll(mask, dy, 0), dx, 1)
    return out


@pytest.mark.parametrize("kind", ["tracks", "signals"])
def test_figures_from_decimated_logs_match_the_full_rate_ones_within_a_pixel(parts, kind):
    # the robust reach case: 100 s at 20 Hz (2000 samples) per trace; decimation keeps what a pixel shows
    full = next(j for j, k in figures.figure_jobs(parts, decimate=False) if k == kind and j["study"] == "robust")
    dec = next(j for j, k in figures.figure_jobs(parts) if k == kind and j["study"] == "robust")
    a, b = _render(full, kind), _render(dec, kind)
    assert a.shape == b.shape
    # per controller colour: every pixel of one image has a pixel of that colour within 1 px in the other,
    # or shows something else drawn over it there (another trace or a limit line: occlusion, not data)
    blank_a, blank_b = np.all(a > 0.8, axis=-1), np.all(b > 0.8, axis=-1)    # background and grid
    for c in CTRLS:
        rgb = np.array(matplotlib.colors.to_rgb(figures.color(c)))
        ma = np.all(np.abs(a - rgb) < 1e-3, axis=-1)
        mb = np.all(np.abs(b - rgb) < 1e-3, axis=-1)
        assert ma.sum() > 100 and mb.sum() > 100
        miss_ab = (ma & ~_dilate(mb) & blank_b).sum() / ma.sum()
        miss_ba = (mb & ~_dilate(ma) & blank_a).sum() / mb.sum()
        assert miss_ab < 0.005 and miss_ba < 0.005, (c, miss_ab, miss_ba)   # line joins of other vertices
    if kind == "signals":
        n_full = sum(v[0].size for s in full["signals"].values() for v in s.values())
        n_dec = sum(v[0].size for s in dec["signals"].values() for v in s.values())
    else:
        n_full = sum(v["x"].size for v in full["tracks"].values())
        n_dec = sum(v["x"].size for v in dec["tracks"].values())
    assert n_dec < 0.8 * n_full, (n_dec, n_full)


def test_envelope_keeps_every_bin_extreme():
    t = np.linspace(0.0, 630.0, 12601)
    y = np.sign(np.sin(40.0 * t)) * (1.0 + 0.001 * t)        # chattering: one switch every few samples
    td, yd = figures.envelope(t, y, 0.0, 630.0, 300)
    assert td.size <= 2 * 300 + 2 and td.size < t.size / 10
    edges = np.linspace(0.0, 630.0, 301)
    for k, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        last = k == len(edges) - 2                           # the last bin holds the last sample
        m = (t >= lo) & ((t < hi) | (last & (t <= hi)))
        md = (td >= lo) & ((td < hi) | (last & (td <= hi)))
        assert y[m].max() == yd[md].max() and y[m].min() == yd[md].min()


def test_nan_percentiles_equal_numpys_nanpercentile():
    """The bands' one-sort percentiles equal np.nanpercentile (linear), NaN ignored, all-NaN columns NaN."""
    import warnings

    from auv_mj.experiments.figures import nan_percentiles

    rng = np.random.default_rng(3)
    a = rng.normal(size=(7, 400))
    a[rng.random(a.shape) < 0.3] = np.nan
    a[:, 5] = np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ref = np.nanpercentile(a, [5, 50, 95], axis=0)
    got = nan_percentiles(a, (5.0, 50.0, 95.0))
    assert np.array_equal(np.isnan(ref), np.isnan(got))
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def _pdf_texts(pdf: bytes) -> list[tuple[float, float, bytes]]:
    """(x, y [pt], text) of every text a matplotlib PDF shows, in drawing order."""
    out = []
    for stream in re.findall(rb"stream\r?\n(.*?)\r?\nendstream", pdf, re.S):
        try:
            content = zlib.decompress(stream)
        except zlib.error:          # a font program or an image
            continue
        for m in re.finditer(rb"([-\d.]+) ([-\d.]+) cm\nBT\n(.*?)ET", content, re.S):
            out.append((float(m[1]), float(m[2]), b"".join(re.findall(rb"\((.*?)\)", m[3]))))
    return out


def _pixels(png: bytes) -> np.ndarray:
    return plt.imread(io.BytesIO(png))[..., :3]


@pytest.mark.parametrize("kind", figures.KINDS)
def test_one_draw_gives_savefigs_png_and_a_pdf_of_the_same_layout(parts, kind):
    """`render.png_and_pdf`: the PNG is savefig's pixel for pixel; the PDF shows the same texts in the
    same order at the raster's layout (most within a point of savefig's PDF; legends, sized for the
    raster's slightly wider text, and multi-line texts within 10 pt) and the same rasterised images."""
    for job, _ in [(j, k) for j, k in figures.figure_jobs(parts) if k == kind]:
        fig = figures.build_figure(job, kind)
        assert fig is not None
        ref = {}
        for fmt in ("png", "pdf"):
            buf = io.BytesIO()
            fig.savefig(buf, format=fmt, dpi=figures.DPI)
            ref[fmt] = buf.getvalue()
        png, pdf = render.png_and_pdf(fig, figures.DPI)
        plt.close(fig)
        assert np.array_equal(_pixels(png), _pixels(ref["png"]))
        a, b = _pdf_texts(ref["pdf"]), _pdf_texts(pdf)
        assert len(a) > 20 and [t for *_, t in a] == [t for *_, t in b]
        off = np.array([math.hypot(xa - xb, ya - yb) for (xa, ya, _), (xb, yb, _) in zip(a, b, strict=True)])
        assert np.mean(off < 1.0) > 0.85 and off.max() < 10.0, (job["label"], kind, np.sort(off)[-5:])
        assert pdf.count(b"/Subtype /Image") == ref["pdf"].count(b"/Subtype /Image")
        assert re.findall(rb"/MediaBox \[[^]]*\]", pdf) == re.findall(rb"/MediaBox \[[^]]*\]", ref["pdf"])


def test_a_reused_frame_draws_what_a_new_figure_does(parts, monkeypatch):
    """`draw_figure` draws each kind in this process's frame of it, cleared after each figure: after any
    other scenario (either order, log and linear axes, with and without a fault) or the same one
    again, it writes the same PNG and PDF bytes as a new figure."""
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "0")         # the PDF's creation date
    jobs = {}
    for j, k in figures.figure_jobs(parts):
        jobs.setdefault(k, []).append(j)
    for kind, (a, b) in jobs.items():
        fresh = {}
        for job in (a, b):
            fig = figures.build_figure(job, kind)
            fresh[job["label"]] = render.png_and_pdf(fig, figures.DPI)
            plt.close(fig)
        monkeypatch.setattr(figures, "_FRAMES", {})
        for job in (a, b, a, a, b):
            files = figures.draw_figure(job, kind)
            got = tuple(v for _, v in sorted(files.items()))          # .pdf, .png
            assert got == fresh[job["label"]][::-1], (kind, job["label"])
        assert len(figures._FRAMES) == 1
        # cleared, the frame holds what a new one does
        (frame, _), = figures._FRAMES.values()
        new = figures._FRAMES_BUILD[kind](figures._shape(a, kind))
        for used, built in zip(frame["fig"].axes, new["fig"].axes, strict=True):
            assert _state(used) == _state(built), kind
        plt.close(new["fig"])


def _state(ax) -> tuple:
    """What a frame's axes holds before any data is drawn into it (the view limits aside: a new map
    axes has its autoscaling requested by its margins, a cleared one by the next job's data)."""
    return (ax.get_xscale(), ax.get_yscale(), ax.get_autoscalex_on(),
            ax.get_autoscaley_on(), [len(g) for g in (ax.lines, ax.patches, ax.collections, ax.texts)],
            ax.legend_, ax.get_title(), ax.get_xlabel(), ax.get_ylabel(), ax.dataLim.bounds,
            type(ax.xaxis.get_major_locator()), type(ax.yaxis.get_major_formatter()))


def test_a_frame_is_rebuilt_under_other_rcparams(parts, monkeypatch):
    """A frame's ticks and texts took their style from the rcParams it was built under: under others,
    `draw_figure` builds a new one."""
    job = next(j for j, k in figures.figure_jobs(parts) if k == "metrics")
    monkeypatch.setattr(figures, "_FRAMES", {})
    figures.draw_figure(job, "metrics")
    (first, _), = figures._FRAMES.values()
    figures.draw_figure(job, "metrics")
    assert next(iter(figures._FRAMES.values()))[0] is first
    with matplotlib.rc_context({"axes.titlesize": 20}):
        figures.draw_figure(job, "metrics")
    assert next(iter(figures._FRAMES.values()))[0] is not first
