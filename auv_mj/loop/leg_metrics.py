"""Per-leg metrics of a survey run (a path of legs, `auv_mj.guidance.legs.WaypointLegs`).

Each sample t_k (control period T) is attributed to a leg. In path following, by the virtual
target's arc length s: leg j holds s in [s_start_j, s_end_j], its straight part on the path, and
samples in a turn belong to no leg. With waypoint switching, by the guidance's active leg (the
segment between waypoints j and j+1; none once an open list is done). Closed paths fold laps onto
their legs, so laps add up per leg. Per leg, over its samples,

    rmse_y_e            sqrt(mean y_e^2)                                    [m]
    max_abs_y_e         max |y_e|                                           [m]
    overshoot_m         max(0, max of -sgn(phi) y_e): how far the vehicle went beyond the leg to the
                        outside of the turn of deflection phi that led into it (phi > 0 a left turn,
                        whose outside is y_e < 0); null for a leg no turn leads into
    time_s              T x the number of samples on the leg                 [s]

The accumulator is online (O(runs x legs) memory, no history), compiled, and works in the
metrics-only mode as well as with a log.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from auv_mj.layout import Layout

__all__ = ["LEG_TABLE", "LEG_ACCUMULATOR", "leg_table", "LegMetricsAccumulator", "leg_metrics_from_log"]

#: one row per leg: arc-length span [m] and the outward sign of the turn leading into it (0: none)
LEG_TABLE = Layout("leg_table", ("s_start", "s_end", "outward"))
#: per run and leg: sum y_e^2, max |y_e|, samples, max outward y_e, whether there is any sample
LEG_ACCUMULATOR = Layout("leg_accumulator", ("sq", "max_abs", "count", "outward_max", "seen"))
_L, _A = LEG_TABLE.index, LEG_ACCUMULATOR.index


def leg_table(path, switching: bool = False) -> tuple[np.ndarray, float, bool] | None:
    """(rows (n_legs, LEG_TABLE), lap length [m], closed) of a legs path, or None for other paths.

    Path following uses the legs' straight parts on the path; waypoint switching (`switching`) the
    segments between waypoints, measured along the waypoint polyline.
    """
    legs = getattr(path, "legs", None)
    if legs is None:
        return None
    from auv_mj.guidance.legs import LEG_COLUMNS

    c = {name: j for j, name in enumerate(LEG_COLUMNS)}
    rows = np.zeros((len(legs), LEG_TABLE.size))
    if switching:
        seg = np.hypot(legs[:, c["x1"]] - legs[:, c["x0"]], legs[:, c["y1"]] - legs[:, c["y0"]])
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        rows[:, _L.s_start], rows[:, _L.s_end] = cum[:-1], cum[1:]
        length = float(cum[-1])
    else:
        rows[:, _L.s_start], rows[:, _L.s_end] = legs[:, c["s_start"]], legs[:, c["s_end"]]
        length = float(path.length)
    rows[:, _L.outward] = -np.sign(legs[:, c["turn_in"]])
    return np.ascontiguousarray(rows), length, bool(path.closed)


@njit(cache=True)
def leg_of(rows, length, closed, s):
    """Index of the leg holding arc length `s`, or -1 (a turn, or beyond the path)."""
    if closed:
        s = s - math.floor(s / length) * length
    lo, hi = 0, rows.shape[0] - 1
    if s < rows[0, _L.s_start] or s > rows[hi, _L.s_end]:
        return -1
    while lo < hi:                       # last leg with s_start <= s
        mid = (lo + hi + 1) // 2
        if rows[mid, _L.s_start] <= s:
            lo = mid
        else:
            hi = mid - 1
    return lo if s <= rows[lo, _L.s_end] else -1


@njit(cache=True)
def leg_accumulate(acc, rows, length, closed, s, leg, y1, active):
    """Add one sample of every active run: acc (n, n_legs, LEG_ACCUMULATOR); s, leg and y1 (n,).
    The leg is `leg` (the active leg, switching) where it is >= 0, else found from the arc length s."""
    for i in range(acc.shape[0]):
        if not active[i]:
            continue
        leg_accumulate_one(acc[i], rows, length, closed, s[i], leg[i], y1[i])


@njit(cache=True)
def leg_accumulate_one(acc, rows, length, closed, s, leg, e):
    """Add one sample of one run, acc (n_legs, LEG_ACCUMULATOR): cross-track error e on the active
    leg `leg` (switching) if it is >= 0, else on the leg found from the arc length s."""
    m = rows.shape[0]
    if leg >= 0:
        j = int(leg) % m if closed else int(leg)
        if j >= m:
            return          # an open list is done: the bearing is held beyond the last waypoint
    else:
        j = leg_of(rows, length, closed, s)
    if j < 0:
        return
    a = acc[j]
    a[_A.sq] += e * e
    a[_A.max_abs] = max(a[_A.max_abs], abs(e))
    a[_A.count] += 1.0
    out = rows[j, _L.outward] * e
    a[_A.outward_max] = out if a[_A.seen] == 0.0 else max(a[_A.outward_max], out)
    a[_A.seen] = 1.0


class LegMetricsAccumulator:
    """Online per-leg metrics of `n` runs on one legs path (see the module docstring)."""

    def __init__(self, n: int, period: float, table: tuple[np.ndarray, float, bool], waypoints: np.ndarray):
        self.rows, self.length, self.closed = table
        self.T = float(period)
        self.acc = np.zeros((n, len(self.rows), LEG_ACCUMULATOR.size))
        self.n_wp = len(waypoints)

    def update(self, s: np.ndarray, y1: np.ndarray, active: np.ndarray, leg: np.ndarray | None = None) -> None:
        """Add a sample: arc lengths `s` (path following) or the active legs `leg` (switching), (n,)."""
        leg = np.full(len(s), -1.0) if leg is None else np.ascontiguousarray(leg, dtype=float)
        leg_accumulate(self.acc, self.rows, self.length, self.closed, np.ascontiguousarray(s, dtype=float), leg,
                       np.ascontiguousarray(y1, dtype=float), active)

    def result(self, i: int) -> list[dict]:
        return _summaries(self.acc[i], self.rows, self.T, self.n_wp, self.closed)


def _summaries(acc, rows, T, n_wp, closed) -> list[dict]:
    out = []
    for j, a in enumerate(acc):
        n = a[_A.count]
        turned = rows[j, _L.outward] != 0.0
        out.append({
            "leg": j, "from_waypoint": j, "to_waypoint": (j + 1) % n_wp if closed else j + 1,
            "rmse_y_e": float(math.sqrt(a[_A.sq] / n)) if n else None,
            "max_abs_y_e": float(a[_A.max_abs]) if n else None,
            "overshoot_m": (float(max(a[_A.outward_max], 0.0)) if n else None) if turned else None,
            "time_s": float(n * T),
        })
    return out


def leg_metrics_from_log(path, s: np.ndarray, y_e: np.ndarray, period: float, leg: np.ndarray | None = None):
    """The per-leg metrics of one logged run (for checks): the same definitions, from arrays; `leg`
    the active leg per sample for a run with waypoint switching."""
    rows, length, closed = leg_table(path, leg is not None)  # pyright: ignore[reportGeneralTypeIssues]
    acc = np.zeros((1, len(rows), LEG_ACCUMULATOR.size))
    legs = np.full(len(s), -1.0) if leg is None else np.asarray(leg, float)
    for k in range(len(s)):
        leg_accumulate(acc, rows, length, closed, s[k:k + 1].astype(float), legs[k:k + 1],
                       y_e[k:k + 1].astype(float), np.ones(1, dtype=np.bool_))
    return _summaries(acc[0], rows, period, len(path.points), closed)
