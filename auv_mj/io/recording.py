"""Rerun recordings of runs and manoeuvres, written in bulk (``send_columns``) to ``.rrd`` files.

Entity layout (timeline ``sim_time``, seconds):

====================  ==============================================================================
``/map``              top-down 2D map: ``path`` (reference, static), ``track`` (the whole track,
                      static), ``hull`` (position and heading arrow over time), ``target`` (virtual
                      target over time)
``/world``            3D scene: ``path``, ``track``, and ``hull`` (pose over time) with its ellipsoid
``/plots/<group>``    time series, one entity per group holding several named series
====================  ==============================================================================

The recording is buffered in memory and written once; the file appears under its final name only
when complete (temp file, then rename).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from auv_mj.io.outputs import atomic_write_bytes

__all__ = ["RunRecording", "APP_ID", "read_series"]

APP_ID = "auv-mj"
TIMELINE = "sim_time"
_COLORS = {"path": (120, 190, 255), "track": (255, 200, 40), "hull": (255, 120, 40), "target": (80, 255, 120)}


class RunRecording:
    """Collects one run's data and writes it as a ``.rrd`` file.

    Parameters
    ----------
    recording_id : str
        Stable id of the run (a fixed id keeps identical runs byte-comparable).
    """

    def __init__(self, recording_id: str):
        self.rec = rr.RecordingStream(APP_ID, recording_id=recording_id, send_properties=False)
        self._memory = self.rec.memory_recording()
        self._groups: list[str] = []

    # -- static geometry -------------------------------------------------------------------------
    def reference_path(self, xy: np.ndarray) -> None:
        """The reference path as a polyline (N, 2) [m]."""
        xy = np.asarray(xy, float)
        self.rec.log("map/path", rr.LineStrips2D([xy], colors=[_COLORS["path"]], radii=0.15), static=True)
        xyz = np.column_stack([xy, np.zeros(len(xy))])
        self.rec.log("world/path", rr.LineStrips3D([xyz], colors=[_COLORS["path"]], radii=0.08), static=True)

    # -- time-indexed data ----------------------------------------------------------------------
    def vehicle(self, t: np.ndarray, x: np.ndarray, y: np.ndarray, psi: np.ndarray,
                semi_axes=(1.0, 0.4, 0.15)) -> None:
        """Hull pose over time, the track, and the hull shape."""
        t = np.asarray(t, float)
        idx = [rr.TimeColumn(TIMELINE, duration=t)]
        xy = np.column_stack([x, y])
        self.rec.log("map/track", rr.LineStrips2D([xy], colors=[_COLORS["track"]], radii=0.08), static=True)
        heading = 2.0 * semi_axes[0] * np.column_stack([np.cos(psi), np.sin(psi)])
        self.rec.send_columns("map/hull", indexes=idx,
                              columns=rr.Arrows2D.columns(origins=xy, vectors=heading))
        self.rec.log("map/hull", rr.Arrows2D.from_fields(colors=[_COLORS["hull"]], radii=0.12), static=True)
        xyz = np.column_stack([xy, np.zeros(len(t))])
        self.rec.log("world/track", rr.LineStrips3D([xyz], colors=[_COLORS["track"]], radii=0.04), static=True)
        half = 0.5 * np.asarray(psi, float)
        quat_xyzw = np.column_stack([np.zeros_like(half), np.zeros_like(half), np.sin(half), np.cos(half)])
        self.rec.send_columns("world/hull", indexes=idx,
                              columns=rr.Transform3D.columns(translation=xyz, quaternion=quat_xyzw))
        self.rec.log("world/hull/shape", rr.Ellipsoids3D(half_sizes=[semi_axes], colors=[_COLORS["hull"]],
                                                          fill_mode="solid"), static=True)

    def target(self, t: np.ndarray, x: np.ndarray, y: np.ndarray) -> None:
        """The virtual target (the guidance's point on the path) over time."""
        idx = [rr.TimeColumn(TIMELINE, duration=np.asarray(t, float))]
        self.rec.send_columns("map/target", indexes=idx, columns=rr.Points2D.columns(positions=np.column_stack([x, y])))
        self.rec.log("map/target", rr.Points2D.from_fields(colors=[_COLORS["target"]], radii=0.5), static=True)

    def series(self, group: str, t: np.ndarray, signals: Mapping[str, np.ndarray]) -> None:
        """Named time series in one plot group (``/plots/<group>``)."""
        names = list(signals)
        values = np.column_stack([np.asarray(signals[n], float) for n in names])
        entity = f"plots/{group}"
        self.rec.log(entity, rr.SeriesLines(names=names), static=True)
        self.rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=np.asarray(t, float))],
                              columns=rr.Scalars.columns(scalars=values))
        self._groups.append(group)

    # -- output -----------------------------------------------------------------------------------
    def blueprint(self) -> rrb.Blueprint:
        """Default layout: the map on the left, one plot per group on the right, 3D in a tab."""
        plots = [rrb.TimeSeriesView(origin=f"/plots/{g}", name=g.replace("_", " ")) for g in self._groups]
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Tabs(rrb.Spatial2DView(origin="/map", name="map (top-down)"),
                         rrb.Spatial3DView(origin="/world", name="3D")),
                rrb.Vertical(*plots) if plots else rrb.TextDocumentView(origin="/"),
                column_shares=[3, 2],
            ),
            rrb.TimePanel(state="collapsed"),
            collapse_panels=True,
        )

    def save(self, path: str | Path) -> Path:
        """Write the ``.rrd`` file atomically (temp name, then rename); returns its path."""
        path = Path(path)
        self.rec.send_blueprint(self.blueprint(), make_active=True, make_default=True)
        self.rec.flush()
        atomic_write_bytes(path, self._memory.drain_as_bytes())
        self.rec.disconnect()
        return path


def read_series(path: str | Path, group: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Read one plot group back from an ``.rrd`` file with Rerun's own reader (for tests and tools).

    Returns ``(t, {name: values})`` sorted by time.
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
