"""The line strips of a recording, as index arrays and Arrow arrays built in one go: the growing
track (`growing_track`: the track flown up to each of `GROW_UPDATES` times, `growing_strips`, through
the samples its line needs, `kept_samples`) and the navigation filter's 1-sigma ellipses
(`ellipse_points`), handed to Rerun as the arrays it makes of lists of strips (`strips_array`), for
`auv_mj.io.recording`.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import rerun as rr

from auv_mj.jit import kernel

__all__ = ["GROW_UPDATES", "GROW_POINTS", "GROW_TOLERANCE", "GROW_CHORD", "growing_track", "kept_samples",
           "growing_strips", "strips_array", "ellipse_points"]

#: the growing track: at most this many updates, each with at most `GROW_POINTS` points
GROW_UPDATES, GROW_POINTS = 400, 1500
#: the growing track's samples are thinned to those its line needs: every dropped sample lies within
#: this fraction of the line's radius of the line drawn (`kept_samples`)
GROW_TOLERANCE = 0.02
#: the longest chord of the thinned track, in samples (bounds the thinning's work on a straight track)
GROW_CHORD = 512


@kernel
def _thin(x, y, tol, chord, keep) -> int:
    """`kept_samples` into ``keep[:m]``; returns m."""
    n = x.size
    keep[0] = 0
    m, a, e = 1, 0, 1
    tol2 = tol * tol
    while e < n:
        ok = e - a <= chord
        ax, ay = x[a], y[a]
        dx, dy = x[e] - ax, y[e] - ay
        ll = dx * dx + dy * dy
        i = a + 1
        while ok and i < e:   # every sample between the chord's ends within tol of it
            px, py = x[i] - ax, y[i] - ay
            u = 0.0
            if ll > 0.0:
                u = min(max((px * dx + py * dy) / ll, 0.0), 1.0)
            qx, qy = px - u * dx, py - u * dy
            ok = qx * qx + qy * qy <= tol2   # (False for NaN: samples beside a NaN are kept)
            i += 1
        if ok:
            e += 1
        else:   # the chord to e - 1 is the longest that holds: keep its end, start the next there
            a = e - 1
            keep[m] = a
            m += 1
            e = a + 1
    if keep[m - 1] != n - 1:
        keep[m] = n - 1
        m += 1
    return m


def kept_samples(x: np.ndarray, y: np.ndarray, tol: float) -> np.ndarray:
    """The samples (indices, increasing, the first and the last among them) of the track (x, y) that
    its line needs within `tol`: from each kept sample the chord goes to the farthest sample (at most
    `GROW_CHORD` on) such that every sample between lies within `tol` of it, and that sample is kept.

    Every prefix of the track is then drawn within `tol` too: a strip ending at sample k runs
    through the kept samples up to k and then k itself, and that last chord was one the thinning
    checked (its end lies between the ends of an accepted chord)."""
    x, y = np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(y, dtype=float)
    if x.size < 3:
        return np.arange(x.size, dtype=np.int64)
    keep = np.empty(x.size, np.int64)
    return keep[: _thin(x, y, float(tol), GROW_CHORD, keep)].copy()


def growing_strips(n: int, kept: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The growing track of `n` samples as indices: the updates `at` (`GROW_UPDATES` at most, evenly
    spaced, the last sample among them), and for update ``at[j]`` the samples
    ``index[offsets[j]:offsets[j + 1]]`` of its strip: the `kept` samples (default: all) up to it and
    then its own, thinned to `GROW_POINTS` evenly spaced ones of those (rounded to the nearest; the
    first and its own exact) when there are more.

    With every sample kept, the same indices as
    ``np.unique(np.append(np.linspace(0, k, min(k + 1, GROW_POINTS)).round(), k))`` per update k (tested),
    without a loop: below `GROW_POINTS` samples that is ``0..k``; above, the rounded points of
    ``linspace`` are ``i * (k / (GROW_POINTS - 1))`` (numpy's formula) with the last set to k exactly,
    steps over 1 sample apart (no duplicates to drop).
    """
    at = np.unique(np.linspace(0, n - 1, min(n, GROW_UPDATES)).round().astype(np.int64))
    kept = np.arange(n, dtype=np.int64) if kept is None else np.asarray(kept, dtype=np.int64)
    count = np.searchsorted(kept, at, side="right")   # kept samples up to each update (the first is kept)
    own = kept[count - 1] != at                        # the update's own sample is not among them
    length = count + own                               # a strip's samples before the cap
    sizes = np.minimum(length, GROW_POINTS)
    offsets = np.zeros(at.size + 1, np.int64)
    np.cumsum(sizes, out=offsets[1:])
    pos = np.arange(offsets[-1], dtype=np.int64) - np.repeat(offsets[:-1], sizes)   # 0..size-1 per strip
    long = length > GROW_POINTS
    if long.any():
        rows = np.flatnonzero(long)
        last = (length[rows] - 1).astype(float)
        thin = (np.arange(GROW_POINTS, dtype=float)[None, :] * (last / (GROW_POINTS - 1))[:, None]).round()
        thin[:, -1] = last
        where = offsets[rows][:, None] + np.arange(GROW_POINTS)[None, :]
        pos[where.ravel()] = thin.astype(np.int64).ravel()
    # position p of strip j: the p-th kept sample, or (past those) the update's own
    index = np.where(pos < np.repeat(count, sizes), kept[np.minimum(pos, kept.size - 1)], np.repeat(at, sizes))
    return at, index, offsets


