"""Rerun recordings of runs and manoeuvres, written in bulk (``send_columns``) to ``.rrd`` files.

Frame (docs/conventions.md): one 3D scene, ``/world``, in the inertial frame with x, y horizontal and
z up (``ViewCoordinates.RIGHT_HAND_Z_UP``), so y is to the left of +x and the heading ψ turns
counter-clockwise seen from above. The map is a view of that scene from straight above with +y up
the screen (Rerun's 2D views always put image y down, which would mirror the map). Entity layout
(timeline ``sim_time``, seconds):

=========================  =========================================================================
``/world``                 view coordinates; ``axes`` (labelled +x, +y arrows), ``path`` (reference,
                           static), ``track`` (the track flown so far: grows with time, at most
                           `track_strips.GROW_UPDATES` updates, through the samples its line needs),
                           ``target`` (virtual target over time)
``/world/path/...``        survey paths only (static): ``legs`` (the planned waypoint polyline),
                           ``waypoints`` (labelled WP0, WP1, ...), ``turns`` (the flown turns)
``/world/hull``            hull pose over time (``Transform3D``, body frame: x bow, y port, z up);
                           children in body coordinates: ``shape`` (ellipsoid), ``heading`` (arrow
                           along body +x), ``thrusters`` (one arrow per stern thruster at body
                           (x_T, ±b), along body +x, length proportional to its thrust; port red,
                           starboard green)
``/world/estimate/...``    runs with a navigation filter: ``track`` (the estimate flown so far,
                           magenta: apart from the path's blue), ``ellipse`` (1-sigma at each fix),
                           ``fixes`` (those received so far; accepted grey, rejected red)
``/plots/<group>``         time series, one entity per group holding several named series; every
                           series name carries its unit, e.g. ``y_e [m]``
=========================  =========================================================================

Plots (blueprint): the groups sit in tabs beside the map (`RunRecording.series`' ``tab``; a run's:
tracking, control, controller internals, environment, navigation), a few per tab so that each plot
keeps a readable height. Every time-series view shows the whole run (its x axis from the first to the
last sample, all of the timeline's data visible, not a window around the cursor), its legend in the
top right corner above the data (the y axis has headroom for it, more for more series). Run-level
facts (gains, metrics, random draws) are recording properties (`RunRecording.properties`, shown in
the viewer's recording panel).

A comparison (:class:`ComparisonRecording`) puts several controllers' runs into one recording:
``/<scenario>/world/<controller>/...`` on one map per scenario and
``/<scenario>/plots/<quantity>/<controller>`` in each plot, one colour per controller.

Recording ids (:func:`recording_id`) are UUIDs derived from a hash of everything that determines the
recorded data (the resolved configuration, seed, plant and auv-mj version): the same run always gets
the same id, and ``rerun rrd merge`` never fuses two different runs into one recording.

The recording is buffered in memory and written once; the file appears under its final name only
when complete (temp file, then rename).
"""

from __future__ import annotations

import functools
import json
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from auv_mj.io import track_strips
from auv_mj.io.atomic_files import atomic_write_bytes, to_jsonable

__all__ = ["RunRecording", "ComparisonRecording", "ComparedRun", "APP_ID", "TIMELINE", "recording_id",
           "read_series", "series_name", "map_eye", "CONTROLLER_COLORS"]

APP_ID = "auv-mj"
TIMELINE = "sim_time"
_COLORS = {"path": (120, 190, 255), "track": (255, 200, 40), "hull": (255, 120, 40), "target": (80, 255, 120),
           "port": (230, 40, 40), "stbd": (40, 200, 70), "axes": (200, 200, 200),
           "legs": (170, 170, 170), "turns": (200, 90, 255), "waypoints": (255, 255, 255),
           "estimate": (220, 60, 200)}
#: one colour per controller in comparisons (cycled in order of appearance)
CONTROLLER_COLORS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
                     (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207))
