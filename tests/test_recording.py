"""Rerun recordings: ids from the resolved configuration, merges that keep runs apart, units, the map's
frame (docs/conventions.md: x, y horizontal, z up, y to port, ψ counter-clockwise), thrusters, open
panels, the combined comparison recording, and ``auv-mj view --web`` answering on a loopback port."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from procs import start_web_viewer
from rerun.chunk import RrdReader

from auv_mj import cli
from auv_mj.io import artifacts, recording, track_strips
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import LOG_COLUMNS, RunResult, simulate

RERUN = Path(sys.executable).with_name("rerun")


def _result(overrides=(), plant="mujoco", log=None) -> RunResult:
    return RunResult(load_scenario("paper-ellipse", list(overrides)), plant, "ok", {}, log)


def _leaves(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _leaves(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def _set(d, dotted, value):
    *head, last = dotted.split(".")
    for k in head:
        d = d[k]
    d[last] = value


def _changed(v):
    if isinstance(v, bool):
        return not v
    if isinstance(v, (int, float)):
        return v + 1
    if isinstance(v, str):
        return v + "-other"
    if isinstance(v, list):
        return v + [0]
    return "something else" if v is None else None


def test_every_configuration_value_changes_the_recording_id():
    base = _result()
    doc = {"scenario": base.scenario.to_dict(), "plant": "mujoco"}
    ref = recording.recording_id("run", doc)
    assert recording.recording_id("run", json.loads(json.dumps(doc))) == ref   # same configuration, same id
    leaves = list(_leaves(doc))
    assert len(leaves) > 20
    for key, value in leaves:
        other = json.loads(json.dumps(doc))
        _set(other, key, _changed(value))
        assert recording.recording_id("run", other) != ref, key


@pytest.mark.parametrize("overrides, plant, decimate", [
    (["seed=1"], "mujoco", 1),
    (["controller.gains.k_p=61"], "mujoco", 1),      # a `K=3` and a `K=2` run: same names, different runs
    (["duration=100"], "mujoco", 1),
    (["controller.name=smc"], "mujoco", 1),
    (["disturbance.preset=paper"], "mujoco", 1),
    ([], "analytic", 1),
    ([], "mujoco", 2),
])
def test_runs_differing_in_a_value_get_different_ids(overrides, plant, decimate):
    base = artifacts.run_recording_id(_result())
    assert artifacts.run_recording_id(_result()) == base
    assert artifacts.run_recording_id(_result(overrides, plant), decimate) != base


def test_vehicle_parameters_enter_the_id(tmp_path):
    """Editing the vehicle file the scenario names gives another run, hence another id."""
    text = Path(load_scenario("paper-ellipse").vehicle_params().source).read_text()
    v = tmp_path / "v.toml"
    v.write_text(text)
    before = artifacts.run_recording_id(_result([f"vehicle={v}"]))
    assert artifacts.run_recording_id(_result([f"vehicle={v}"])) == before
    v.write_text(text.replace("value = 150.0", "value = 149.0", 1))
    assert "value = 149.0" in v.read_text()
    assert artifacts.run_recording_id(_result([f"vehicle={v}"])) != before


def _recordings(path):
    return [e.recording_id for e in RrdReader(str(path)).recordings()]


def _rows(path, entity, store=None):
    return sum(c.num_rows for c in RrdReader(str(path)).stream(store=store).to_chunks()
               if c.entity_path == entity and not c.is_static)


def test_same_run_same_id_and_merge_keeps_runs_apart(tmp_path):
    args = ["run", "paper-ellipse", "--plant", "analytic", "--duration", "10"]
    for name, extra in (("a", []), ("b", []), ("k", ["--set", "controller.gains.k_p=61"])):
        assert cli.main([*args, *extra, "--out", str(tmp_path / name)]) == 0
    ids = {n: _recordings(tmp_path / n / "run.rrd") for n in "abk"}
    assert len(ids["a"]) == 1 and ids["a"] == ids["b"] and ids["a"] != ids["k"]
    merged = tmp_path / "merged.rrd"
    res = subprocess.run([str(RERUN), "rrd", "merge", str(tmp_path / "a" / "run.rrd"), str(tmp_path / "k" / "run.rrd"),
                          "-o", str(merged)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    entries = RrdReader(str(merged)).recordings()
    assert sorted(e.recording_id for e in entries) == sorted(ids["a"] + ids["k"])
    n = _rows(tmp_path / "a" / "run.rrd", "/plots/path_errors")
    assert n == 200                     # 10 s at a 0.05 s control period
    for e in entries:                   # neither recording absorbed the other's rows (fused: 400)
        assert _rows(merged, "/plots/path_errors", e) == n


def test_series_names_carry_units_and_panels_are_open(tmp_path):
    assert cli.main(["run", "circle", "--plant", "analytic", "--duration", "5", "--controller", "sta-sosmc",
                     "--out", str(tmp_path / "r")]) == 0
    path = tmp_path / "r" / "run.rrd"
    groups = ["path_errors", "heading", "speed", "thrust", "yaw_moment", "sigma"]
    names = [n for g in groups for n in recording.read_series(path, g)[1]]
    assert len(names) == 12
    assert all(re.fullmatch(r"\S+ \[\S+\]", n) for n in names), names
    assert {"y_e [m]", "psi [rad]", "u [m/s]", "thrust_port [N]", "N [N·m]", "sigma [rad/s]"} <= set(names)
    panels = _blueprint_values(path, "state")
    assert panels and all(v == 3 for v in panels.values()), panels   # PanelState.Expanded


def test_every_logged_column_has_a_unit():
    assert set(LOG_COLUMNS) <= set(artifacts.LOG_UNITS)
    with pytest.raises(ValueError, match="unit"):
        recording.series_name("psi", "")


def _blueprint_values(path, suffix):
    reader = RrdReader(str(path))
    out = {}
    for c in reader.stream(store=reader.blueprints()[0]).to_chunks():
        batch = c.to_record_batch()
        for n in batch.schema.names:
            if n.endswith(":" + suffix) or n.endswith("_" + suffix):
                out[f"{c.entity_path}:{n}"] = batch.column(n).to_pylist()[-1][0]
    return out


def _map_camera(path):
    """(eye position, look target, up) of the view whose name starts with 'map'."""
    reader = RrdReader(str(path))
    names, eyes = {}, {}
    for c in reader.stream(store=reader.blueprints()[0]).to_chunks():
        b = c.to_record_batch()
        if "ViewBlueprint:display_name" in b.schema.names:
            names[c.entity_path] = b.column("ViewBlueprint:display_name").to_pylist()[-1][0]
        if c.entity_path.endswith("/EyeControls3D"):
            eyes[c.entity_path.rsplit("/", 1)[0]] = [np.array(b.column(f"EyeControls3D:{k}").to_pylist()[-1][0])
                                                      for k in ("position", "look_target", "eye_up")]
    (view,) = [v for v, n in names.items() if n.startswith("map")]
    return eyes[view]


def _static(path, entity, component):
    for c in RrdReader(str(path)).stream().to_chunks():
        if c.entity_path == entity and c.is_static:
            b = c.to_record_batch()
            if component in b.schema.names:
                return b.column(component).to_pylist()[-1]
    raise KeyError(entity, component)


def _temporal(path, entity, component):
    rows = []
    for c in RrdReader(str(path)).stream().to_chunks():
        if c.entity_path == entity and not c.is_static:
            rows += c.to_record_batch().column(component).to_pylist()
    return rows


def _rotate(q_xyzw, v):
    x, y, z, w = q_xyzw
    u = np.array([x, y, z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


@pytest.mark.parametrize("psi0, direction", [(np.pi / 2, (0.0, 1.0)), (0.0, (1.0, 0.0)), (np.pi, (-1.0, 0.0))])
def test_map_is_not_mirrored(tmp_path, psi0, direction):
    """A straight run at heading ψ0 (moving along (cos ψ0, sin ψ0)) appears on the map's screen with +x
    to the right and +y up; its heading arrow points the way it moves, the port thruster is on its left."""
    t = np.linspace(0.0, 20.0, 21)
    d = np.array(direction)
    x, y = 2.0 * t * d[0], 2.0 * t * d[1]
    rec = recording.RunRecording(recording.recording_id("test", {"psi0": psi0}))
    rec.reference_path(np.column_stack([x, y]))
    rec.vehicle(t, x, y, np.full_like(t, psi0))
    rec.thrusters(t, np.full_like(t, 100.0), np.full_like(t, 50.0), lever_arm=0.3, x_position=-0.9,
                  thrust_max=150.0)
    path = rec.save(tmp_path / "straight.rrd")
    v = recording.rr.components.ViewCoordinates.ViewDir
    # x, y level, z up
    assert _static(path, "/world", "ViewCoordinates:xyz") == [[v.Right.value, v.Forward.value, v.Up.value]]
    eye, look, up = _map_camera(path)
    forward = (look - eye) / np.linalg.norm(look - eye)
    right = np.cross(forward, up)
    screen = np.array([right, up])                    # rows: screen right, screen up (world -> screen)
    assert screen @ [1, 0, 0] == pytest.approx([1, 0]) and screen @ [0, 1, 0] == pytest.approx([0, 1])
    pos = np.array(_temporal(path, "/world/hull", "Transform3D:translation"))[:, 0]
    quat = np.array(_temporal(path, "/world/hull", "Transform3D:quaternion"))[:, 0]
    move = screen @ (pos[-1] - pos[0])
    np.testing.assert_allclose(move / np.linalg.norm(move), d, atol=1e-9)
    arrow = _rotate(quat[0], np.array(_static(path, "/world/hull/heading", "Arrows3D:vectors")[0]))
    np.testing.assert_allclose(screen @ arrow / np.linalg.norm(screen @ arrow), d, atol=1e-6)
    # thrusters: port at body +b sits to the left of the direction of travel; arrows scale with thrust
    origins = np.array(_static(path, "/world/hull/thrusters", "Arrows3D:origins"))
    port, stbd = (screen @ _rotate(quat[0], o) for o in origins)
    left = np.array([-d[1], d[0]])
    assert (port - stbd) @ left == pytest.approx(0.6, abs=1e-6)
    vecs = np.array(_temporal(path, "/world/hull/thrusters", "Arrows3D:vectors")[0])
    assert vecs[0][0] == pytest.approx(2 * vecs[1][0]) and vecs[0][1:] == pytest.approx([0, 0])
    # a counter-clockwise turn (ψ increasing) is counter-clockwise on screen too
    th = np.linspace(0, np.pi, 50)
    ring = (screen @ np.column_stack([np.cos(th), np.sin(th), 0 * th]).T).T
    area = 0.5 * np.sum(ring[:-1, 0] * ring[1:, 1] - ring[1:, 0] * ring[:-1, 1])
    assert area > 0


def _logged_run(name, controller):
    (r,) = simulate([load_scenario(name, [f"controller.name={controller}", "duration=5"])], plant="analytic",
                    record=True)
    return r


def test_combined_recording_puts_every_controller_on_one_map_and_plot(tmp_path):
    runs = [_logged_run(s, c) for s in ("circle", "sinusoid") for c in ("pd", "sta-sosmc")]
    path = artifacts.write_combined(runs, tmp_path)
    assert path == tmp_path / "combined.rrd"
    assert len(_recordings(path)) == 1
    entities = {c.entity_path for c in RrdReader(str(path)).stream().to_chunks()}
    for s in ("circle", "sinusoid"):
        for c in ("pd", "sta-sosmc"):
            assert {f"/{s}/world/{c}/track", f"/{s}/world/{c}/hull", f"/{s}/plots/y_e/{c}"} <= entities
    colors = {c: _static(path, f"/circle/plots/y_e/{c}", "SeriesLines:colors") for c in ("pd", "sta-sosmc")}
    assert colors["pd"] != colors["sta-sosmc"]
    assert _static(path, "/sinusoid/world/pd/track", "LineStrips3D:colors") == colors["pd"]
    y_e = np.array(_temporal(path, "/circle/plots/y_e/pd", "Scalars:scalars"))[:, 0]
    np.testing.assert_allclose(y_e, (runs[0].log or {})["y_e"])
    assert artifacts.write_combined([_result()], tmp_path / "none") is None   # nothing logged, no file


def test_view_web_serves_the_viewer_on_loopback(tmp_path):
    proc, web, grpc = start_web_viewer(tmp_path, "web", stderr=subprocess.DEVNULL)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        found = re.search(r"open (\S+)", line)
        assert found, line
        url = found.group(1)
        assert url.startswith(f"http://127.0.0.1:{web}/?url=") and str(grpc) in url
        deadline, body = time.monotonic() + 30, ""
        while time.monotonic() < deadline and not body:
            try:
                body = urllib.request.urlopen(url, timeout=2).read().decode()
            except OSError:
                time.sleep(0.2)
        assert "<html" in body.lower()
        with socket.create_connection(("127.0.0.1", grpc), timeout=5):
            pass   # the recordings' gRPC proxy listens too
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=10)


def test_view_web_on_a_busy_port_says_so(tmp_path):
    f = tmp_path / "a.rrd"
    f.write_bytes(b"")
    with socket.create_server(("127.0.0.1", 0)) as busy:
        port = busy.getsockname()[1]
        res = subprocess.run([sys.executable, "-m", "auv_mj.cli", "view", str(f), "--web", "--web-port", str(port)],
                             capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert f"--web-port {port}" in res.stderr


def test_view_without_display_says_use_web(tmp_path):
    f = tmp_path / "a.rrd"
    f.write_bytes(b"")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    res = subprocess.run([sys.executable, "-m", "auv_mj.cli", "view", str(f)], capture_output=True, text=True,
                         env=env)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1 and "--web" in res.stderr


def _blueprint(path) -> dict:
    """{entity path: {component: last value}} of the recording's blueprint."""
    reader = RrdReader(str(path))
    out: dict = {}
    for c in reader.stream(store=reader.blueprints()[0]).to_chunks():
        b = c.to_record_batch()
        for n in b.schema.names:
            if ":" in n:
                out.setdefault(c.entity_path, {})[n] = b.column(n).to_pylist()[-1]
    return out


