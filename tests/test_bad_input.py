"""The bad-input corpus: every subcommand, every kind of input, one table.

Each case runs ``auv_mj.cli.main`` in-process (a few through a subprocess) and asserts the contract
for bad input: exit status 2, exactly one line on stderr, that line naming the culprit (the option
the user typed, or the file), no traceback, and nothing left behind (the files of the test folder,
with their contents, are exactly what they were before; no ``runs/`` folder appears).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from auv_mj import cli
from auv_mj.io.folder_lock import LOCK
from auv_mj.io.outputs import OutputFolder
from auv_mj.physics.vehicle import VEHICLE_DIR
from auv_mj.tuning import session

VEHICLE = (Path(VEHICLE_DIR) / "flatfish-185.toml").read_text()
SCN = 'name = "t"\npath = "circle"\nduration = 5.0\ndt = 0.05\ncontrol_period = 0.05\n'
WP = 'name = "wp"\nduration = 5.0\n[path]\ntype = "waypoints"\ncsv = "wp.csv"\n'
BEST = '[controller]\nname = "{name}"\n[controller.gains]\n{gains}\n'
#: the tuning behind the checkpoint cases (run once per session, see `tuned`)
TUNE = ["tune", "scn.toml", "--controller", "pd", "--population", "2", "--iterations", "2", "--plant", "analytic",
        "--executor", "serial"]


@dataclass
class Case:
    id: str
    argv: list[str]
    fragment: str                     # must appear in the one stderr line (names the culprit)
    files: dict[str, str] = field(default_factory=dict)   # written into the test folder first
    setup: str | None = None          # a named preparation (see `_prepare`)
    subprocess: bool = False


def _c(id, argv, fragment, files=None, setup=None, subprocess=False):
    return Case(id, argv.split() if isinstance(argv, str) else argv, fragment, files or {}, setup, subprocess)


def _scn(extra: str = "", base: str = SCN) -> str:
    return base + extra


CASES = [
    # -- top level and usage ---------------------------------------------------------------
    _c("no-command", "", "the following arguments are required: COMMAND"),
    _c("unknown-command", "fly", "invalid choice: 'fly'"),
    _c("unknown-top-option", "--bogus list scenarios", "unrecognized arguments: --bogus"),
    _c("list-unknown", "list foo", "auv-mj list: error: argument what: invalid choice: 'foo'"),
    _c("list-missing", "list", "auv-mj list: error: the following arguments are required: what"),
    _c("run-unknown-option", "run circle --colour red", "auv-mj run: error: unrecognized arguments: --colour"),
    _c("run-missing-scenario", "run", "auv-mj run: error: the following arguments are required: SCENARIO"),
    _c("view-missing-file", "view {d}/nothing.rrd", "nothing.rrd: file not found"),
    _c("verify-not-a-folder", "verify {d}/nothing", "nothing: not a folder"),
    _c("bench-unknown-section", "bench --only plant,gpu", "--only: unknown section(s) gpu"),
    # -- run: options ----------------------------------------------------------------------
    _c("run-unknown-scenario", "run nowhere", "SCENARIO: unknown scenario 'nowhere'"),
    _c("run-missing-scenario-file", "run {d}/none.toml", "none.toml: file not found"),
    _c("run-controller", "run circle --controller foo", "--controller: unknown controller 'foo'"),
    _c("run-seed-negative", "run circle --seed -1", "--seed must be >= 0 (got -1)"),
    _c("run-seed-text", "run circle --seed one", "argument --seed: invalid int value: 'one'"),
    _c("run-duration-zero", "run circle --duration 0", "argument --duration: expected a finite number > 0"),
    _c("run-duration-negative", "run circle --duration -5", "argument --duration: expected a finite number > 0"),
    _c("run-duration-text", "run circle --duration soon", "argument --duration: expected a number > 0"),
    _c("run-duration-inf", "run circle --duration inf", "argument --duration: expected a finite number > 0"),
    _c("run-duration-below-period", "run circle --duration 0.01",
       "--duration: must be at least one control period (0.05 s) (got 0.01)"),
    _c("run-plant", "run circle --plant gpu", "argument --plant: invalid choice: 'gpu'"),
    _c("run-set-no-equals", "run circle --set duration", "--set duration: expects KEY=VALUE"),
    _c("run-set-empty-key", "run circle --set =3", "--set =3: bad key"),
    _c("run-set-unknown-key", "run circle --set colour=red", "--set colour=red: unknown key colour"),
    _c("run-set-wrong-type", "run circle --set duration=[1,2]", "--set duration=[1,2]: duration: must be a number"),
    _c("run-set-negative-seed", "run circle --set seed=-1", "--set seed=-1: seed: must be in [0, 2^63)"),
    _c("run-set-negative-gain", "run circle --set controller.gains.k_p=-1", "--set controller.gains.k_p=-1"),
    _c("run-set-dt-period", "run circle --set dt=0.03", "--set dt=0.03: control_period: must be a whole multiple"),
    _c("run-set-not-a-table", "run circle --set duration.x=1",
       "--set duration.x=1: duration.x: 'duration' is not a table"),
    _c("run-set-unparsable", "run circle --set duration=1.2.3$", "--set duration=1.2.3$: duration: cannot parse value"),
    _c("run-set-unknown-gain", "run circle --set controller.gains.zeta=1", "unknown gain zeta for controller 'pd'"),
    _c("run-set-allocation", "run circle --set controller.allocation=magic", "controller.allocation: must be one of"),
    _c("run-set-guidance-law", "run circle --set guidance.law=warp", "--set guidance.law=warp"),
    _c("run-set-preset", "run circle --set disturbance.preset=storm",
       "disturbance.preset: must be one of none, paper, robust"),
    _c("run-set-current", "run circle --set disturbance.current=[9,0]", "disturbance.current[0]: must be in"),
    _c("run-set-path", "run circle --set path=spiral",
       "--set path=spiral: path.type: unknown path 'spiral'"),
    _c("run-set-vehicle", "run circle --set vehicle=submarine",
       "--set vehicle=submarine: vehicle: unknown vehicle 'submarine'"),
    # -- gains files -----------------------------------------------------------------------
    _c("gains-missing-file", "run circle --gains {d}/g.toml", "--gains {d}/g.toml: file not found"),
    _c("gains-unknown-table", "run circle --gains {d}/g.toml", "g.toml: lqr: unknown controller 'lqr'",
       {"g.toml": "[lqr]\nq = 1.0\n"}),
    _c("gains-no-entry", "run circle --gains {d}/g.toml", "--gains {d}/g.toml: no gains for controller 'pd'",
       {"g.toml": "[smc]\nK = 1.0\n[tsmc]\nK = 1.0\n"}),
    _c("gains-bad-value", "run circle --gains {d}/g.toml", "g.toml: pd.k_p: must be in",
       {"g.toml": "[pd]\nk_p = -3.0\n"}),
    _c("gains-unknown-gain", "run circle --gains {d}/g.toml", "g.toml: pd: unknown gain zeta",
       {"g.toml": "[pd]\nzeta = 3.0\n"}),
    _c("gains-not-a-table", "run circle --gains {d}/g.toml", "g.toml: pd: expected a table of gains",
       {"g.toml": "pd = 3\n"}),
    _c("gains-syntax", "run circle --gains {d}/g.toml", "g.toml: TOML syntax error", {"g.toml": "[pd\n"}),
    _c("gains-best-unknown-controller", "run circle --gains {d}/best.toml",
       "best.toml: controller.name: unknown controller 'lqr'", {"best.toml": BEST.format(name="lqr", gains="q = 1")}),
    _c("gains-best-no-name", "run circle --gains {d}/best.toml", "best.toml: controller: [controller] needs a name",
       {"best.toml": "[controller]\nx = 1\n"}),
    _c("gains-best-bad-gain", "run circle --gains {d}/best.toml", "best.toml: controller.gains.K: must be in",
       {"best.toml": BEST.format(name="smc", gains="K = -1.0")}),
    # -- scenario files --------------------------------------------------------------------
    _c("scenario-syntax", "run {d}/bad.toml", "bad.toml: TOML syntax error", {"bad.toml": "name = \n"}),
    _c("scenario-no-name", "run {d}/bad.toml", "bad.toml: name: missing key", {"bad.toml": "duration = 5.0\n"}),
    _c("scenario-unknown-key", "run {d}/bad.toml", "bad.toml: unknown key colour", {"bad.toml": _scn("colour = 1\n")}),
    _c("scenario-wrong-type", "run {d}/bad.toml", "bad.toml: seed: must be an integer",
       {"bad.toml": _scn('seed = "x"\n')}),
    _c("scenario-duration-zero", "run {d}/bad.toml", "bad.toml: duration: must be in (0.0, 1000000.0]",
       {"bad.toml": SCN.replace("duration = 5.0", "duration = 0.0")}),
    _c("scenario-duration-below-period", "run {d}/bad.toml", "bad.toml: duration: must be at least one control",
       {"bad.toml": SCN.replace("duration = 5.0", "duration = 0.01")}),
    _c("scenario-period-multiple", "run {d}/bad.toml", "bad.toml: control_period: must be a whole multiple",
       {"bad.toml": SCN.replace("control_period = 0.05", "control_period = 0.07")}),
    _c("scenario-integrator", "run {d}/bad.toml", "bad.toml: integrator: must be one of",
       {"bad.toml": _scn('integrator = "leapfrog"\n')}),
    _c("scenario-initial-state", "run {d}/bad.toml", "bad.toml: initial_state: must be a list of 6 values",
       {"bad.toml": _scn("initial_state = [0, 0]\n")}),
    _c("scenario-unknown-vehicle", "run {d}/bad.toml", "bad.toml: vehicle: unknown vehicle 'submarine'",
       {"bad.toml": _scn('vehicle = "submarine"\n')}),
    _c("scenario-missing-vehicle-file", "run {d}/bad.toml", "bad.toml: vehicle: vehicle file not found",
       {"bad.toml": _scn('vehicle = "nothere.toml"\n')}),
    _c("scenario-unknown-path", "run {d}/bad.toml", "bad.toml: path",
       {"bad.toml": SCN.replace('path = "circle"', 'path = "spiral"')}),
    _c("scenario-path-type", "run {d}/bad.toml", "bad.toml: path",
       {"bad.toml": 'name = "t"\nduration = 5.0\n[path]\ntype = "hexagon"\n'}),
    _c("scenario-path-radius", "run {d}/bad.toml", "bad.toml: path.radius",
       {"bad.toml": 'name = "t"\nduration = 5.0\n[path]\ntype = "circle"\nradius = -5.0\n'}),
    _c("scenario-unknown-controller", "run {d}/bad.toml", "bad.toml: controller.name: unknown controller 'lqr'",
       {"bad.toml": _scn('[controller]\nname = "lqr"\n')}),
    _c("scenario-bad-gain", "run {d}/bad.toml", "bad.toml: controller.gains.k_d: must be in",
       {"bad.toml": _scn("[controller.gains]\nk_d = -1.0\n")}),
    _c("scenario-guidance-key", "run {d}/bad.toml", "bad.toml: unknown key guidance.warp",
       {"bad.toml": _scn("[guidance]\nwarp = 9\n")}),
    _c("scenario-guidance-speed", "run {d}/bad.toml", "bad.toml: guidance.speed",
       {"bad.toml": _scn("[guidance]\nspeed = -1.0\n")}),
    _c("scenario-disturbance-bias", "run {d}/bad.toml", "bad.toml: disturbance.bias: must be in",
       {"bad.toml": _scn("[disturbance]\nbias = 50.0\n")}),
    _c("scenario-metrics-band", "run {d}/bad.toml", "bad.toml: metrics.settling_band: must be in",
       {"bad.toml": _scn("[metrics]\nsettling_band = 0.0\n")}),
    _c("scenario-base-dir", "run {d}/bad.toml", "bad.toml: unknown key base_dir",
       {"bad.toml": _scn('base_dir = "/"\n')}),
    # -- waypoint files --------------------------------------------------------------------
    _c("waypoints-missing-csv", "run {d}/wp.toml", "wp.csv", {"wp.toml": WP}),
    _c("waypoints-no-y", "run {d}/wp.toml", "wp.csv", {"wp.toml": WP, "wp.csv": "x,z\n0,0\n10,0\n20,5\n"}),
    _c("waypoints-not-a-number", "run {d}/wp.toml", "wp.csv",
       {"wp.toml": WP, "wp.csv": "x,y\n0,0\n10,abc\n20,5\n"}),
    _c("waypoints-short-row", "run {d}/wp.toml", "wp.csv", {"wp.toml": WP, "wp.csv": "x,y\n0,0\n10\n20,5\n"}),
    _c("waypoints-one-point", "run {d}/wp.toml", "wp.csv", {"wp.toml": WP, "wp.csv": "x,y\n0,0\n"}),
    _c("waypoints-empty", "run {d}/wp.toml", "wp.csv", {"wp.toml": WP, "wp.csv": ""}),
    _c("waypoints-inline-bad", "run {d}/bad.toml", "bad.toml: path",
       {"bad.toml": 'name = "t"\nduration = 5.0\n[path]\ntype = "waypoints"\npoints = [[0, 0]]\n'}),
    _c("waypoints-both", "run {d}/bad.toml", "bad.toml: path.csv: give either 'points' or 'csv'",
       {"bad.toml": 'name = "t"\nduration = 5.0\n[path]\ntype = "waypoints"\ncsv = "a.csv"\n'
                    'points = [[0, 0], [1, 1]]\n'}),
    # -- survey paths and waypoint legs (lawnmower, racetrack, legs/spline, switching) -------------
    _c("lawnmower-spacing", "run lawnmower --set path.spacing=-5", "--set path.spacing=-5: path.spacing: must be"),
    _c("lawnmower-width", "run lawnmower --set path.width=0", "--set path.width=0: path.width: width 0 m holds one"),
    _c("lawnmower-radius-fit", "run lawnmower --set path.turn_radius=15",
       "--set path.turn_radius=15: path.turn_radius: 15 m does not fit between waypoints"),
    _c("lawnmower-radius-negative", "run lawnmower --set path.turn_radius=-1", "path.turn_radius: must be a finite"),
    _c("lawnmower-first-turn", "run lawnmower --set path.first_turn=up", "path.first_turn: must be 'left' or"),
    _c("lawnmower-unknown", "run lawnmower --set path.colour=1", "unknown parameter 'colour' for path 'lawnmower'"),
    _c("random-length", "run random --set path.length=0", "--set path.length=0: path.length: must be in (0, 100000]"),
    _c("random-segment", "run random --set path.segment=500", "path.segment: must be in (0, length = 300]"),
    _c("random-seed", "run random --set path.seed=-1", "path.seed: must be an integer in [0, 2^63)"),
    _c("random-min-radius", "run random --set path.min_radius=1.0",
       "path.min_radius: must be >= 1.611 m, the steady turning radius of flatfish-185"),
    _c("random-unknown", "run random --set path.radius=3", "unknown parameter 'radius' for path 'random'"),
    _c("lawnmower-clothoid", "run lawnmower --set path.clothoid_length=-2", "path.clothoid_length: must be"),
    _c("racetrack-direction", "run racetrack --set path.direction=up", "path.direction: must be 'left' or 'right'"),
    _c("waypoints-shape", "run {d}/bad.toml", "bad.toml: path.shape: must be one of legs, spline (got 'zigzag')",
       {"bad.toml": 'name = "w"\nduration = 5.0\n[path]\ntype = "waypoints"\npoints = [[0, 0], [50, 0], [50, 50]]\n'
                    'shape = "zigzag"\n'}),
    _c("waypoints-turn-radius", "run {d}/bad.toml", "bad.toml: path.turn_radius: 40 m does not fit",
       {"bad.toml": 'name = "w"\nduration = 5.0\n[path]\ntype = "waypoints"\npoints = [[0, 0], [50, 0], [50, 50]]\n'
                    'turn_radius = 40.0\n'}),
    _c("switching-mode", "run lawnmower --set guidance.switching=sometimes", "guidance.switching: must be one of"),
    _c("switching-radius", "run lawnmower --set guidance.switch_radius=-1", "guidance.switch_radius: must be in"),
    _c("switching-law", "run circle --set guidance.switching=circle", "guidance.switching: must be 'off' with law"),
    # -- trajectory tracking, robust disturbances, reaching starts --------------------------------
    _c("guidance-mode", "run circle --set guidance.mode=racing",
       "--set guidance.mode=racing: guidance.mode: must be one of path-following, trajectory-tracking"),
    _c("guidance-time-law", "run circle --set guidance.time_law=warp", "guidance.time_law: must be one of speed,"),
    _c("guidance-amplitude", "run circle --set guidance.amplitude=-5", "guidance.amplitude: must be in (0, 1e6] m"),
    _c("guidance-omega", "run circle --set guidance.omega=-1", "guidance.omega: must be in (0, 100]"),
    _c("guidance-k-x", "run circle --set guidance.k_x=-1", "guidance.k_x: must be in (0, 10] 1/s (got -1.0)"),
    _c("guidance-speed-margin", "run circle --set guidance.speed_margin=-0.5", "guidance.speed_margin: must be in"),
    _c("scenario-tracking-mode", "run {d}/bad.toml", "bad.toml: guidance.mode: must be one of",
       {"bad.toml": _scn('[guidance]\nmode = "tracking"\n')}),
    _c("fault-fraction", "run circle --set disturbance.fault_fraction=2", "disturbance.fault_fraction: must be in"),
    _c("fault-window", "run circle --set disturbance.fault_window=[0.8,0.2]",
       "disturbance.fault_window: must be [t0, t1] with t0 <= t1"),
    _c("uncertainty-distribution", "run circle --set disturbance.uncertainty_distribution=cauchy",
       "disturbance.uncertainty_distribution: must be one of fixed, uniform, normal"),
    _c("current-max", "run circle --set disturbance.current_max=-1", "disturbance.current_max: must be in"),
    _c("uncertainty-range", "run circle --set disturbance.uncertainty=9", "disturbance.uncertainty: must be in"),
    _c("noise-heading", "run circle --set disturbance.noise.heading=-1", "disturbance.noise.heading: must be in"),
    _c("scenario-robust-typo", "run {d}/bad.toml", "bad.toml: disturbance.preset: must be one of none, paper, robust",
       {"bad.toml": _scn('[disturbance]\npreset = "robustt"\n')}),
    _c("start-unknown", "run circle --set start.x=1", "--set start.x=1: unknown key start.x"),
    _c("start-cross-track", "run circle --set start.cross_track=-1e9", "start.cross_track: must be in"),
    _c("start-heading", "run circle --set start.heading_error_deg=400", "start.heading_error_deg: must be in"),
    _c("start-speed", "run circle --set start.speed=-3", "start.speed: must be in [0.0, 5.0] m/s"),
    _c("reproduce-dt-zero", "reproduce --dt 0", "argument --dt: expected a finite number > 0"),
    _c("reproduce-dt-divide", "reproduce --dt 0.03", "--dt must be in [0.001, 0.05] s and divide"),
    _c("reproduce-seeds-huge", "reproduce --seeds 200000", "--seeds must be in [1, 100000]"),
    # -- view (a file that exists; no display in the test environment) ---------------------------
    _c("view-no-display", "view {d}/r.rrd", "no display (DISPLAY and WAYLAND_DISPLAY are unset); use `auv-mj "
       "view --web", {"r.rrd": "x"}),
    _c("view-web-port", "view {d}/r.rrd --web --web-port 70000", "--web-port must be in [1, 65535]", {"r.rrd": "x"}),
    _c("view-grpc-port", "view {d}/r.rrd --web --grpc-port 0", "--grpc-port must be in [1, 65535]", {"r.rrd": "x"}),
    # -- vehicle files (maneuver --vehicle and a scenario's vehicle) -----------------------------
    _c("vehicle-unknown-name", "maneuver zigzag --vehicle submarine", "--vehicle: unknown vehicle 'submarine'"),
    _c("vehicle-missing-file", "maneuver zigzag --vehicle {d}/v.toml", "v.toml: file not found"),
    _c("vehicle-negative-mass", "maneuver zigzag --vehicle {d}/v.toml", "v.toml: rigid_body.mass: value must be",
       {"v.toml": VEHICLE.replace("value = 185.0", "value = -185.0")}),
    _c("vehicle-wrong-unit", "maneuver zigzag --vehicle {d}/v.toml", "v.toml: rigid_body.mass: unit must be 'kg'",
       {"v.toml": VEHICLE.replace('value = 185.0, unit = "kg"', 'value = 185.0, unit = "lb"')}),
    _c("vehicle-missing-section", "maneuver zigzag --vehicle {d}/v.toml", "v.toml: unknown keys ['dampingx']",
       {"v.toml": VEHICLE.replace("[damping]", "[dampingx]")}),
    _c("vehicle-syntax", "maneuver zigzag --vehicle {d}/v.toml", "v.toml: TOML syntax error", {"v.toml": "[x\n"}),
    _c("vehicle-via-scenario", "run {d}/bad.toml", "v.toml: rigid_body.inertia_z: value must be",
       {"bad.toml": _scn('vehicle = "v.toml"\n'),
        "v.toml": VEHICLE.replace("value = 50.0", "value = 0.0", 1)}),
    # -- maneuver --------------------------------------------------------------------------
    _c("maneuver-unknown", "maneuver loop", "NAME: unknown manoeuvre 'loop'"),
    _c("maneuver-dt", "maneuver zigzag --dt 2", "--dt must be in (0, 1] s"),
    _c("maneuver-steps", "maneuver zigzag --dt 0.0001 --duration 1e6", "--duration/--dt gives more than 5e7"),
    _c("maneuver-duration-below-dt", "maneuver zigzag --dt 0.5 --duration 0.1", "--duration must be at least one"),
    _c("maneuver-plant", "maneuver zigzag --plant gpu", "argument --plant: invalid choice"),
    # -- compare ---------------------------------------------------------------------------
    _c("compare-controller", "compare circle --controllers pd,lqr", "--controllers: unknown controller 'lqr'"),
    _c("compare-controllers-empty", ["compare", "circle", "--controllers", ","], "--controllers: give at least one"),
    _c("compare-controllers-twice", "compare circle --controllers pd,pd", "--controllers: a controller is listed"),
    _c("compare-seeds-zero", "compare circle --seeds 0", "--seeds must be in [1, 10000] (got 0)"),
    _c("compare-seeds-negative", "compare circle --seeds -3", "--seeds must be in [1, 10000] (got -3)"),
    _c("compare-seeds-huge", "compare circle --seeds 20000", "--seeds must be in [1, 10000]"),
    _c("compare-scenario", "compare circle nowhere", "unknown scenario 'nowhere'"),
    _c("compare-executor", "compare circle --executor gpu", "--executor"),
    _c("compare-record", "compare circle --record some", "argument --record: invalid choice: 'some'"),
    _c("compare-duration", "compare circle --duration 0.02", "--duration: must be at least one control period"),
    _c("compare-gains", "compare circle --gains {d}/g.toml", "g.toml: lqr: unknown controller",
       {"g.toml": "[lqr]\nq = 1.0\n"}),
    _c("compare-set", "compare circle --set speed=3", "--set speed=3: unknown key speed"),
    _c("compare-resume-nothing", "compare circle --resume --out {d}/none", "--out {d}/none: --resume: the folder"),
    # -- reproduce -------------------------------------------------------------------------
    _c("reproduce-seeds", "reproduce --seeds 0", "--seeds must be in [1, 100000] (got 0)"),
    _c("reproduce-gains", "reproduce --gains {d}/g.toml", "--gains {d}/g.toml: file not found"),
    _c("reproduce-gains-table", "reproduce --gains {d}/g.toml", "g.toml: lqr: unknown controller",
       {"g.toml": "[lqr]\nq = 1.0\n"}),
    _c("reproduce-executor", "reproduce --executor quantum", "--executor"),
    _c("reproduce-plant", "reproduce --plant gpu", "argument --plant: invalid choice"),
    _c("reproduce-extra", "reproduce circle", "unrecognized arguments: circle"),
    # -- tune ------------------------------------------------------------------------------
    _c("tune-no-controller", "tune circle", "the following arguments are required: --controller"),
    _c("tune-max-saturation", "tune circle --controller pd --max-saturation 1", "--max-saturation must be in [0, 1)"),
    _c("tune-preset", "tune circle --controller pd --preset stormy", "argument --preset: invalid choice: 'stormy'"),
    _c("tune-controller", "tune circle --controller lqr", "--controller: unknown controller 'lqr'"),
    _c("tune-weights-count", "tune circle --controller pd --weights 1,2", "--weights expects three numbers"),
    _c("tune-weights-negative", "tune circle --controller pd --weights -1,10,0", "--weights: W1 must be a finite"),
    _c("tune-weights-text", "tune circle --controller pd --weights a,b,c", "--weights expects three numbers"),
    _c("tune-weights-zero", "tune circle --controller pd --weights 0,0,0", "--weights: at least one weight"),
    _c("tune-params", "tune circle --controller sta-sosmc --params K,zeta", "--params: cannot tune 'zeta'"),
    _c("tune-params-twice", "tune circle --controller pd --params k_p,k_p", "--params: a parameter is listed twice"),
    _c("tune-population", "tune circle --controller pd --population 1", "--population must be an integer >= 2"),
    _c("tune-iterations", "tune circle --controller pd --iterations 0", "--iterations must be an integer >= 1"),
    _c("tune-optimizer", "tune circle --controller pd --optimizer pso", "argument --optimizer: invalid choice"),
    _c("tune-seeds", "tune circle --controller pd --seeds 0", "--seeds must be >= 1"),
    _c("tune-also", "tune circle --controller pd --also nowhere", "unknown scenario 'nowhere'"),
    _c("tune-set", "tune circle --controller pd --set dt=-1", "--set dt=-1: dt: must be in"),
    _c("tune-executor", "tune circle --controller pd --executor gpu", "--executor"),
    _c("tune-resume-no-out", "tune circle --controller pd --resume", "--resume needs the --out folder"),
    _c("tune-resume-nothing", "tune circle --controller pd --resume --out {d}/none", "--resume: the folder does not"),
    _c("tune-resume-no-checkpoint", "tune circle --controller pd --resume --out {d}/o",
       "checkpoint.json: --resume: no checkpoint to resume from", {"o/notes.txt": "x"}),
    # -- checkpoints (a finished tuning in {d}/t, see `tuned`; the case damages it) --------------
    _c("ckpt-not-json", [*TUNE, "--resume", "--out", "{d}/t"], "checkpoint.json: --resume: damaged: not valid JSON",
       setup="ckpt:garbage"),
    _c("ckpt-array", [*TUNE, "--resume", "--out", "{d}/t"], "checkpoint.json: --resume: damaged: expected a JSON",
       setup="ckpt:array"),
    _c("ckpt-version-1-only", [*TUNE, "--resume", "--out", "{d}/t"],
       "checkpoint.json: --resume: checkpoint version 1", setup="ckpt:version1"),
    _c("ckpt-missing-keys", [*TUNE, "--resume", "--out", "{d}/t"],
       "checkpoint.json: --resume: damaged: missing key(s) problem", setup="ckpt:missing"),
    _c("ckpt-edited", [*TUNE, "--resume", "--out", "{d}/t"],
       "checkpoint.json: --resume: damaged: its content does not match its SHA-256", setup="ckpt:edited"),
    _c("ckpt-optimizer-null", [*TUNE, "--resume", "--out", "{d}/t"],
       "checkpoint.json: --resume: damaged: 'optimizer' must be a JSON object", setup="ckpt:optnull"),
    _c("ckpt-iteration-99", [*TUNE, "--resume", "--out", "{d}/t"],
       "checkpoint.json: --resume: damaged optimizer state (state iteration must be <=", setup="ckpt:it99"),
    _c("ckpt-rng-damaged", [*TUNE, "--resume", "--out", "{d}/t"],
       "checkpoint.json: --resume: damaged optimizer state", setup="ckpt:rng"),
    _c("ckpt-wall-short", [*TUNE, "--resume", "--out", "{d}/t"],
       "checkpoint.json: --resume: damaged: wall_s must hold 2", setup="ckpt:wall"),
    _c("ckpt-other-controller", [*[("smc" if a == "pd" else a) for a in TUNE], "--resume", "--out", "{d}/t"],
       "checkpoint.json: --resume: written by a different tuning: controller \"pd\" in the checkpoint, \"smc\" here",
       setup="ckpt:ok"),
    _c("ckpt-other-population", [*[("3" if a == "2" and i == 5 else a) for i, a in enumerate(TUNE)], "--resume",
                                 "--out", "{d}/t"], "different tuning: population 2 in the checkpoint, 3 here",
       setup="ckpt:ok"),
    _c("ckpt-other-seed", [*TUNE, "--seed", "7", "--resume", "--out", "{d}/t"],
       "different tuning: seed 0 in the checkpoint, 7 here", setup="ckpt:ok"),
    _c("ckpt-scenario-changed", [*TUNE, "--resume", "--out", "{d}/t"],
       "checkpoint.json: --resume: the scenarios changed since the checkpoint", setup="ckpt:scenario"),
    _c("ckpt-no-resume", [*TUNE, "--out", "{d}/t"], "--out {d}/t: the folder exists and is not empty",
       setup="ckpt:ok"),
    # -- output folders --------------------------------------------------------------------
    _c("out-is-file", "run circle --out {d}/f", "--out {d}/f: exists and is not a folder", {"f": "x"}),
    _c("out-under-file", "run circle --out {d}/f/sub/dir", "--out {d}/f/sub/dir: lies under a file", {"f": "x"}),
    _c("out-proc", "run circle --out /proc/auv-mj-out", "--out /proc/auv-mj-out: is under /proc"),
    _c("out-sys", "compare circle --out /sys/auv-mj", "--out /sys/auv-mj: is under /sys"),
    _c("out-not-empty", "run circle --out {d}/o", "--out {d}/o: the folder exists and is not empty (1 entry); "
       "pass --overwrite", {"o/keep.txt": "mine"}),
    _c("out-not-empty-compare", "compare circle --out {d}/o", "pass --resume to continue it, --overwrite",
       {"o/keep.txt": "mine"}),
    _c("out-overwrite-foreign", "run circle --overwrite --out {d}/o", "--overwrite refused: the folder is not an "
       "auv-mj output folder", {"o/keep.txt": "mine"}),
    _c("out-locked", "run circle --duration 1 --out {d}/o", "--out {d}/o: another auv-mj command (pid",
       setup="lock"),
    _c("out-locked-overwrite", "reproduce --quick --overwrite --out {d}/o", "another auv-mj command (pid",
       setup="lock"),
    _c("out-file-tune", "tune circle --controller pd --out {d}/f", "--out {d}/f: exists and is not a folder",
       {"f": "x"}),
    _c("out-file-maneuver", "maneuver zigzag --out {d}/f", "--out {d}/f: exists and is not a folder", {"f": "x"}),
    _c("out-file-hil", "hil circle --out {d}/f", "--out {d}/f: exists and is not a folder", {"f": "x"}),
    _c("out-empty-name", ["run", "circle", "--out", ""], "--out '': an empty folder name"),
    _c("out-default-blocked", "run circle --duration 1", "--out runs/ (the default): lies under a file",
       {"runs": "not a folder"}),
    # -- hil -------------------------------------------------------------------------------
    _c("hil-port", "hil circle --plant-port 80", "--plant-port must be 0 (any free port) or in [1024, 65535] (got 80)"),
    _c("hil-port-high", "hil circle --controller-port 70000", "--controller-port must be 0 (any free port) or in"),
    _c("hil-port-negative", "hil circle --plant-port -5", "--plant-port must be 0 (any free port) or in"),
    _c("hil-plant-any-controller", "hil circle --role plant --controller-port 0",
       "--role plant needs the controller's --controller-port"),
    _c("hil-session-text", "hil circle --session xyz", "--session must be 1 to 16 hexadecimal digits"),
    _c("hil-session-zero", "hil circle --session 0", "--session must be 1 to 16 hexadecimal digits, not 0"),
    _c("hil-session-long", "hil circle --session 10000000000000000", "--session must be 1 to 16 hexadecimal"),
    _c("hil-stale-limit", "hil circle --stale-limit 100", "--stale-limit must be in [0, 60] s (got 100.0)"),
    _c("hil-stale-limit-negative", "hil circle --stale-limit -1", "--stale-limit must be in [0, 60] s (got -1.0)"),
    _c("hil-stale-limit-text", "hil circle --stale-limit soon", "argument --stale-limit: invalid float value"),
    _c("hil-rtf", "hil circle --realtime-factor 5000", "--realtime-factor must be in (0, 1000]"),
    _c("hil-controller", "hil circle --controller foo", "--controller: unknown controller 'foo'"),
    _c("hil-timeout", "hil circle --timeout 0", "argument --timeout: expected a finite number > 0"),
    _c("hil-role", "hil circle --role both2", "argument --role: invalid choice"),
    # -- through a real process (the console entry point, stderr as a user sees it) ---------------
    _c("proc-run-controller", "run circle --controller foo --out {d}/o", "--controller: unknown controller 'foo'",
       subprocess=True),
    _c("proc-out-file", "run circle --out {d}/f", "--out {d}/f: exists and is not a folder", {"f": "x"},
       subprocess=True),
    _c("proc-list", "list foo", "auv-mj list: error: argument what: invalid choice", subprocess=True),
]


@pytest.fixture(scope="session")
def tuned(tmp_path_factory):
    """A finished tiny tuning (folder ``t`` beside its scenario ``scn.toml``), made once."""
    base = tmp_path_factory.mktemp("tuned")
    (base / "scn.toml").write_text(SCN)
    cwd = os.getcwd()
    os.chdir(base)
    try:
        assert cli.main([*TUNE, "--out", "t"]) == 0
    finally:
        os.chdir(cwd)
    return base


def _snapshot(root: Path) -> dict[str, str]:
    out = {}
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root).as_posix()
        out[rel] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
    return out


def _damage(ckpt: Path, how: str) -> None:
    doc = json.loads(ckpt.read_text())
    if how == "garbage":
        ckpt.write_text('{"version": 2, "problem": ')
        return
    if how == "array":
        ckpt.write_text("[1, 2, 3]")
        return
    if how == "version1":
        ckpt.write_text('{"version": 1}')
        return
    if how == "missing":
        del doc["problem"]
    elif how == "edited":
        doc["optimizer"]["best_cost"] = 0.0   # digest not updated
    elif how == "optnull":
        doc["optimizer"] = None
    elif how == "it99":
        doc["optimizer"]["iteration"] = 99
    elif how == "rng":
        doc["optimizer"]["rng"] = {"bit_generator": "Nonsense"}
    elif how == "wall":
        doc["wall_s"] = doc["wall_s"][:1]
    if how != "edited":
        doc["sha256"] = session._digest(doc)   # a consistent document: the deeper checks must catch it
    ckpt.write_text(json.dumps(doc))


def _prepare(case: Case, d: Path, request, stack) -> None:
    for name, text in case.files.items():
        (d / name).parent.mkdir(parents=True, exist_ok=True)
        (d / name).write_text(text.replace("{d}", str(d)))
    if case.setup == "lock":
        folder = OutputFolder(d / "o")
        stack.enter_context(folder.open())
    elif case.setup and case.setup.startswith("ckpt:"):
        base = request.getfixturevalue("tuned")
        shutil.copytree(base / "t", d / "t")
        scn = SCN.replace("duration = 5.0", "duration = 6.0") if case.setup == "ckpt:scenario" else SCN
        (d / "scn.toml").write_text(scn)
        how = case.setup.split(":", 1)[1]
        if how not in ("ok", "scenario"):
            _damage(d / "t" / session.CHECKPOINT, how)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_exits_2_with_one_line_and_leaves_nothing(case, tmp_path, monkeypatch, capsys, request):
    import contextlib

    d = tmp_path
    monkeypatch.chdir(d)   # relative files, and where a default runs/ folder would appear
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    argv = [a.replace("{d}", str(d)) for a in case.argv]
    fragment = case.fragment.replace("{d}", str(d))
    with contextlib.ExitStack() as stack:
        _prepare(case, d, request, stack)
        before = _snapshot(d)
        if case.subprocess:
            res = subprocess.run([sys.executable, "-m", "auv_mj.cli", *argv], capture_output=True, text=True,
                                 timeout=120)
            rc, out, err = res.returncode, res.stdout, res.stderr
        else:
            rc = cli.main(argv)
            out, err = capsys.readouterr()
        after = _snapshot(d)
    lines = err.strip().splitlines()
    assert rc == 2, (rc, err)
    assert len(lines) == 1, err
    assert "Traceback" not in err and "Traceback" not in out
    assert fragment in lines[0], lines[0]
    prefix = re.match(r"auv-mj( [a-z]+)?: error: ", lines[0])   # one prefix, no "auv-mj: error: auv-mj list:"
    assert prefix and not lines[0][prefix.end():].startswith("auv-mj"), lines[0]
    if case.setup == "lock":  # the lock of the holder is its own bookkeeping
        before.pop(f"o/{LOCK}", None), after.pop(f"o/{LOCK}", None)
    assert after == before, "files changed or were left behind"
    assert not (d / "runs").is_dir()


def test_the_corpus_is_large_and_covers_every_subcommand():
    assert len(CASES) >= 80
    used = {c.argv[0] for c in CASES if c.argv}
    commands = set(cli.build_parser()._subparsers._group_actions[0].choices)
    assert commands <= used, commands - used
