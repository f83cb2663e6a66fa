"""Hardware-in-the-loop mode: protocol v2, faults injected by a UDP proxy, status, CLI.

The fault tests run the plant in this process, the controller in a thread and the proxy
(tests/hil_proxy.py) in another, all on loopback, at 5x real time for a few seconds each. The proxy
chooses its faults by sequence number and records what it injected; the tests assert the counts the
run reports against those records (exactly, where loopback delivery makes them exact), the status
the thresholds of `auv_mj.experiments.hil.StatusThresholds` imply, and that the plant never crashes.
"""

import json
import math
import socket
import threading
import time

import numpy as np
import pytest
from hil_proxy import LOOPBACK, Fault, UDPProxy

from auv_mj import cli
from auv_mj.data import tuned
from auv_mj.experiments import hil
from auv_mj.experiments import hil_protocol as proto
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import simulate

RTF = 5.0        # simulated seconds per wall second in the fault runs
T = 0.05         # control period of the built-in scenarios [s]
K = 120          # control periods of a 6 s fault run
WINDOW = range(10, 100)   # seqs the faults pick from (clear of the start and of the last reports)


# --- protocol -----------------------------------------------------------------------------------------

def test_layouts_are_declared_once_with_their_sizes():
    assert proto.STATE.names == ("t", "x", "y", "psi", "u", "v", "r")
    assert proto.STATE.size == 20 + 7 * 8 + 4 and proto.COMMAND.size == 20 + 7 * 8 + 7 * 4 + 4
    assert proto.STOP.size == 24
    assert proto.COMMAND.index("thrust_stbd") == 1
    assert proto.COMMAND.names[-len(proto.RX_COUNTERS):] == proto.RX_COUNTERS