def test_plots_cover_the_whole_run_with_legends_above_the_data_and_show_the_controller_internals(tmp_path):
    """Read back from the .rrd: every plot's x axis spans the first to the last sample and shows all of
    the timeline (not a window around the cursor); its y range holds all its data plus, with a legend
    (several series), the legend's headroom above it; single series have no legend and carry their
    name with the unit in the title; the controller internals tab has the law's states, and the
    adaptive gain series is trajectory.csv's column."""
    out = tmp_path / "r"
    assert cli.main(["run", "circle", "--plant", "analytic", "--duration", "5", "--controller", "sta-sosmc",
                     "--set", "controller.gains.adaptive=1", "--set", "disturbance.preset=paper",
                     "--out", str(out)]) == 0
    path = out / "run.rrd"
    bp = _blueprint(path)
    csv = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    t_end_ns = round(float(csv["t"][-1]) * 1e9)
    views = {e: v for e, v in bp.items() if v.get("ViewBlueprint:class_identifier") == ["TimeSeries"]}
    assert len(views) >= 15
    right_top = recording.rrb.components.Corner2D.RightTop.value
    for e, v in views.items():
        group = v["ViewBlueprint:space_origin"][0].removeprefix("/plots/")
        assert bp[f"{e}/TimeAxis"]["TimeAxis:view_range"] == [{"start": 0, "end": t_end_ns}], group
        assert bp[f"{e}/VisibleTimeRanges"]["VisibleTimeRanges:ranges"] == [
            {"timeline": recording.TIMELINE, "range": {"start": None, "end": None}}], group
        _, series = recording.read_series(path, group)
        data = np.concatenate([s[np.isfinite(s)] for s in series.values()])
        lo, hi = bp[f"{e}/ScalarAxis"]["ScalarAxis:range"][0]
        span = max(data.max() - data.min(), 1e-300)
        assert lo < data.min() and data.max() < hi, group
        legend = bp[f"{e}/PlotLegend"]
        if len(series) > 1:
            assert legend["PlotLegend:visible"] == [True] and legend["PlotLegend:corner"] == [right_top], group
            assert hi - data.max() >= (0.2 + recording.LEGEND_HEADROOM * len(series)) * span * (1 - 1e-9), group
        else:
            assert legend["PlotLegend:visible"] == [False], group
            assert v["ViewBlueprint:display_name"][0].endswith(": " + next(iter(series))), group
    tabs = {v["ContainerBlueprint:display_name"][0]: v["ContainerBlueprint:contents"] for v in bp.values()
            if "ContainerBlueprint:display_name" in v}
    assert {"tracking", "control", "controller internals", "environment"} <= set(tabs)
    internals = {bp["/" + c]["ViewBlueprint:space_origin"][0] for c in tabs["controller internals"]}
    assert {"/plots/heading_integral", "/plots/uncertainty_estimates", "/plots/adaptive_gain"} <= internals
    t, gain = recording.read_series(path, "adaptive_gain")
    np.testing.assert_allclose(t, csv["t"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(gain["adaptive_gain [rad^0.5/s^1.5]"], csv["adaptive_gain"], rtol=1e-12)
    assert np.ptp(csv["adaptive_gain"]) > 0                       # it adapted
    assert recording.read_series(path, "surge_integral")[1]["int_e_u [m]"].size == csv["t"].size
    # a law without states (PD) shows no heading-law states
    assert cli.main(["run", "circle", "--plant", "analytic", "--duration", "2", "--controller", "pd",
                     "--out", str(tmp_path / "pd")]) == 0
    for group in ("heading_integral", "uncertainty_estimates", "adaptive_gain"):
        with pytest.raises(KeyError):
            recording.read_series(tmp_path / "pd" / "run.rrd", group)


def _growing_track_by_loop(n, x, y):
    """The growing track's strips as `recording._growing_track` made them one at a time (the reference)."""
    at = np.unique(np.linspace(0, n - 1, min(n, track_strips.GROW_UPDATES)).round().astype(int))
    strips = []
    for k in at:
        idx = np.unique(np.append(np.linspace(0, k, min(k + 1, track_strips.GROW_POINTS)).round().astype(int), k))
        strips.append(np.column_stack([x[idx], y[idx], np.zeros(idx.size)]))
    return at, strips


@pytest.mark.parametrize("n", [1, 2, 3, 37, 399, 400, 401, 1499, 1500, 1501, 1502, 2999, 6001, 40000])
def test_the_growing_track_has_the_strips_of_the_loop_it_replaces(n):
    import pyarrow as pa
    import rerun as rr

    rng = np.random.default_rng(n)
    x, y = 100 * rng.normal(size=n), 100 * rng.normal(size=n)
    at, strips = _growing_track_by_loop(n, x, y)
    at_new, index, offsets = track_strips.growing_strips(n)
    assert np.array_equal(at_new, at)
    assert np.diff(offsets).max() <= track_strips.GROW_POINTS and at.size <= track_strips.GROW_UPDATES
    made = track_strips.strips_array(x, y, index, offsets)
    expected: pa.Array = rr.components.LineStrip3DBatch(strips).pa_array  # pyright: ignore[reportAssignmentType]  (rerun's own conversion of the list)
    assert made.type == expected.type and made.equals(expected)


def _tracks(n):
    rng = np.random.default_rng(n)
    s = np.linspace(0.0, 300.0, n)
    smooth = (60 * np.sin(s / 60), 40 * (1 - np.cos(s / 60)))
    noisy = (smooth[0] + 0.05 * rng.normal(size=n), smooth[1] + 0.05 * rng.normal(size=n))
    jumps = (smooth[0] + np.repeat(rng.normal(size=n // 50 + 1), 50)[:n], smooth[1])   # steps (fixes)
    gaps = (np.where(np.arange(n) % 97 == 5, np.nan, smooth[0]), smooth[1])
    line = (s, 0.5 * s)
    return {"smooth": smooth, "noisy": noisy, "jumps": jumps, "gaps": gaps, "line": line}


@pytest.mark.parametrize("n", [2, 3, 50, 1500, 6001])
def test_the_thinned_growing_track_draws_every_sample_within_the_tolerance(n):
    tol = 0.03
    for name, (x, y) in _tracks(n).items():
        kept = track_strips.kept_samples(x, y, tol)
        assert kept[0] == 0 and kept[-1] == n - 1 and np.all(np.diff(kept) > 0), name
        if name == "smooth" and n > 50:
            assert kept.size < n / 5, (name, kept.size)   # it does thin
        at, index, offsets = track_strips.growing_strips(n, kept)
        assert np.array_equal(at, track_strips.growing_strips(n)[0])
        for j, k in enumerate(at):
            idx = index[offsets[j]:offsets[j + 1]]
            assert idx[0] == 0 and idx[-1] == k and np.all(np.diff(idx) > 0), (name, k)
            if idx.size == track_strips.GROW_POINTS:
                continue   # capped: evenly spaced kept samples, as before the thinning
            # every sample up to k within tol of the strip's segment that spans it (NaN ones are kept)
            seg = np.searchsorted(idx, np.arange(k + 1), side="right") - 1
            seg = np.minimum(seg, max(idx.size - 2, 0))
            a, b = idx[seg], idx[np.minimum(seg + 1, idx.size - 1)]
            px, py = x[: k + 1] - x[a], y[: k + 1] - y[a]
            dx, dy = x[b] - x[a], y[b] - y[a]
            ll = dx * dx + dy * dy
            u = np.clip(np.where(ll > 0, (px * dx + py * dy) / np.where(ll > 0, ll, 1.0), 0.0), 0.0, 1.0)
            d = np.hypot(px - u * dx, py - u * dy)
            ok = np.isfinite(d)
            assert np.all(d[ok] <= tol * (1 + 1e-9)), (name, k, float(np.nanmax(d)))
            assert np.isin(np.flatnonzero(~np.isfinite(x[: k + 1])), idx).all()
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=n), rng.normal(size=n)
    assert np.array_equal(track_strips.kept_samples(x, y, 0.0), np.arange(n))   # nothing within 0 of a chord of noise


def test_the_fix_ellipses_are_the_loops():
    import pyarrow as pa
    import rerun as rr

    rng = np.random.default_rng(3)
    k = 300
    a = rng.normal(size=(k, 2, 2))
    cov = a @ np.swapaxes(a, 1, 2)                        # positive (semi-)definite
    cov[::7] = np.diag([4.0, 1e-12])                      # nearly singular
    cov[::11] = 0.0
    cov[::13, 0, 1] = cov[::13, 1, 0] = 3.0               # indefinite (a clamped eigenvalue)
    xy = rng.normal(size=(k, 2)) * 100
    at = np.flatnonzero(rng.random(k) < 0.6)
    loop = []
    for j in at:   # as recording.RunRecording.estimate drew them one at a time
        w, v = np.linalg.eigh(cov[j])
        ang = np.linspace(0.0, 2.0 * np.pi, 37)
        pts = xy[j] + (v @ (np.sqrt(np.maximum(w, 0.0))[:, None] * np.vstack([np.cos(ang), np.sin(ang)]))).T
        loop.append(np.column_stack([pts, np.zeros(len(pts))]))
    got = track_strips.ellipse_points(xy, cov, at)
    assert np.array_equal(got, np.stack(loop)[:, :, :2])
    flat = got.reshape(-1, 2)
    made = track_strips.strips_array(flat[:, 0], flat[:, 1], np.arange(len(flat)), 37 * np.arange(len(at) + 1))
    expected: pa.Array = rr.components.LineStrip3DBatch(loop).pa_array  # pyright: ignore[reportAssignmentType]
    assert made.equals(expected)


def test_the_properties_are_rerun_s_own_any_values():
    import rerun as rr

    values = {"controller": "pd", "k": 1.5, "n": 3, "on": True, "list": [1, 2.5], "nested": {"a/b": -0.0, "c": "x"},
              "skipped": None, "empty": [], "nan": float("nan"), "inf": float("inf")}
    flat = recording._flatten("", values, {})
    assert set(flat) == {"controller", "k", "n", "on", "list", "nested.a/b", "nested.c", "nan", "inf"}
    mine = rr.AnyValues(**recording._any_values(flat)).as_component_batches()
    theirs = rr.AnyValues(**{k.replace("/", "_"): v for k, v in flat.items()}).as_component_batches()
    assert [str(b.component_descriptor()) for b in mine] == [str(b.component_descriptor()) for b in theirs]
    for a, b in zip(mine, theirs, strict=True):
        x, y = a.as_arrow_array(), b.as_arrow_array()
        assert x.type == y.type and str(x) == str(y)   # (str: NaN equal to NaN)
