"""Every built-in survey scenario with every controller, closed loop on the analytic plant (short
versions of the scenarios: a few legs and turns each): within a stated cross-track bound of the
legs after each turn, in path following and with MSS-style waypoint switching for los, ilos and
alos; per-leg metrics agree with the logged run; the Rerun map shows the legs and turns."""

from __future__ import annotations

import numpy as np
import pytest

import auv_mj.controllers as controllers
from auv_mj.guidance.legs import distance_from_legs
from auv_mj.io import artifacts
from auv_mj.loop.leg_metrics import leg_metrics_from_log
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import simulate

#: short versions: lawnmower 2 lines of 40 m (2 turns of 90 deg), racetrack one lap of 60 m straights
SHORT = {"lawnmower": ["path.length=40", "path.width=20", "duration=100"],
         "racetrack": ["path.length=60", "path.width=40", "duration=180"]}
#: path following: max |y_e| [m] on every leg after a turn (measured 0.78 / 0.19 / 0.10 / 0.18 m on
#: the lawnmower, 0.50 / 0.09 / 0.07 / 0.01 m on the racetrack)
BOUND = {"pd": 1.0, "smc": 0.3, "tsmc": 0.3, "sta-sosmc": 0.3}
#: waypoint switching (R_switch = 5 m): the vehicle leaves each leg 5 m before its end, so |y_e| on
#: the new leg starts near 5 m; the overshoot beyond the new leg, to the outside of the turn, stays
#: below this (measured up to 0.39 m LOS, 1.51 m ILOS, 1.88 m ALOS: their integrators learn from
#: the switching transient)
SWITCH_OVERSHOOT = 2.5


def _poly_distance(xy, points, closed):
    ring = np.vstack([points, points[:1]]) if closed else points
    best = np.full(len(xy), np.inf)
    for a, b in zip(ring[:-1], ring[1:], strict=False):
        ab = b - a
        t = np.clip(((xy - a) @ ab) / (ab @ ab), 0.0, 1.0)
        best = np.minimum(best, np.hypot(*(xy - (a + t[:, None] * ab)).T))
    return best


@pytest.mark.parametrize("controller", controllers.CONTROLLERS)
@pytest.mark.parametrize("scenario", list(SHORT))
def test_path_following_stays_within_the_bound_after_each_turn(scenario, controller):
    s = load_scenario(scenario, [f"controller.name={controller}", *SHORT[scenario]])
    path = s.make_path()
    (r,) = simulate([s], plant="analytic")
    assert r.status == "ok"
    legs = r.metrics["legs"]
    assert len(legs) == len(path.legs) and all(leg["time_s"] > 0 for leg in legs)
    after_turn = [leg for leg in legs if leg["overshoot_m"] is not None]
    assert len(after_turn) == len(path.turns)          # each turn leads into a leg
    for leg in after_turn:
        assert leg["max_abs_y_e"] <= BOUND[controller], leg
        assert leg["overshoot_m"] <= BOUND[controller], leg
    # the whole track (up to the end of the path) stays within the corner cut of the planned legs
    # (the path's own largest distance from them) plus the controller's bound
    keep = slice(None) if path.closed else r.log["s"] <= path.length
    xy = np.column_stack([r.log["x"], r.log["y"]])[keep]
    # the corner cut: the turn's point on the bisector is E sin(theta/2) from either leg (theta the
    # interior angle, E the corner distance); the sampled path is nowhere farther from the legs
    cut = max(g.corner_distance * np.cos(abs(g.deflection) / 2) for g in path.turns)
    assert distance_from_legs(path, path.closed, ds=0.05) <= cut + 1e-9
    assert _poly_distance(xy, path.points, path.closed).max() <= cut + BOUND[controller]


@pytest.mark.parametrize("law", ["los", "ilos", "alos"])
@pytest.mark.parametrize("controller", controllers.CONTROLLERS)
@pytest.mark.parametrize("scenario", list(SHORT))
def test_waypoint_switching_flies_every_leg(scenario, controller, law):
    s = load_scenario(scenario, [f"controller.name={controller}", *SHORT[scenario], f"guidance.law={law}",
                                 "guidance.switching=along-track"])
    path = s.make_path()
    (r,) = simulate([s], plant="analytic")
    assert r.status == "ok"
    legs = r.metrics["legs"]
    assert all(leg["time_s"] > 0 for leg in legs)        # every leg became active
    for leg in legs[1:]:
        assert leg["overshoot_m"] <= SWITCH_OVERSHOOT, leg
    # on the polyline: never farther from the legs than R_switch plus the overshoot bound
    keep = r.log["s"] <= sum(np.hypot(*np.diff(np.vstack([path.points, path.points[:1]]) if path.closed
                                               else path.points, axis=0).T))
    xy = np.column_stack([r.log["x"], r.log["y"]])[keep]
    assert _poly_distance(xy, path.points, path.closed).max() <= s.guidance.switch_radius + SWITCH_OVERSHOOT


