"""Hardware-in-the-loop mode: two processes over UDP, real-time pacing, latency bookkeeping."""

import json
import socket
import subprocess
import sys

import pytest

from auv_mj import cli
from auv_mj.experiments import hil
from auv_mj.experiments import tuned
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import simulate


def _free_ports(n=2):
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def test_messages_round_trip():
    m = hil.STATE.pack(7, 1.5, 1.0, 2.0, 0.3, 1.0, -0.1, 0.02)
    assert len(m) == 60 and hil.STATE.unpack(m)[0] == 7
    c = hil.COMMAND.pack(7, 90.0, 80.0, 12.0, 0.2, -3.0, float("nan"), 1.0)
    assert len(c) == 60 and hil.COMMAND.unpack(c)[1:3] == (90.0, 80.0) and hil.COMMAND.unpack(c)[-1] == 1.0


def test_hil_run_tracks_like_the_offline_run(tmp_path):
    plant_port, ctrl_port = _free_ports()
    args = ["paper-ellipse", "--controller", "smc", "--gains", "tuned", "--duration", "40",
            "--set", "disturbance.preset=paper"]
    assert cli.main(["hil", *args, "--realtime-factor", "20", "--plant-port", str(plant_port),
                     "--controller-port", str(ctrl_port), "--out", str(tmp_path / "h")]) == 0
    m = json.loads((tmp_path / "h" / "metrics.json").read_text())
    h = m["hil"]
    assert h["commands_received"] >= 0.95 * 800 and h["stale_periods"] <= 0.05 * 800
    assert h["latency_ms_p50"] < 50.0               # well inside the 50 ms control period
    assert 5 < h["realtime_factor_achieved"] < 25    # paced by the wall clock, not free-running
    gains = tuned.gain_overrides("smc", tuned.load_gains())
    offline = simulate([load_scenario("paper-ellipse", ["controller.name=smc", "duration=40",
                                                        "disturbance.preset=paper", *gains])])[0]
    # the commands act one physics step late (real latency), so the numbers are close, not equal
    assert m["rmse"]["y_e"] == pytest.approx(offline.metrics["rmse"]["y_e"], rel=0.3, abs=0.02)
    assert (tmp_path / "h" / "run.rrd").exists() and (tmp_path / "h" / "trajectory.csv").exists()


def test_plant_without_a_controller_fails_with_one_line(tmp_path):
    plant_port, ctrl_port = _free_ports()
    res = subprocess.run([sys.executable, "-m", "auv_mj.cli", "hil", "circle", "--role", "plant",
                          "--plant-port", str(plant_port), "--controller-port", str(ctrl_port),
                          "--timeout", "1", "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert res.returncode == 1
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "no command from a controller" in lines[0]


@pytest.mark.parametrize("args, fragment", [(["--realtime-factor", "0"], "--realtime-factor"),
                                            (["--plant-port", "80"], "--plant-port must be in [1024, 65535]")])
def test_bad_hil_options(args, fragment):
    res = subprocess.run([sys.executable, "-m", "auv_mj.cli", "hil", "circle", *args], capture_output=True, text=True)
    assert res.returncode == 2 and fragment in res.stderr