_NAMESPACE = uuid.UUID("5a0c3e1e-6f0b-4c55-9d0c-9a1f3b0a7e21")   # fixed: ids stay stable across releases


@functools.lru_cache(maxsize=1)
def _version() -> str:   # (importlib.metadata reads the installed metadata: 0.5 ms a call)
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("auv-mj")
    except PackageNotFoundError:   # a source tree that was never installed
        return "unknown"


def recording_id(kind: str, config: Mapping) -> str:
    """The recording id of a run: a UUID (version 5) of a hash of its resolved configuration.

    Parameters
    ----------
    kind : str
        What is recorded (``"run"``, ``"maneuver"``, ``"hil"``, ``"comparison"``).
    config : mapping
        Everything that determines the recorded data (resolved scenario with its seed, vehicle
        parameters, plant, decimation...). Serialised as canonical JSON (sorted keys) together with
        `kind` and the auv-mj version, so any differing value gives a different id and equal
        configurations give equal ids.
    """
    doc = {"kind": kind, "auv_mj": _version(), "config": to_jsonable(dict(config))}
    return str(uuid.uuid5(_NAMESPACE, json.dumps(doc, sort_keys=True, separators=(",", ":"))))


def series_name(name: str, unit: str) -> str:
    """A series name with its unit, ``"name [unit]"`` (``"-"`` for dimensionless)."""
    if not unit:
        raise ValueError(f"series {name!r}: give its unit ('-' if dimensionless)")
    return f"{name} [{unit}]"


def _extent(xy: np.ndarray) -> tuple[np.ndarray, float]:
    xy = np.asarray(xy, float).reshape(-1, 2)
    xy = xy[np.isfinite(xy).all(axis=1)]
    if not len(xy):
        return np.zeros(2), 10.0
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    return 0.5 * (lo + hi), float(max(hi[0] - lo[0], hi[1] - lo[1], 10.0))


def map_eye(xy: np.ndarray) -> dict:
    """Camera of the top-down map over points `xy` (N, 2) [m]: above the centre, looking down, +y up.

    With the eye on +z looking along -z and ``eye_up = +y``, the screen's right is
    ``(look - eye) x up = (0, 0, -1) x (0, 1, 0) = +x``: +x right, +y up, counter-clockwise ψ.
    """
    c, ext = _extent(xy)
    return {"position": (float(c[0]), float(c[1]), 1.6 * ext), "look_target": (float(c[0]), float(c[1]), 0.0),
            "eye_up": (0.0, 1.0, 0.0)}


def _glyph_length(ext: float, semi_axis: float) -> float:
    """Heading-arrow length [m]: twice the hull's semi-axis, at least 1/25 of the map, so it shows."""
    return max(2.0 * semi_axis, ext / 25.0)


#: radius of the virtual target's dot on the map [UI points]
TARGET_POINTS = 4.0
#: y-axis headroom above the data per legend entry, as a fraction of the data's span (`_plot_view`)
LEGEND_HEADROOM = 0.25
def _plot_view(origin: str, name: str, t_range, y_range, series: int = 1) -> rrb.TimeSeriesView:
    """A time-series view over the whole run (x from the first to the last sample, all data visible).

    With several series (`series` > 1) the legend sits top right with headroom above the data for it
    (`LEGEND_HEADROOM` of the data's span per series, on top of 0.2); a single series has no legend
    (the caller names the view after it) and 5 % headroom. Constant data sits in the middle of a range
    as wide as its value (at least 1)."""
    kw = {}
    if t_range is not None and t_range[1] > t_range[0]:
        kw["axis_x"] = _time_axis(float(t_range[0]), float(t_range[1]))
    if y_range is not None and np.all(np.isfinite(y_range)):
        lo, hi = float(y_range[0]), float(y_range[1])
        if hi - lo <= 1e-9 * max(abs(hi), 1.0):   # constant data: centred in a range of its own size (or 1)
            half = 0.5 * max(abs(hi), 1.0)
            lo, hi = lo - half, hi + half
        span = hi - lo
        top = 0.2 + LEGEND_HEADROOM * series if series > 1 else 0.05
        kw["axis_y"] = rrb.archetypes.ScalarAxis(range=(lo - 0.05 * span, hi + top * span))
    return rrb.TimeSeriesView(origin=origin, name=name, plot_legend=_legend(series > 1), time_ranges=_whole_run(),
                              **kw)