def strips_array(x: np.ndarray, y: np.ndarray, index: np.ndarray, offsets: np.ndarray) -> pa.ListArray:
    """The Arrow array of the line strips through the points ``(x, y, 0)[index[offsets[j]:offsets[j+1]]]``
    (what ``rr.LineStrips3D.columns(strips=[...])`` makes of the strips as (M, 3) float arrays, built in one go)."""
    xyz = np.zeros((index.size, 3), np.float32)
    xyz[:, 0], xyz[:, 1] = x[index], y[index]
    kind = rr.components.LineStrip3DBatch._ARROW_DATATYPE
    points = pa.FixedSizeListArray.from_arrays(pa.array(xyz.ravel()), type=kind.value_type)  # pyright: ignore[reportOptionalMemberAccess]
    return pa.ListArray.from_arrays(pa.array(offsets.astype(np.int32)), points, type=kind)


def ellipse_points(xy: np.ndarray, cov: np.ndarray, at: np.ndarray, n: int = 37) -> np.ndarray:
    """The 1-sigma ellipses (len(at), n, 2) of the covariances ``cov[at]`` (2, 2) around ``xy[at]``:
    a circle of `n` points (closed) through each one's eigenvectors scaled by the square roots of
    its eigenvalues (a loop's arithmetic, one stacked call per step: the same numbers, tested)."""
    a = np.linspace(0.0, 2.0 * np.pi, n)
    w, v = np.linalg.eigh(cov[at])
    scaled = np.sqrt(np.maximum(w, 0.0))[:, :, None] * np.vstack([np.cos(a), np.sin(a)])[None]
    return xy[at][:, None, :] + np.swapaxes(v @ scaled, 1, 2)


def growing_track(rec: rr.RecordingStream, entity: str, timeline: str, t, x, y, color, radius: float,
                  label: str | None = None) -> None:
    """The track flown up to each time: a line strip (of `radius`, scene units) logged at
    `GROW_UPDATES` times at most (on `timeline`), each the track from the start to that time through
    the samples it needs to be drawn within `GROW_TOLERANCE` of its radius (`kept_samples`: a
    twentieth of a pixel where the line is 5 pixels wide, at any zoom), `GROW_POINTS` points at
    most (its last point exact; `growing_strips`)."""
    t, x, y = (np.asarray(a, float) for a in (t, x, y))
    n = t.size
    if n == 0:
        return
    at, index, offsets = growing_strips(n, kept_samples(x, y, GROW_TOLERANCE * radius))
    rec.log(entity, rr.LineStrips3D.from_fields(colors=[color], radii=radius, labels=[label] if label else None),
            static=True)
    rec.send_columns(entity, indexes=[rr.TimeColumn(timeline, duration=t[at])],
                     columns=rr.LineStrips3D.columns(strips=strips_array(x, y, index, offsets)))
