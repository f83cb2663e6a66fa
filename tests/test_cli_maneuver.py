"""`auv-mj maneuver`, `list` and `bench` from the command line: files, formats, and bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from auv_mj import cli
from auv_mj.io import recording
from auv_mj.io.atomic_files import read_csv

COLUMNS = ["t", "x", "y", "psi", "u", "v", "r", "thrust_port", "thrust_stbd"]


def test_maneuver_writes_trajectory_summary_and_recording(tmp_path):
    out = tmp_path / "tc"
    assert cli.main(["maneuver", "turning-circle", "--plant", "analytic", "--duration", "40", "--out", str(out)]) == 0
    traj = read_csv(out / "trajectory.csv")
    assert list(traj) == [*COLUMNS, "psi_wrapped"]            # the heading wrapped to (-pi, pi], appended
    assert traj["t"][-1] == pytest.approx(40.0) and len(traj["t"]) == 4001
    summary = json.loads((out / "summary.json").read_text())
    assert summary["plant"] == "analytic" and summary["tactical_diameter_m"] > 0
    # the recording holds the same thrusts as the CSV (read back with Rerun's own reader)
    t, thrust = recording.read_series(out / "run.rrd", "thrust")
    np.testing.assert_allclose(t, traj["t"], atol=1e-9)
    np.testing.assert_allclose(thrust["thrust_port [N]"], traj["thrust_port"])
    assert not list(out.glob("*.tmp")) and not list(out.glob(".*"))


def _run(*args):
    return subprocess.run([sys.executable, "-m", "auv_mj.cli", *args], capture_output=True, text=True)


@pytest.mark.parametrize("args, fragment", [
    (["maneuver", "circle-of-doom"], "unknown manoeuvre 'circle-of-doom'"),
    (["maneuver", "zigzag", "--dt", "0"], "--dt: expected a finite number > 0"),
    (["maneuver", "zigzag", "--dt", "5"], "--dt must be in (0, 1] s"),
    (["maneuver", "zigzag", "--plant", "gazebo"], "invalid choice: 'gazebo'"),
    (["maneuver", "zigzag", "--vehicle", "missing.toml"], "missing.toml: file not found"),
    (["maneuver", "zigzag", "--moment", "50"], "--moment must be in [-45, 45] N m at 75 N per thruster"),
    (["maneuver", "turning-circle", "--thrust", "200"], "--thrust must be in (0, 150] N per thruster"),
    (["maneuver", "zigzag", "--moment-fraction", "2"], "--moment-fraction must be in [-1, 1]"),
    (["maneuver", "zigzag", "--thrust", "80", "--thrust-fraction", "0.5"], "not both"),
    (["list", "boats"], "invalid choice: 'boats'"),
    (["bench", "--only", "gpu"], "--only: unknown section(s) gpu"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, args, fragment):
    res = _run(*args, *(["--out", str(tmp_path / "o")] if args[0] == "maneuver" else []))
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0] and "Traceback" not in res.stderr
    assert not (tmp_path / "o" / "trajectory.csv").exists()


def test_bad_vehicle_file_exits_2(tmp_path):
    bad = tmp_path / "v.toml"
    bad.write_text('name = "x"\ndescription = "y"\n')
    res = _run("maneuver", "surge-step", "--vehicle", str(bad), "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and str(bad) in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_list_vehicles_and_maneuvers():
    res = _run("list", "maneuvers")
    assert res.returncode == 0 and {"turning-circle", "zigzag", "surge-step"} <= {
        line.split()[0] for line in res.stdout.splitlines()}
    assert "flatfish-185" in _run("list", "vehicles").stdout


def test_bench_quick_reports_ratios():
    res = _run("bench", "--quick", "--json", "--only", "plant")
    assert res.returncode == 0, res.stderr
    plant = json.loads(res.stdout)["plant"]
    for key in ("ratio_mujoco_single_to_bare", "ratio_mujoco_batch_to_bare_batch"):
        assert 0 < plant[key] < 2
