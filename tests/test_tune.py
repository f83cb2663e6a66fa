"""`auv-mj tune`: the cost, the outputs, executors, and resuming after a kill."""

import json
import os
import signal
import subprocess
import sys
import time
import tomllib

import numpy as np
import pytest
from procs import alive

from auv_mj import cli
from auv_mj.io.atomic_files import read_csv
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import simulate
from auv_mj.tuning.problem import CostWeights, TuningProblem, penalty, run_cost

SMALL = ["--population", "4", "--iterations", "3", "--set", "duration=40", "--set", "dt=0.05"]


def _tune(tmp_path, name, *extra):
    out = tmp_path / name
    assert cli.main(["tune", "circle", "--controller", "sta-sosmc", *SMALL, *extra, "--out", str(out)]) == 0
    return out


def test_tune_writes_best_history_convergence_and_a_loadable_gain_file(tmp_path):
    out = _tune(tmp_path, "a", "--executor", "serial")
    best = tomllib.loads((out / "best.toml").read_text())
    assert best["controller"]["name"] == "sta-sosmc"
    h = read_csv(out / "history.csv")
    assert list(h["iteration"]) == [1, 2, 3] and np.all(np.diff(h["best_cost"]) <= 0)
    assert h["nfev"][-1] == 12 and (out / "convergence.png").read_bytes()[:4] == b"\x89PNG"
    assert h["best_cost"][-1] == pytest.approx(best["tuning"]["cost"])
    # the tuned gains are within their bounds, and re-running them gives the reported cost
    x = best["tuning"]["x"]
    assert 0.1 <= x["K"] <= 20 and 0.05 <= x["Lambda"] <= 3
    s = load_scenario("circle", ["controller.name=sta-sosmc", "duration=40", "dt=0.05",
                                 *(f"controller.gains.{k}={v}" for k, v in x.items())])
    J = run_cost(simulate([s], record=False)[0], CostWeights())
    assert J == pytest.approx(best["tuning"]["cost"], rel=1e-12)
    # and `run --gains best.toml` uses them
    assert cli.main(["run", "circle", "--gains", str(out / "best.toml"), "--duration", "10",
                     "--out", str(tmp_path / "r")]) == 0
    used = json.loads((tmp_path / "r" / "metrics.json").read_text())["config"]["controller"]
    assert used["name"] == "sta-sosmc" and used["gains"]["K"] == pytest.approx(x["K"])


def test_dask_local_cluster_gives_the_serial_result(tmp_path):
    pytest.importorskip("distributed")
    a = _tune(tmp_path, "serial", "--executor", "serial")
    b = _tune(tmp_path, "dask", "--executor", "dask-local:2")
    for f in ("best.toml",):
        ta, tb = (tomllib.loads((d / f).read_text()) for d in (a, b))
        assert ta["tuning"]["x"] == tb["tuning"]["x"] and ta["tuning"]["cost"] == tb["tuning"]["cost"]
    ha, hb = read_csv(a / "history.csv"), read_csv(b / "history.csv")
    for k in ("best_cost", "min", "mean", "max"):
        np.testing.assert_array_equal(ha[k], hb[k])


def test_kill_and_resume_gives_the_uninterrupted_result(tmp_path):
    args = ["tune", "paper-ellipse", "--controller", "smc", "--population", "4", "--iterations", "6",
            "--set", "duration=60", "--set", "dt=0.05", "--executor", "serial"]
    ref = tmp_path / "ref"
    assert cli.main([*args, "--out", str(ref)]) == 0
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "auv_mj.cli", *args, "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline:
        try:
            it = json.loads((out / "checkpoint.json").read_text())["optimizer"]["iteration"]
        except (FileNotFoundError, json.JSONDecodeError, KeyError):
            it = 0
        if it >= 2:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / "best.toml").exists()  # it really was interrupted
    assert cli.main([*args, "--resume", "--out", str(out)]) == 0
    a, b = (tomllib.loads((d / "best.toml").read_text())["tuning"] for d in (ref, out))
    assert a["x"] == b["x"] and a["cost"] == b["cost"] and a["nfev"] == b["nfev"]
    ha, hb = read_csv(ref / "history.csv"), read_csv(out / "history.csv")
    for k in ("iteration", "best_cost", "min", "mean", "std", "max", "nfev"):
        np.testing.assert_array_equal(ha[k], hb[k])