# The parts of a plot's blueprint that are the same in every view (the legend, the visible range) or in
# every view of a run (its time axis) are made once: Rerun converts each to Arrow as it is built, the
# largest part of building a blueprint, and an archetype is only read when the blueprint is sent.
@functools.lru_cache(maxsize=64)
def _time_axis(t0: float, t1: float) -> rrb.archetypes.TimeAxis:
    return rrb.archetypes.TimeAxis(view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.absolute(seconds=t0),
                                                            end=rrb.TimeRangeBoundary.absolute(seconds=t1)))


@functools.lru_cache(maxsize=2)
def _legend(visible: bool) -> rrb.archetypes.PlotLegend:
    return rrb.archetypes.PlotLegend(corner=rrb.components.Corner2D.RightTop, visible=visible)


@functools.lru_cache(maxsize=1)
def _whole_run() -> rrb.archetypes.VisibleTimeRanges:
    return rrb.archetypes.VisibleTimeRanges([rrb.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                                                  end=rrb.TimeRangeBoundary.infinite())])


def _ranges(t, values) -> tuple:
    t = np.asarray(t, float)
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    tr = (float(t.min()), float(t.max())) if t.size else None
    return tr, ((float(v.min()), float(v.max())) if v.size else None)


def _merge(a, b):
    if a is None:
        return b
    if b is None:
        return a
    return (min(a[0], b[0]), max(a[1], b[1]))


def _flatten(prefix: str, obj, out: dict) -> dict:
    if isinstance(obj, Mapping):
        for k, v in obj.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    elif isinstance(obj, (list, tuple)) and all(isinstance(v, (int, float)) for v in obj) and obj:
        out[prefix] = [float(v) for v in obj]
    elif isinstance(obj, (bool, int, float, np.floating, np.integer)) and not isinstance(obj, bool):
        out[prefix] = float(obj)
    elif isinstance(obj, (str, bool)):
        out[prefix] = str(obj)
    return out


def _any_values(flat: Mapping) -> dict:
    """`_flatten`'s values (str, float, list of float) as the Arrow arrays Rerun's ``AnyValues`` makes
    of them (utf8, float64; tested), built directly: its type inference costs ~25 us a value."""
    return {k.replace("/", "_"): pa.array([v], type=pa.utf8()) if isinstance(v, str) else
            pa.array(v if isinstance(v, list) else [v], type=pa.float64()) for k, v in flat.items()}


def _time_index(t) -> list:
    return [rr.TimeColumn(TIMELINE, duration=np.asarray(t, float))]


def _quat_z(psi: np.ndarray) -> np.ndarray:
    """Rotation about inertial +z by ψ as quaternions (x, y, z, w), Rerun's order."""
    half = 0.5 * np.asarray(psi, float)
    return np.column_stack([np.zeros_like(half), np.zeros_like(half), np.sin(half), np.cos(half)])