def test_round_trip_and_every_single_bit_flip_is_caught():
    state = (1.5, 1.0, 2.0, 0.3, 1.0, -0.1, 0.02)
    data = proto.encode(proto.STATE, 0xABC, 7, state)
    pkt = proto.decode(data, 0xABC)
    assert pkt.seq == 7 and pkt.values == state and pkt["psi"] == 0.3
    for bit in range(8 * len(data)):                # CRC-32 detects every 1-bit error
        b = bytearray(data)
        b[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(proto.Rejected) as exc:
            proto.decode(bytes(b), 0xABC)
        assert exc.value.reason == "crc"
    for cut in range(1, 9):
        with pytest.raises(proto.Rejected, match="length"):
            proto.decode(data[:-cut], 0xABC)
    with pytest.raises(proto.Rejected, match="foreign"):
        proto.decode(data, 0xABD)
    bad = proto.encode(proto.STATE, 0xABC, 8, (1.5, math.nan, 2.0, 0.3, 1.0, -0.1, 0.02))
    with pytest.raises(proto.Rejected, match="nonfinite"):
        proto.decode(bad, 0xABC)
    # sigma alone may be NaN ("no sliding variable", e.g. PD), never infinite
    cmd = [90.0, 80.0, 12.0, 0.2, -3.0, math.nan, 0.0, *range(7)]
    assert math.isnan(proto.decode(proto.encode(proto.COMMAND, 1, 3, cmd), 1)["sigma"])
    cmd[5] = math.inf
    with pytest.raises(proto.Rejected, match="nonfinite"):
        proto.decode(proto.encode(proto.COMMAND, 1, 3, cmd), 1)


def test_sequence_tracker_accepts_forward_jumps():
    tr = proto.SequenceTracker()
    verdicts = [tr.observe(s) for s in (0, 1, 2, 40, 41, 3, 41, 42)]
    assert verdicts == ["new", "new", "new", "new", "new", "reordered", "duplicate", "new"]
    assert tr.forward_jumps == 1 and tr.duplicated == 1 and tr.reordered == 1
    assert tr.lost() == 43 - 7 and tr.lost(expected=50) == 50 - 7
    late = proto.SequenceTracker()                 # a receiver that joined at 60 never missed 0..59
    for s in (60, 61, 63):
        late.observe(s)
    assert late.lost() == 1


# --- status rules -------------------------------------------------------------------------------------

def _report(**over):
    h = {"periods": 100, "nonfinite_state_at_s": None, "stale_limit_s": 0.25,
         "commands": {"expected": 100, "valid": 100, "lost": 0, "duplicated": 0, "reordered": 0, "late": 0,
                      "rejected": dict.fromkeys(("length", "crc", "header", "nonfinite", "unsolicited"), 0),
                      "foreign": 0},
         "states_at_controller": {"valid": 100, "lost": 0, "duplicated": 0, "reordered": 0, "corrupt": 0,
                                  "nonfinite": 0, "foreign": 0},
         "fallback": {"episodes": 0, "time_s": 0.0, "longest_s": 0.0}}
    for k, v in over.items():
        h[k] = {**h[k], **v} if isinstance(v, dict) else v
    return h


@pytest.mark.parametrize("over, status", [
    ({}, "ok"),
    ({"commands": {"foreign": 50}}, "ok"),                        # other runs' traffic: counted only
    ({"commands": {"lost": 1}}, "ok"),                            # 1 % is tolerated
    ({"commands": {"lost": 2}}, "degraded"),
    ({"commands": {"late": 6}}, "degraded"),
    ({"commands": {"rejected": {"crc": 1}}}, "degraded"),          # any damage is reported
    ({"states_at_controller": {"nonfinite": 1}}, "degraded"),
    ({"fallback": {"episodes": 1, "time_s": 0.3, "longest_s": 0.3}}, "degraded"),
    ({"fallback": {"episodes": 1, "time_s": 1.2, "longest_s": 1.2}}, "faulted"),
    ({"commands": {"lost": 26}}, "faulted"),
    ({"nonfinite_state_at_s": 3.0}, "faulted"),
])
def test_status_thresholds(over, status):
    got, reasons = hil.assess(_report(**over))
    assert got == status and (len(reasons) > 0) == (status != "ok")


def test_a_nonfinite_state_is_never_ok():
    got, reasons = hil.assess(_report(nonfinite_state_at_s=0.0))
    assert got == "faulted" and "non-finite plant state" in reasons[0]


# --- fault injection ----------------------------------------------------------------------------------

def _hil(states=None, commands=None, *, duration=K * T, rtf=RTF, restart=None, stale_limit=0.25, plant=None,
         monkeypatch=None):
    """One run: plant here, controller in a thread, the proxy between. Returns (run, proxy, controllers).

    restart = (n, gap_s): stop the controller once the proxy has forwarded n commands, start a new one on
    the same port `gap_s` wall seconds later (it adopts the plant's session from the first state it hears)."""
    scenario = load_scenario("circle", [f"duration={duration}"])
    if plant is not None:
        monkeypatch.setattr(hil, "MujocoPlant", plant)
    ctrl_sock = hil.bind(LOOPBACK, 0)
    ctrl_port = ctrl_sock.getsockname()[1]
    plant_sock = hil.bind(LOOPBACK, 0)
    done, errors = [], []
    ctrl_cfg = hil.HILConfig(host=LOOPBACK, plant_port=0, controller_port=ctrl_port, timeout=10.0)

    def controller(sock, stop):
        try:
            done.append(hil.run_controller(scenario, ctrl_cfg, sock=sock, stop=stop))
        except Exception as exc:
            errors.append(exc)

    def restarter(first_stop, first_thread):
        t0 = time.monotonic()
        while proxy.forwarded["command"] < restart[0] and time.monotonic() - t0 < 20:
            time.sleep(0.005)
        first_stop.set()
        first_thread.join(5)
        time.sleep(restart[1])
        controller(hil.bind(LOOPBACK, ctrl_port), None)

    with UDPProxy((LOOPBACK, ctrl_port), states, commands, deadline=30.0) as proxy:
        stop = threading.Event()
        threads = [threading.Thread(target=controller, args=(ctrl_sock, stop))]
        if restart:
            threads.append(threading.Thread(target=restarter, args=(stop, threads[0])))
        for th in threads:
            th.start()
        cfg = hil.HILConfig(host=LOOPBACK, plant_port=plant_sock.getsockname()[1],
                            controller_port=proxy.controller_port, realtime_factor=rtf, timeout=10.0,
                            session=proto.new_session(), stale_limit=stale_limit)
        try:
            res = hil.run_plant(scenario, cfg, sock=plant_sock)
        finally:
            for th in threads:
                th.join(10)
    assert not errors, errors
    return res, proxy, done


def _assert_degraded(res, because):
    """The injected fault makes the run degraded, for the reason it names. A stall of this busy machine
    (no command for over 1 s simulated, i.e. 0.2 s wall) may make it faulted as well, and only that."""
    assert any(because in r for r in res["reasons"]), res["reasons"]
    if res["status"] != "degraded":
        stall = [r for r in res["reasons"] if r.startswith("zero-thrust fallback for")]
        assert res["status"] == "faulted" and stall and res["hil"]["nonfinite_state_at_s"] is None, res["reasons"]


def _finite_and_on_path(res, limit=1.0):
    c = res["columns"]
    assert np.all(np.isfinite(np.column_stack([c[k] for k in ("x", "y", "psi", "u", "v", "r")])))
    # a single missing or rejected command is held for one period: no sample jumps off the path
    assert np.nanmax(np.abs(c["y_e"])) < limit


def test_clean_link_with_foreign_traffic_is_ok():
    # another session's valid packets after 5 states and 5 commands: ignored, counted, status unaffected
    picks = {15, 30, 45, 60, 75}
    res, proxy, ctl = _hil(Fault(foreign=picks), Fault(foreign=picks), duration=4.0, rtf=2.0)
    h, cmd, st = res["hil"], res["hil"]["commands"], res["hil"]["states_at_controller"]
    # ok, unless this busy machine made commands late (then only lateness or a short fallback is reported)
    assert res["status"] in ("ok", "degraded") and all("late" in r or "fallback" in r for r in res["reasons"])
    assert cmd["foreign"] == 5 and st["foreign"] == 5 and ctl[0]["states"]["foreign"] == 5
    assert cmd["expected"] == cmd["valid"] == 80 and cmd["lost"] == cmd["duplicated"] == cmd["reordered"] == 0
    assert sum(cmd["rejected"].values()) == 0 and st["corrupt"] == st["nonfinite"] == 0
    assert h["fallback"]["episodes"] == 0 and h["protocol"] == 2
    _finite_and_on_path(res, 0.5)


def test_dropped_packets_are_counted_as_lost():
    drop_s, drop_c = set(range(15, 100, 15)), set(range(12, 100, 10))   # 6 states, 9 other commands
    res, proxy, _ = _hil(Fault(drop=drop_s), Fault(drop=drop_c))
    cmd, st = res["hil"]["commands"], res["hil"]["states_at_controller"]
    assert proxy.injected["state"]["dropped"] == 6 and proxy.injected["command"]["dropped"] == 9
    assert st["lost"] == 6                          # the controller sees the gaps in the states
    assert cmd["lost"] == 6 + 9                     # a state that never arrived is never answered
    assert res["hil"]["stale_periods"] >= 15
    _assert_degraded(res, "lost")
    _finite_and_on_path(res)


def test_duplicates_are_counted_and_not_applied_twice():
    dup = set(WINDOW[::9])                                          # 10 each way
    res, proxy, ctl = _hil(Fault(duplicate=dup), Fault(duplicate=dup))
    cmd, st = res["hil"]["commands"], res["hil"]["states_at_controller"]
    assert proxy.injected["state"]["duplicated"] == proxy.injected["command"]["duplicated"] == 10
    assert st["duplicated"] == 10 and cmd["duplicated"] == 10
    assert ctl[0]["answered"] == K                   # each state answered once, duplicates ignored
    assert cmd["lost"] == 0 and cmd["valid"] == K
    _assert_degraded(res, "duplicated")
    _finite_and_on_path(res)


def test_reordered_packets_are_counted_and_the_older_one_is_not_applied():
    swap_s, swap_c = set(WINDOW[3::20]), set(WINDOW[::12])          # 5 states, 8 commands
    res, proxy, _ = _hil(Fault(swap=swap_s), Fault(swap=swap_c))
    cmd, st = res["hil"]["commands"], res["hil"]["states_at_controller"]
    assert proxy.injected["state"]["receiver_sees_reordered"] == 5
    assert proxy.injected["command"]["receiver_sees_reordered"] == 8
    assert st["reordered"] == 5 and cmd["reordered"] == 8
    assert cmd["lost"] == 5                          # a reordered (older) state is not answered
    assert cmd["forward_jumps"] >= 8
    _assert_degraded(res, "reordered")
    _finite_and_on_path(res)


def test_delay_with_jitter_gives_late_and_reordered_commands():
    rng = np.random.default_rng(3)
    period_wall = T / RTF
    delays = {s: float(rng.uniform(0.0, 3.0 * period_wall)) for s in WINDOW}
    res, proxy, _ = _hil(None, Fault(delay=lambda s: delays.get(s, 0.0)))
    cmd = res["hil"]["commands"]
    assert proxy.injected["command"]["delayed"] == len(WINDOW)
    # loopback keeps the proxy's release order, so the receiver sees exactly the proxy's inversions
    assert cmd["reordered"] == proxy.injected["command"]["receiver_sees_reordered"] > 0
    # a command held back more than two periods arrives after its period ended, whatever the scheduling
    # (80 %: a plant thread stalled for longer than that would still read it within the period)
    assert cmd["late"] >= 0.8 * sum(d > 2.0 * period_wall for d in delays.values())
    assert cmd["lost"] == 0 and cmd["valid"] == K        # the older ones arrive, counted, not applied
    _assert_degraded(res, "late")
    _finite_and_on_path(res)


def test_commands_older_than_the_stale_limit_give_zero_thrust():
    # every command delayed 0.4 s (simulated) > stale limit 0.25 s: the plant never applies one
    res, proxy, _ = _hil(None, Fault(delay=lambda s: 0.4 / RTF if s > 0 else 0.0), duration=3.0)
    h, c = res["hil"], res["columns"]
    fb = c["fallback"] > 0.5
    assert h["fallback"]["longest_s"] > 2.0 and h["fallback"]["episodes"] == 1
    assert np.all(c["thrust_port"][fb] == 0.0) and np.all(c["thrust_stbd"][fb] == 0.0) and fb[10:].all()
    assert h["commands"]["late"] >= 0.9 * h["commands"]["valid"]
    assert res["status"] == "faulted" and any("fallback" in r for r in res["reasons"])
    _finite_and_on_path(res, 5.0)


def test_a_burst_of_lost_states_holds_then_falls_back_then_resumes():
    burst = set(range(40, 50))                 # 10 periods = 0.5 s without an answer
    # at 2x real time: a stall of this busy machine must last 0.125 s (wall) to look like a fallback
    res, proxy, ctl = _hil(Fault(drop=burst), None, duration=3.5, rtf=2.0)
    h, st, c = res["hil"], res["hil"]["states_at_controller"], res["columns"]
    assert st["lost"] == 10 and ctl[0]["states"]["forward_jumps"] == 1   # the jump 39 -> 50 is accepted
    assert h["commands"]["lost"] == 10 and h["fallback"]["episodes"] >= 1
    # held while younger than 0.25 s (command 39 until t = 2.2 s), zero thrust until command 50 arrives:
    # from the second physics step of period 44 (age 0.26 s) to the end of period 49 at least (29 steps)
    fb = c["fallback"] > 0.5
    assert not fb[40:44].any() and fb[44:50].all()
    assert 0.29 - 1e-9 <= h["fallback"]["longest_s"] <= 0.30 + 4 * T
    _assert_degraded(res, "fallback")
    _finite_and_on_path(res)


@pytest.mark.parametrize("kind", ["flip", "truncate", "nan"])
def test_corrupt_packets_are_rejected_and_counted(kind):
    picks_s = set(WINDOW[2::11])                                      # 8 states
    picks_c = set(WINDOW[::7]) - picks_s                              # 12 commands of other states
    res, proxy, _ = _hil(Fault(**{kind: picks_s}), Fault(**{kind: picks_c}))
    cmd, st = res["hil"]["commands"], res["hil"]["states_at_controller"]
    label = {"flip": "flipped", "truncate": "truncated", "nan": "nonfinite"}[kind]
    assert proxy.injected["state"][label] == 8 and proxy.injected["command"][label] == 12
    reason = {"flip": "crc", "truncate": "length", "nan": "nonfinite"}[kind]
    assert cmd["rejected"][reason] == 12 and sum(cmd["rejected"].values()) == 12
    assert st["corrupt" if kind != "nan" else "nonfinite"] == 8
    assert cmd["lost"] == 8 + 12                      # a rejected packet is a lost one
    _assert_degraded(res, "rejected")
    _finite_and_on_path(res)


def test_a_jumped_sequence_number_does_not_drop_the_commands_after_it():
    # the case: one command's seq rewritten 40 ahead (with a valid CRC this time)
    res, proxy, _ = _hil(None, Fault(rewrite_seq={50: 90}))
    cmd = res["hil"]["commands"]
    assert proxy.injected["command"]["rewritten"] == 1
    assert cmd["rejected"]["unsolicited"] == 1 and cmd["lost"] == 1 and cmd["valid"] == K - 1
    _assert_degraded(res, "unsolicited")


def test_a_jumped_state_sequence_number_costs_one_control_period_at_most():
    # the case in the state direction: state 50 arrives as seq 90 with a valid CRC; before the guard
    # the controller took 90 as the newest state and discarded states 51..89 as reordered (39 periods unanswered)
    res, proxy, ctl = _hil(Fault(rewrite_seq={50: 90}), None)
    st, cmd = ctl[0]["states"], res["hil"]["commands"]
    assert proxy.injected["state"]["rewritten"] == 1
    assert ctl[0]["answered"] == K - 1, st              # every genuine state but the rewritten one
    assert st["rejected"]["inconsistent"] == 1 and st["reordered"] == 0 and st["forward_jumps"] == 1
    assert cmd["lost"] == 1 and cmd["valid"] == K - 1
    assert res["hil"]["states_at_controller"]["corrupt"] == 1
    _assert_degraded(res, "rejected")


def test_garbage_never_crashes_either_side():
    picks = set(WINDOW[::6])
    res, proxy, ctl = _hil(Fault(garbage=picks), Fault(garbage=picks))
    cmd, st = res["hil"]["commands"], res["hil"]["states_at_controller"]
    n = proxy.injected["command"]["garbage"]
    assert n == len(picks) and sum(cmd["rejected"].values()) == n and st["corrupt"] == n
    assert cmd["lost"] == 0 and ctl[0]["answered"] == K
    _assert_degraded(res, "rejected")
    _finite_and_on_path(res)


def test_a_restarted_controller_is_survived():
    res, proxy, ctl = _hil(restart=(30, 0.5), duration=8.0)
    h = res["hil"]
    assert len(ctl) == 2 and ctl[0]["answered"] > 0 and ctl[1]["answered"] > 0
    assert ctl[1]["session"] == h["session"]            # the new controller adopted the plant's session
    # at least the 0.5 s wall gap (x5 simulated) minus the stale limit without a command
    assert h["fallback"]["episodes"] >= 1 and h["fallback"]["longest_s"] >= 0.5 * RTF - 0.25 - 0.1
    assert ctl[1]["stopped_by_plant"] and res["columns"]["fallback"][-10:].sum() == 0   # answered to the end
    assert res["status"] == "faulted" and any("fallback" in r for r in res["reasons"])
    c = res["columns"]
    fb = c["fallback"] > 0.5
    inner = fb & np.roll(fb, -1)            # periods wholly in fallback (the thrust logged is the last step's)
    assert np.all(np.isfinite(c["x"])) and inner.sum() > 30 and np.all(c["thrust_port"][inner] == 0)


def test_a_nonfinite_plant_state_ends_the_run_faulted(monkeypatch):
    from auv_mj.physics.plants import MujocoPlant

    class Blows(MujocoPlant):
        steps = 0

        def step(self, thrust):
            super().step(thrust)
            Blows.steps += 1

        @property
        def state(self):
            s = super().state
            return s * np.nan if Blows.steps >= 100 else s      # t = 1.0 s

    res, _, ctl = _hil(plant=Blows, monkeypatch=monkeypatch, duration=3.0)
    h = res["hil"]
    assert res["status"] == "faulted" and h["nonfinite_state_at_s"] == pytest.approx(1.0)
    assert h["periods"] == 20 and ctl[0]["stopped_by_plant"]
    assert np.isfinite(res["metrics"]["rmse"]["y_e"])      # metrics over the finite samples


# --- command line -------------------------------------------------------------------------------------

def test_the_plants_metrics_json_reports_the_faults(tmp_path):
    """The issue's case end to end: `auv-mj hil --role plant` through the proxy with NaN values (valid
    CRC) in 1 in 20 of the states and commands; metrics.json must not say ok, and must count them."""
    scenario = load_scenario("circle", ["duration=6"])
    ctrl_sock = hil.bind(LOOPBACK, 0)
    picks_s, picks_c = set(range(12, 100, 20)), set(range(20, 100, 20))      # 5 states, 4 other commands
    errors = []

    def controller():
        try:
            hil.run_controller(scenario, hil.HILConfig(plant_port=0, timeout=10.0), sock=ctrl_sock)
        except Exception as exc:
            errors.append(exc)

    with UDPProxy((LOOPBACK, ctrl_sock.getsockname()[1]), Fault(nan=picks_s), Fault(nan=picks_c)) as proxy:
        worker = threading.Thread(target=controller)
        worker.start()
        rc = cli.main(["hil", "circle", "--role", "plant", "--plant-port", "0", "--controller-port",
                       str(proxy.controller_port), "--duration", "6", "--realtime-factor", str(RTF),
                       "--out", str(tmp_path / "h")])
        worker.join(10)
    assert rc == 0 and not errors
    m = json.loads((tmp_path / "h" / "metrics.json").read_text())
    h = m["hil"]
    assert m["status"] in ("degraded", "faulted") and m["reason"] == "; ".join(m["reasons"])
    assert h["commands"]["rejected"]["nonfinite"] == 4 and h["states_at_controller"]["nonfinite"] == 5
    assert h["commands"]["lost"] == 9 and proxy.injected["command"]["nonfinite"] == 4
    traj = np.loadtxt(tmp_path / "h" / "trajectory.csv", delimiter=",", skiprows=1)
    assert traj.shape[0] == K and np.isfinite(traj[:, 1:7]).all()      # x .. r never NaN
    _assert_degraded({"status": m["status"], "reasons": m["reasons"], "hil": h}, "nonfinite")


def test_two_concurrent_sessions_pick_their_own_ports_and_track_like_offline(tmp_path):
    # two `auv-mj hil` at once (their plants in threads here, each with its controller process); commands
    # held up to 1 s, so that this busy machine's stalls do not bring in the fallback
    args = ["paper-ellipse", "--controller", "smc", "--gains", "tuned", "--duration", "12",
            "--set", "disturbance.preset=paper", "--realtime-factor", "4", "--stale-limit", "1"]
    rcs = [None, None]

    def session(i):
        rcs[i] = cli.main(["hil", *args, "--out", str(tmp_path / f"h{i}")])

    threads = [threading.Thread(target=session, args=(i,)) for i in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(120)
    assert rcs == [0, 0]
    gains = tuned.gain_overrides("smc", tuned.load_gains())
    offline = simulate([load_scenario("paper-ellipse", ["controller.name=smc", "duration=12",
                                                        "disturbance.preset=paper", *gains])])[0]
    sessions, compared = set(), 0
    for i in range(2):
        m = json.loads((tmp_path / f"h{i}" / "metrics.json").read_text())
        h = m["hil"]
        sessions.add(h["session"])
        # no other session's traffic, nothing damaged; only lateness (or a stall) on a busy machine
        assert all("late" in r or "fallback" in r for r in m["reasons"]) and h["commands"]["foreign"] == 0
        assert h["commands"]["lost"] <= 4 and sum(h["commands"]["rejected"].values()) == 0
        assert h["latency_ms_p50"] < 50.0 and 2 < h["realtime_factor_achieved"] < 5
        # the commands act one physics step late (real latency), so the numbers are close, not equal
        # (cross-talk made x_e 3.45 m of 0.0068 m); compared unless a stall of this machine made a fallback
        if h["fallback"]["episodes"] == 0:
            compared += 1
            assert m["rmse"]["y_e"] == pytest.approx(offline.metrics["rmse"]["y_e"], rel=0.3, abs=0.02)
            assert m["rmse"]["x_e"] == pytest.approx(offline.metrics["rmse"]["x_e"], rel=0.3, abs=0.02)
        assert 0.0 <= m["saturation_fraction"] <= 1.0 and "saturated_periods" in h
        assert (tmp_path / f"h{i}" / "run.rrd").exists() and (tmp_path / f"h{i}" / "trajectory.csv").exists()
    assert len(sessions) == 2 and compared >= 1


def test_a_taken_fixed_port_fails_with_one_line(tmp_path, capsys):
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("0.0.0.0", 0))
    port = taken.getsockname()[1]
    try:
        rc = cli.main(["hil", "circle", "--role", "plant", "--plant-port", str(port), "--timeout", "1",
                       "--out", str(tmp_path / "o")])
    finally:
        taken.close()
    lines = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(lines) == 1 and f"cannot listen on UDP 0.0.0.0:{port}" in lines[0]


def test_plant_without_a_controller_fails_with_one_line(tmp_path, capsys):
    free = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    free.bind((LOOPBACK, 0))
    port = free.getsockname()[1]
    free.close()
    rc = cli.main(["hil", "circle", "--role", "plant", "--plant-port", "0", "--controller-port", str(port),
                   "--timeout", "1", "--out", str(tmp_path / "o")])
    lines = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(lines) == 1 and "no command from a controller" in lines[0]


@pytest.mark.parametrize("args, fragment", [
    (["--realtime-factor", "0"], "--realtime-factor"),
    (["--plant-port", "80"], "--plant-port must be 0 (any free port) or in [1024, 65535]"),
    (["--session", "xyz"], "--session must be 1 to 16 hexadecimal digits"),
    (["--stale-limit", "-1"], "--stale-limit must be in [0, 60]"),
    (["--role", "plant", "--controller-port", "0"], "--role plant needs the controller's --controller-port"),
])
def test_bad_hil_options(args, fragment, capsys):
    try:
        rc = cli.main(["hil", "circle", *args])
    except SystemExit as exc:        # rejected by argparse itself
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2 and fragment in err and "Traceback" not in err