@pytest.mark.parametrize("switching", ["off", "along-track"])
def test_leg_metrics_agree_with_the_log(switching, tmp_path):
    extra = [] if switching == "off" else ["guidance.law=ilos", f"guidance.switching={switching}"]
    s = load_scenario("lawnmower", ["controller.name=smc", *SHORT["lawnmower"], *extra])
    (r,) = simulate([s], plant="analytic")
    leg = None
    if switching != "off":
        # the active leg, read off the log: the leg whose line holds the target (x_t, y_t) (the
        # three legs of the short lawnmower lie on distinct lines), and the list is done once the
        # last leg comes within R_switch of the last waypoint
        P = s.make_path().points
        m = len(P) - 1
        t_xy = np.column_stack([r.log["x_t"], r.log["y_t"]])
        off = []
        for a, b in zip(P[:-1], P[1:], strict=False):
            u = (b - a) / np.hypot(*(b - a))
            off.append(np.abs((t_xy - a) @ np.array([-u[1], u[0]])))
        off = np.array(off)
        leg = np.argmin(off, axis=0).astype(float)
        assert np.all(off.min(axis=0) < 1e-9) and np.all(np.diff(leg) >= 0)
        total = float(np.sum(np.hypot(*np.diff(s.make_path().points, axis=0).T)))
        done = (leg == m - 1) & (r.log["s"] > total - s.guidance.switch_radius)
        assert done.any()
        leg[int(np.argmax(done)):] = m
    again = leg_metrics_from_log(s.make_path(), r.log["s"], r.log["y_e"], s.control_period, leg)
    assert again == r.metrics["legs"]
    # by hand for one leg: the samples whose s lies on leg 2's span
    path = s.make_path()
    if switching == "off":
        lo, hi = path.legs[2, 0], path.legs[2, 1]
        on = (r.log["s"] >= lo) & (r.log["s"] <= hi)
        y = r.log["y_e"][on]
        leg = r.metrics["legs"][2]
        assert leg["rmse_y_e"] == pytest.approx(np.sqrt(np.mean(y**2)), rel=1e-12)
        assert leg["max_abs_y_e"] == pytest.approx(np.abs(y).max(), rel=1e-12)
        assert leg["time_s"] == pytest.approx(on.sum() * s.control_period)
        # leg 2 is entered through the turn at waypoint 2: its deflection is turn_in (> 0 left)
        outward = -np.sign(path.legs[2, 7])
        assert leg["overshoot_m"] == pytest.approx(max(0.0, (outward * y).max()), abs=1e-15)
    # the map of the recording holds the planned legs, the waypoints and the turns
    out = artifacts.write_run(r, tmp_path / "run")
    from rerun.chunk import RrdReader

    entities = {c.entity_path for c in RrdReader(str(out / "run.rrd")).stream().to_chunks()}
    assert {"/world/path/legs", "/world/path/waypoints", "/world/path/turns"} <= entities


def test_lawnmower_from_a_waypoint_csv(tmp_path):
    """The issue's case: a lawnmower with 90-degree corners from a CSV, flown as legs, stays within
    the turns' corner cut of the planned legs plus the controller's bound (the spline through the
    same points strayed 18.6 m from them)."""
    from auv_mj.guidance.legs import lawnmower_waypoints

    pts = lawnmower_waypoints(60.0, 40.0, 20.0)
    (tmp_path / "lines.csv").write_text("x,y\n" + "\n".join(f"{x:g},{y:g}" for x, y in pts) + "\n")
    (tmp_path / "mission.toml").write_text('name = "csv-survey"\nduration = 230.0\n[path]\ntype = "waypoints"\n'
                                           'csv = "lines.csv"\nturn_radius = 7.5\n[controller]\nname = "smc"\n')
    s = load_scenario(str(tmp_path / "mission.toml"))
    path = s.make_path()
    assert len(path.turns) == 4 and path.length < 230.0
    (r,) = simulate([s], plant="analytic")
    keep = r.log["s"] <= path.length
    xy = np.column_stack([r.log["x"], r.log["y"]])[keep]
    cut = max(g.corner_distance * np.cos(abs(g.deflection) / 2) for g in path.turns)   # 2.27 m
    assert _poly_distance(xy, path.points, False).max() <= cut + BOUND["smc"]
    assert all(leg["max_abs_y_e"] <= BOUND["smc"] for leg in r.metrics["legs"])