def _log_frame(rec: rr.RecordingStream, world: str, xy_extent: np.ndarray) -> None:
    """View coordinates (z up) and labelled +x/+y axes at the lower-left corner of the map."""
    rec.log(world, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    xy_extent = np.asarray(xy_extent, float).reshape(-1, 2)
    c, ext = _extent(xy_extent)
    lo = c - 0.5 * ext
    n = 0.15 * ext
    rec.log(f"{world}/axes", rr.Arrows3D(origins=[[lo[0], lo[1], 0.0]] * 2, vectors=[[n, 0, 0], [0, n, 0]],
                                         labels=["+x [m], ψ = 0", "+y [m], ψ = 90°"],
                                         colors=[_COLORS["axes"]], radii=0.01 * ext, show_labels=True),
            static=True)


def _log_pose(rec: rr.RecordingStream, hull: str, t, x, y, psi, semi_axes, color, glyph: float) -> None:
    """Hull pose over time with its ellipsoid and a heading arrow (children in body coordinates)."""
    xyz = np.column_stack([x, y, np.zeros(len(t))])
    rec.send_columns(hull, indexes=_time_index(t),
                     columns=rr.Transform3D.columns(translation=xyz, quaternion=_quat_z(psi)))
    rec.log(f"{hull}/shape", rr.Ellipsoids3D(half_sizes=[semi_axes], colors=[color], fill_mode="solid"),
            static=True)
    rec.log(f"{hull}/heading", rr.Arrows3D(vectors=[[glyph, 0.0, 0.0]], colors=[color], radii=0.04 * glyph),
            static=True)


@dataclass(frozen=True)
class ComparedRun:
    """One controller's run in a comparison (all arrays per control update).

    ``signals`` maps a quantity (a key of :data:`ComparisonRecording.QUANTITIES`) to its values.
    """

    scenario: str
    controller: str
    path_xy: np.ndarray
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    semi_axes: tuple
    signals: Mapping[str, np.ndarray]


class _Recording:
    def __init__(self, recording_id: str, name: str | None):
        self.rec = rr.RecordingStream(APP_ID, recording_id=recording_id, send_properties=False)
        self._memory = self.rec.memory_recording()
        if name:
            self.rec.send_recording_name(name)

    def blueprint(self) -> rrb.Blueprint:  # pragma: no cover - overridden
        raise NotImplementedError

    def _finish(self) -> None:
        """Log what depends on all the data (the map's frame and axes)."""

    @staticmethod
    def _panels() -> tuple:
        """Blueprint, selection and time panels open (a first-time user sees every control)."""
        return (rrb.BlueprintPanel(state="expanded"), rrb.SelectionPanel(state="expanded"),
                rrb.TimePanel(state="expanded"))

    def save(self, path: str | Path) -> Path:
        """Write the ``.rrd`` file atomically (temp name, then rename); returns its path."""
        path = Path(path)
        atomic_write_bytes(path, self.to_bytes())
        return path

    def to_bytes(self) -> bytes:
        """The ``.rrd`` file's contents (what `save` writes; the recording is closed after)."""
        self._finish()
        self.rec.send_blueprint(self.blueprint(), make_active=True, make_default=True)
        self.rec.flush()
        data = self._memory.drain_as_bytes()
        self.rec.disconnect()
        return data


class RunRecording(_Recording):
    """Collects one run's data and writes it as a ``.rrd`` file.

    Parameters
    ----------
    recording_id : str
        Id of the run, from :func:`recording_id` (equal for identical runs, different otherwise).
    name : str, optional
        Human-readable recording name shown in the viewer.
    """

    def __init__(self, recording_id: str, name: str | None = None):
        super().__init__(recording_id, name)
        self._groups: list[str] = []
        self._tabs: dict[str, list[str]] = {}
        self._series: dict[str, list[str]] = {}
        self._group_ranges: dict[str, tuple] = {}
        self._xy = np.zeros((0, 2))
        self._semi_axes = (1.0, 0.4, 0.15)
        self._frame_logged = False

    def _frame(self, xy: np.ndarray) -> None:
        self._xy = np.vstack([self._xy, np.asarray(xy, float).reshape(-1, 2)])

    def _finish(self) -> None:
        _log_frame(self.rec, "world", self._xy)

    def _glyph(self) -> float:
        return _glyph_length(_extent(self._xy)[1], self._semi_axes[0])

    # -- static geometry -------------------------------------------------------------------------
    def reference_path(self, xy: np.ndarray) -> None:
        """The reference path as a polyline (N, 2) [m], inertial frame."""
        xy = np.asarray(xy, float)
        self._frame(xy)
        xyz = np.column_stack([xy, np.zeros(len(xy))])
        self.rec.log("world/path", rr.LineStrips3D([xyz], colors=[_COLORS["path"]], radii=0.004 * _extent(xy)[1]),
                     static=True)

    def survey(self, waypoints: np.ndarray, turns: Sequence[np.ndarray], closed: bool = False) -> None:
        """A survey's plan: the legs between the waypoints (``world/path/legs``, the polyline the user
        planned), the waypoints with their numbers, and each turn of the flown path
        (``world/path/turns``, polylines (M, 2)) [m]."""
        wp = np.asarray(waypoints, float)
        ring = np.vstack([wp, wp[:1]]) if closed else wp
        ext = _extent(ring)[1]
        z = lambda a: np.column_stack([a, np.zeros(len(a))])  # noqa: E731
        self.rec.log("world/path/legs", rr.LineStrips3D([z(ring)], colors=[_COLORS["legs"]], radii=0.0015 * ext),
                     static=True)
        self.rec.log("world/path/waypoints", rr.Points3D(z(wp), colors=[_COLORS["waypoints"]], radii=0.006 * ext,
                                                         labels=[f"WP{i}" for i in range(len(wp))]), static=True)
        if len(turns):
            self.rec.log("world/path/turns", rr.LineStrips3D([z(np.asarray(a, float)) for a in turns],
                                                             colors=[_COLORS["turns"]], radii=0.005 * ext),
                         static=True)

    # -- time-indexed data ----------------------------------------------------------------------
    def vehicle(self, t: np.ndarray, x: np.ndarray, y: np.ndarray, psi: np.ndarray,
                semi_axes=(1.0, 0.4, 0.15)) -> None:
        """Hull pose over time (inertial x, y [m], heading ψ [rad]), the track, and the hull shape."""
        t = np.asarray(t, float)
        self._semi_axes = tuple(semi_axes)
        xy = np.column_stack([x, y])
        self._frame(xy)
        track_strips.growing_track(self.rec, "world/track", TIMELINE, t, x, y, _COLORS["track"],
                                   0.002 * _extent(self._xy)[1])
        _log_pose(self.rec, "world/hull", t, x, y, psi, self._semi_axes, _COLORS["hull"], self._glyph())

    def thrusters(self, t: np.ndarray, port: np.ndarray, stbd: np.ndarray, lever_arm: float, x_position: float,
                  thrust_max: float) -> None:
        """The two stern thrusters with their force: arrows at body (x_T, +b) (port, red) and (x_T, -b)
        (starboard, green) along body +x, of length ``T / thrust_max`` times the heading arrow [N]."""
        scale = self._glyph() / max(float(thrust_max), 1e-9)
        vec = np.zeros((len(t), 2, 3))
        vec[:, 0, 0] = scale * np.asarray(port, float)
        vec[:, 1, 0] = scale * np.asarray(stbd, float)
        entity = "world/hull/thrusters"
        self.rec.log(entity, rr.Arrows3D.from_fields(
            origins=[[x_position, lever_arm, 0.0], [x_position, -lever_arm, 0.0]],
            colors=[_COLORS["port"], _COLORS["stbd"]], radii=0.03 * self._glyph()), static=True)
        self.rec.send_columns(entity, indexes=_time_index(t),
                              columns=rr.Arrows3D.columns(vectors=vec.reshape(-1, 3)).partition([2] * len(t)))

    def target(self, t: np.ndarray, x: np.ndarray, y: np.ndarray) -> None:
        """The virtual target (the guidance's point on the path) over time [m]."""
        xyz = np.column_stack([x, y, np.zeros(len(x))])
        self.rec.send_columns("world/target", indexes=_time_index(t), columns=rr.Points3D.columns(positions=xyz))
        # radius in UI points (negative: Rerun's screen-space size), so the target never hides the hull
        self.rec.log("world/target", rr.Points3D.from_fields(colors=[_COLORS["target"]], radii=-TARGET_POINTS),
                     static=True)

    def estimate(self, t: np.ndarray, x: np.ndarray, y: np.ndarray, cov: np.ndarray, fixes: np.ndarray,
                 rejected: np.ndarray) -> None:
        """The navigation filter's estimate: its track (``world/estimate/track``), its 1-sigma position
        ellipse at each fix arrival (``world/estimate/ellipse``, cov (K, 2, 2) [m^2]; shown from that
        fix on) and the fixes received so far (``world/estimate/fixes``, accepted grey, rejected red)."""
        xy = np.column_stack([x, y])
        ext = _extent(self._xy if len(self._xy) else xy)[1]
        track_strips.growing_track(self.rec, "world/estimate/track", TIMELINE, t, xy[:, 0], xy[:, 1],
                                   _COLORS["estimate"], 0.0015 * ext)
        at = np.flatnonzero(np.isfinite(fixes[:, 0]))
        if not at.size:
            return
        pts = track_strips.ellipse_points(xy, cov, at)   # the 1-sigma ellipse of the position estimate after each fix
        idx = [rr.TimeColumn(TIMELINE, duration=np.asarray(t, float)[at])]
        flat = pts.reshape(-1, 2)
        self.rec.send_columns("world/estimate/ellipse", indexes=idx, columns=rr.LineStrips3D.columns(
            strips=track_strips.strips_array(flat[:, 0], flat[:, 1], np.arange(flat.shape[0]),
                                             pts.shape[1] * np.arange(len(at) + 1))).partition([1] * len(at)))
        self.rec.log("world/estimate/ellipse", rr.LineStrips3D.from_fields(colors=[_COLORS["estimate"]],
                                                                          radii=0.002 * ext), static=True)
        # the fixes received so far: at a fix's arrival (`track_strips.GROW_UPDATES` at most), every fix up to it
        colors = np.where(np.asarray(rejected)[at, None] > 0.5, np.array([[220, 40, 40]]), np.array([[90, 90, 90]]))
        pts = np.column_stack([fixes[at], np.zeros(len(at))])
        when = np.unique(np.linspace(0, len(at) - 1, min(len(at), track_strips.GROW_UPDATES)).round().astype(int))
        sizes = when + 1
        upto = np.arange(int(sizes.sum())) - np.repeat(np.cumsum(sizes) - sizes, sizes)   # 0..j for each j of when
        self.rec.log("world/estimate/fixes", rr.Points3D.from_fields(radii=0.004 * ext), static=True)
        self.rec.send_columns("world/estimate/fixes", indexes=[rr.TimeColumn(TIMELINE, duration=np.asarray(
            t, float)[at[when]])], columns=rr.Points3D.columns(
            positions=pts[upto], colors=colors[upto].astype(np.uint8)).partition(sizes.tolist()))

    def series(self, group: str, t: np.ndarray, signals: Mapping[str, np.ndarray], units: Mapping[str, str],
               tab: str = "plots", points: bool = False) -> None:
        """Named time series in one plot group (``/plots/<group>``), each named ``"name [unit]"``; the
        group's plot goes into the blueprint tab `tab` (tabs in order of first use). `points`: markers
        instead of lines (for sparse samples, e.g. one per position fix)."""
        names = list(signals)
        values = np.column_stack([np.asarray(signals[n], float) for n in names])
        entity = f"plots/{group}"
        labels = [series_name(n, units.get(n, "")) for n in names]
        style = rr.SeriesPoints(names=labels, markers="circle", marker_sizes=3.0) if points else rr.SeriesLines(
            names=labels)
        self.rec.log(entity, style, static=True)
        self.rec.send_columns(entity, indexes=_time_index(t), columns=rr.Scalars.columns(scalars=values))
        if group not in self._groups:
            self._groups.append(group)
            self._tabs.setdefault(tab, []).append(group)
        self._series[group] = labels
        tr, yr = _ranges(t, values)
        old = self._group_ranges.get(group, (None, None))
        self._group_ranges[group] = (_merge(old[0], tr), _merge(old[1], yr))

    def properties(self, name: str, values: Mapping) -> None:
        """Run-level facts as a recording property `name` (e.g. ``gains``, ``metrics``, ``draws``): nested
        mappings flattened to ``a.b`` keys; numbers, number lists and strings kept, the rest left out."""
        flat = _flatten("", values, {})
        if flat:
            self.rec.send_property(name, rr.AnyValues(**_any_values(flat)))

    # -- output -----------------------------------------------------------------------------------
    def _view(self, group: str) -> rrb.TimeSeriesView:
        """The plot of one group, titled by the group, and by its series where it has only one."""
        names = self._series[group]
        title = group.replace("_", " ") + (f": {names[0]}" if len(names) == 1 else "")
        return _plot_view(f"/plots/{group}", title, *self._group_ranges.get(group, (None, None)), series=len(names))

    def blueprint(self) -> rrb.Blueprint:
        """Default layout: the map (top-down, +x right, +y up) with a 3D tab on the left, on the right
        one tab per plot tab (`series`), one plot per group in it; every panel open."""
        tabs = [rrb.Vertical(*[self._view(g) for g in groups], name=tab) for tab, groups in self._tabs.items()]
        if not tabs:
            right = rrb.TextDocumentView(origin="/")
        else:
            right = rrb.Tabs(*tabs) if len(tabs) > 1 else tabs[0]
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Tabs(*_map_views("/world", self._xy)),
                right,
                column_shares=[3, 2],
            ),
            *self._panels(),
            collapse_panels=False,
        )


