"""`auv-mj run`: scenario files, overrides, output files, reproducibility and bad input."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auv_mj import cli
from auv_mj.io import recording
from auv_mj.io.atomic_files import read_csv
from auv_mj.loop.scenario import builtin_scenarios, load_scenario

BASE = ["t", "x", "y", "psi", "u", "v", "r", "thrust_port", "thrust_stbd"]
CLOSED = ["s", "x_e", "y_e", "psi_d", "u_d", "F_u", "N", "sigma"]


def _run(*args):
    return subprocess.run([sys.executable, "-m", "auv_mj.cli", *args], capture_output=True, text=True)


def test_run_writes_the_contract_files(tmp_path):
    out = tmp_path / "run"
    assert cli.main(["run", "circle", "--duration", "30", "--seed", "3", "--out", str(out)]) == 0
    traj = read_csv(out / "trajectory.csv")
    assert list(traj)[:17] == BASE + CLOSED
    assert traj["t"][1] - traj["t"][0] == pytest.approx(0.05)
    m = json.loads((out / "metrics.json").read_text())
    for key in ("scenario", "controller", "plant", "seed", "status", "duration", "dt", "ise", "iae", "rmse",
                "control_tv", "saturation_fraction", "config"):
        assert key in m
    assert (m["scenario"], m["controller"], m["plant"], m["seed"], m["status"]) == ("circle", "pd", "mujoco", 3, "ok")
    assert m["config"]["controller"]["gains"]["k_p"] == 60.0
    assert set(m["rmse"]) == {"x_e", "y_e"}
    t, errs = recording.read_series(out / "run.rrd", "path_errors")
    np.testing.assert_allclose(errs["y_e [m]"], traj["y_e"], atol=1e-12)
    np.testing.assert_allclose(t, traj["t"], atol=1e-9)


def test_same_seed_twice_gives_identical_files(tmp_path):
    args = ["--duration", "40", "--set", "disturbance.preset=paper", "--set", "disturbance.noise.position=0.2"]
    for name in ("a", "b"):
        assert cli.main(["run", "paper-ellipse", *args, "--out", str(tmp_path / name)]) == 0
    for f in ("trajectory.csv", "metrics.json"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    # .rrd files carry random chunk ids; Rerun's own comparison checks that the data are identical
    rerun = Path(sys.executable).with_name("rerun")
    files = [str(tmp_path / d / "run.rrd") for d in ("a", "b")]
    cmp = subprocess.run([str(rerun), "rrd", "compare", *files], capture_output=True, text=True)
    assert cmp.returncode == 0, cmp.stdout + cmp.stderr
    assert cli.main(["run", "paper-ellipse", *args, "--seed", "1", "--out", str(tmp_path / "c")]) == 0
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() != (tmp_path / "c" / "trajectory.csv").read_bytes()


def test_user_scenario_with_waypoint_csv_and_relative_paths(tmp_path):
    (tmp_path / "track.csv").write_text("x,y\n0,0\n40,0\n80,20\n120,20\n160,0\n")
    (tmp_path / "v.toml").write_text(
        cli.__file__ and open(load_scenario("circle").vehicle_params().source).read())
    (tmp_path / "mine.toml").write_text(
        'name = "mine"\nvehicle = "v.toml"\nduration = 60.0\n'
        '[path]\ntype = "waypoints"\ncsv = "track.csv"\n'
        '[controller]\nname = "pd"\n[controller.gains]\nk_p = 80.0\n')
    s = load_scenario(str(tmp_path / "mine.toml"))
    assert s.make_path().length == pytest.approx(170.0, rel=0.05)
    res = _run("run", str(tmp_path / "mine.toml"), "--out", str(tmp_path / "o"))
    assert res.returncode == 0, res.stderr
    assert json.loads((tmp_path / "o" / "metrics.json").read_text())["status"] == "ok"


@pytest.mark.parametrize("content, fragment", [
    ('name = "x"\nbogus = 1\n', "unknown key bogus"),
    ('name = "x"\nduration = -5\n', "duration: must be in (0.0, 1000000.0] s"),
    ('name = "x"\ncontrol_period = 0.033\n', "control_period: must be a whole multiple of dt"),
    ('name = "x"\n[guidance]\nlaw = "magic"\n', "guidance.law: must be one of"),
    ('name = "x"\n[controller]\nname = "lqr"\n', "unknown controller 'lqr'"),
    ('name = "x"\n[controller.gains]\nk_q = 1\n', "unknown gain k_q for controller 'pd'"),
    ('name = "x"\npath = "spiral"\n', "unknown path 'spiral'"),
    ('name = "x"\n[path]\ntype = "waypoints"\npoints = [[0, 0]]\n', "waypoints"),
    ('name = "x"\nduration = "long"\n', "duration: must be a number"),
    ('name = "x"\n[disturbance]\npreset = "storm"\n', "disturbance.preset"),
    ('name = "x"\ndescription = \n', "TOML syntax error"),
    ('description = "no name"\n', "name: missing key"),
])
def test_bad_scenario_files_exit_2_with_one_line(tmp_path, content, fragment):
    f = tmp_path / "bad.toml"
    f.write_text(content)
    res = _run("run", str(f), "--out", str(tmp_path / "o"))
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0] and "Traceback" not in res.stderr, res.stderr
    assert str(f) in lines[0] or "waypoints" in fragment
    assert not (tmp_path / "o" / "trajectory.csv").exists()


@pytest.mark.parametrize("option, fragment", [
    ("controller.gains.k_p=-3", "--set controller.gains.k_p=-3: controller.gains.k_p: must be in"),
    ("guidance.speed=fast", "guidance.speed: must be a number"),
    ("nonsense", "--set nonsense: expects KEY=VALUE"),
    ("controller.gainz.k_p=1", "unknown key controller.gainz"),
    ("seed=-1", "seed: must be in"),
    ("dt=[1,", "cannot parse value"),
])
def test_bad_set_values_exit_2_with_one_line(tmp_path, option, fragment):
    res = _run("run", "circle", "--set", option, "--out", str(tmp_path / "o"))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], res.stderr
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_every_builtin_scenario_loads_and_lists():
    res = _run("list", "scenarios")
    listed = {line.split()[0] for line in res.stdout.splitlines()[1:-1]}   # between the header and the key
    assert listed == set(builtin_scenarios()) >= {"paper-ellipse", "circle", "sinusoid", "bulb-turn", "twisted",
                                                  "paper-line"}
    for name in builtin_scenarios():
        s = load_scenario(name)
        path = s.make_path()
        if not path.closed:  # an open path is long enough for the mission at U_d = 1 m/s
            assert path.length >= s.guidance.speed * s.duration * 0.98, name


def test_view_rejects_a_missing_file(tmp_path):
    res = _run("view", str(tmp_path / "nope.rrd"))
    assert res.returncode == 2 and "nope.rrd: file not found" in res.stderr


def test_gains_shortcuts(tmp_path):
    from auv_mj.controllers.registry import BUILTIN_NAMES
    from auv_mj.data import tuned

    defaults = tuned.load_gains("defaults")
    assert set(defaults) == set(BUILTIN_NAMES) and defaults["pd"]["k_p"] == 60.0
    shipped = tuned.load_gains()
    assert set(shipped) == set(BUILTIN_NAMES)
    assert cli.main(["run", "circle", "--controller", "smc", "--gains", "tuned", "--duration", "5",
                     "--out", str(tmp_path / "r")]) == 0
    used = json.loads((tmp_path / "r" / "metrics.json").read_text())["config"]["controller"]["gains"]
    assert used["K"] == pytest.approx(shipped["smc"]["K"])
    bad = tmp_path / "g.toml"
    bad.write_text("[smc]\nK = -1.0\n")
    res = _run("run", "circle", "--controller", "smc", "--gains", str(bad))
    assert res.returncode == 2 and f"{bad}: smc.K: must be in" in res.stderr