def _children(pid: int) -> set[int]:
    """Live (non-zombie) child processes of `pid`, from /proc."""
    out = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                out.add(int(entry))
    return out


def _iteration(out) -> int:
    try:
        return json.loads((out / "checkpoint.json").read_text())["optimizer"]["iteration"]
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        return 0


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_tune_keeps_one_pool_and_kill_9_leaves_no_workeralive(tmp_path):
    """The same two workers serve every iteration; after `kill -9` of the tune process none survives."""
    out = tmp_path / "t"
    proc = subprocess.Popen([sys.executable, "-m", "auv_mj.cli", "tune", "circle", "--controller", "pd",
                             "--population", "4", "--iterations", "500", "--set", "duration=20", "--set", "dt=0.05",
                             "--executor", "local:2", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        seen = []
        for target in (2, 4):
            deadline = time.time() + 120
            while _iteration(out) < target and proc.poll() is None and time.time() < deadline:
                time.sleep(0.02)
            seen.append(_children(proc.pid))
        assert proc.poll() is None, "tune ended before the test could kill it"
        workers = seen[0]
        assert len(workers) == 2 and seen[1] == workers  # one pool for all iterations
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    deadline = time.time() + 5.0
    while any(alive(p) for p in workers) and time.time() < deadline:
        time.sleep(0.05)
    survivors = [p for p in workers if alive(p)]
    for p in survivors:
        os.kill(p, signal.SIGKILL)
    assert not survivors, f"workers {survivors} outlived the killed tune process by 5 s"
    assert not (out / "best.toml").exists()


def test_penalties_exceed_every_feasible_cost():
    w = CostWeights()
    s = load_scenario("paper-ellipse", ["duration=400"])
    off = load_scenario("paper-ellipse", ["duration=400", "controller.gains.k_p=0", "controller.gains.k_d=0"])
    good, bad = simulate([s, off], record=False)
    assert bad.status == "diverged"
    J_good, J_bad = run_cost(good, w), run_cost(bad, w)
    # the worst feasible run: errors at the divergence distance all along, N jumping every update
    p = s.vehicle_params()
    worst = (w.W2 * 2 * 200.0**2 * s.duration + w.W3 * (2 * p.lever_arm * 300.0) ** 2 / s.control_period * s.updates)
    assert J_good < worst < J_bad < np.inf
    assert penalty(s, w, 10.0) > penalty(s, w, 300.0) > penalty(s, w, None)  # earlier is worse


def test_problem_evaluates_candidates_as_separate_runs():
    prob = TuningProblem(("circle", "sinusoid"), "pd", seeds=2, overrides=("duration=30", "dt=0.05"))
    X = np.array([[60.0, 120.0], [200.0, 300.0], [60.0, 120.0]])
    J = prob.evaluate(X, executor="serial")
    assert J.shape == (3,) and J[0] == J[2] and J[0] != J[1]
    assert len(prob.candidate_scenarios(X)) == 3 * 2 * 2


@pytest.mark.parametrize("args, fragment", [
    (["--params", "K,zeta"], "--params: cannot tune 'zeta' for sta-sosmc"),
    (["--weights", "1,2"], "--weights"),
    (["--weights", "0,0,0"], "at least one weight"),
    (["--optimizer", "pso"], "invalid choice: 'pso'"),
    (["--population", "1"], "population"),
    (["--resume"], "--resume"),
])
def test_bad_tune_input_exits_2(tmp_path, args, fragment):
    res = subprocess.run([sys.executable, "-m", "auv_mj.cli", "tune", "circle", "--controller", "sta-sosmc",
                          *args, "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], res.stderr


def test_existing_checkpoint_needs_resume(tmp_path):
    out = _tune(tmp_path, "x", "--executor", "serial")
    res = subprocess.run([sys.executable, "-m", "auv_mj.cli", "tune", "circle", "--controller", "sta-sosmc",
                          *SMALL, "--out", str(out)], capture_output=True, text=True)
    assert res.returncode == 2 and "pass --resume" in res.stderr
    res = subprocess.run([sys.executable, "-m", "auv_mj.cli", "tune", "circle", "--controller", "pd",
                          *SMALL, "--resume", "--out", str(out)], capture_output=True, text=True)
    assert res.returncode == 2 and "different tuning" in res.stderr