def _map_views(world: str, xy: np.ndarray, name: str = "") -> list:
    """A top-down map and an oblique 3D view of one scene."""
    eye = map_eye(xy)
    c, ext = _extent(xy)
    grid = rrb.LineGrid3D(visible=True, spacing=float(10 ** np.floor(np.log10(ext / 2))))
    oblique = rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, look_target=eye["look_target"],
                                position=(c[0] - 0.6 * ext, c[1] - 0.9 * ext, 0.6 * ext), eye_up=(0.0, 0.0, 1.0))
    label = f"{name} " if name else ""
    return [rrb.Spatial3DView(origin=world, name=f"{label}map (top-down, +x right, +y up)", line_grid=grid,
                              eye_controls=rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, **eye)),
            rrb.Spatial3DView(origin=world, name=f"{label}3D", line_grid=grid, eye_controls=oblique)]


class ComparisonRecording(_Recording):
    """Several controllers' runs in one recording: per scenario, every controller on one map and in
    each plot, one colour per controller.

    Parameters
    ----------
    runs : sequence of ComparedRun
    recording_id : str, optional
        Default: :func:`recording_id` of the member runs' ids (pass them as `member_ids`).
    """

    #: plotted quantities: key -> (plot title, unit)
    QUANTITIES = {"y_e": ("cross-track error y_e", "m"), "x_e": ("along-track error x_e", "m"),
                  "e_psi": ("heading error psi - psi_d", "rad"), "u": ("surge speed u", "m/s"),
                  "N": ("yaw moment N", "N·m")}

    def __init__(self, runs: Sequence[ComparedRun], recording_id: str, name: str | None = None):
        super().__init__(recording_id, name)
        self._scenarios: dict[str, np.ndarray] = {}
        self._ranges: dict[tuple[str, str], tuple] = {}
        controllers = list(dict.fromkeys(r.controller for r in runs))
        self.colors = {c: CONTROLLER_COLORS[i % len(CONTROLLER_COLORS)] for i, c in enumerate(controllers)}
        for r in runs:
            self._add(r)

    def _add(self, r: ComparedRun) -> None:
        root = f"{r.scenario}/world"
        color = self.colors[r.controller]
        xy = np.vstack([np.asarray(r.path_xy, float), np.column_stack([r.x, r.y])])
        if r.scenario not in self._scenarios:
            self._scenarios[r.scenario] = np.asarray(r.path_xy, float)
            path = np.column_stack([r.path_xy, np.zeros(len(r.path_xy))])
            self.rec.log(f"{root}/path", rr.LineStrips3D([path], colors=[_COLORS["axes"]],
                                                         radii=0.0015 * _extent(xy)[1]), static=True)
        self._scenarios[r.scenario] = np.vstack([self._scenarios[r.scenario], xy])
        ext = _extent(self._scenarios[r.scenario])[1]
        track_strips.growing_track(self.rec, f"{root}/{r.controller}/track", TIMELINE, r.t, r.x, r.y, color,
                                   0.004 * ext, r.controller)
        _log_pose(self.rec, f"{root}/{r.controller}/hull", r.t, r.x, r.y, r.psi, tuple(r.semi_axes), color,
                  _glyph_length(ext, r.semi_axes[0]))
        for q, (_, unit) in self.QUANTITIES.items():
            if q not in r.signals:
                continue
            entity = f"{r.scenario}/plots/{q}/{r.controller}"
            self.rec.log(entity, rr.SeriesLines(names=[series_name(f"{r.controller} {q}", unit)], colors=[color]),
                         static=True)
            self.rec.send_columns(entity, indexes=_time_index(r.t),
                                  columns=rr.Scalars.columns(scalars=np.asarray(r.signals[q], float)))
            tr, yr = _ranges(r.t, r.signals[q])
            old = self._ranges.get((r.scenario, q), (None, None))
            self._ranges[r.scenario, q] = (_merge(old[0], tr), _merge(old[1], yr))

    def _finish(self) -> None:
        for scen, xy in self._scenarios.items():
            _log_frame(self.rec, f"{scen}/world", xy)

    def blueprint(self) -> rrb.Blueprint:
        tabs = []
        for scen, xy in self._scenarios.items():
            plots = [_plot_view(f"/{scen}/plots/{q}", f"{title} [{unit}]", *self._ranges.get((scen, q), (None, None)),
                                series=len(self.colors)) for q, (title, unit) in self.QUANTITIES.items()]
            tabs.append(rrb.Horizontal(rrb.Tabs(*_map_views(f"/{scen}/world", xy, scen)), rrb.Vertical(*plots),
                                       column_shares=[3, 2], name=scen))
        return rrb.Blueprint(rrb.Tabs(*tabs) if len(tabs) > 1 else tabs[0], *self._panels(), collapse_panels=False)


def read_series(path: str | Path, group: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Read one plot group back from an ``.rrd`` file with Rerun's own reader (for tests and tools).

    Returns ``(t, {series name: values})`` sorted by time; the names carry their units (``"y_e [m]"``).
    """
    from rerun.chunk import RrdReader

    entity = f"/plots/{group}"
    names, times, rows = None, [], []
    for chunk in RrdReader(str(path)).stream().to_chunks():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        cols = batch.schema.names
        if chunk.is_static:
            col = next(c for c in cols if c.endswith("names"))
            names = batch.column(col).to_pylist()[0]
            continue
        tcol = batch.column(TIMELINE).to_numpy()
        times.append(tcol.astype("timedelta64[ns]").astype(np.int64) / 1e9 if tcol.dtype.kind == "m" else tcol / 1e9)
        scol = next(c for c in cols if c.endswith("scalars"))
        arr = batch.column(scol)
        rows.append(np.asarray(arr.flatten().to_numpy()).reshape(len(arr), -1))
    if names is None or not rows:
        raise KeyError(f"no series group {group!r} in {path}")
    t = np.concatenate(times)
    values = np.concatenate(rows)
    order = np.argsort(t, kind="stable")
    return t[order], {n: values[order, i] for i, n in enumerate(names)}
