"""Real-time hardware-in-the-loop mode: plant and controller as separate processes over UDP.

The **plant** process steps the MuJoCo vehicle in real time (or `realtime_factor` times faster),
one physics step of dt at a time, paced by the wall clock. Every control period it adds the
scenario's sensor noise and sends the measured state; it applies each thrust command from the
physics step after the one in which the command arrives (so the controller's computation and the
network delay act as real latency), and holds the last command until a newer one comes (a stale
command is counted). Disturbance forces and the current are applied by the plant, as in
`auv_mj.loop.simulation`.

The **controller** process (`auv_mj.loop.autopilot.Autopilot`: guidance + heading law + surge loop +
allocation + anti-windup, the same object as the offline runner) waits for a state, computes the
thrusts and answers with a command. It can run on
another machine (``--role controller --host PLANT_IP``), or be replaced by real hardware that
speaks the protocol below.

Protocol (UDP datagrams, little endian):

=========== ============================ ===================================================
message     struct                       fields
=========== ============================ ===================================================
state       ``<I7d`` (60 bytes)          seq, sim time [s], x, y, psi [m, m, rad], u, v [m/s], r [rad/s]
command     ``<I7d`` (60 bytes)          seq of the state it answers, T_port, T_stbd [N], and telemetry:
                                         target arc length s [m], psi_d [rad], N [N m], sigma,
                                         saturated (1.0 if the allocation saturated, else 0.0)
stop        ``<I`` = 0xFFFFFFFF          the plant's end of the run
=========== ============================ ===================================================

The plant sends states to the controller's port and listens on its own; the run's log, metrics and
recording are written by the plant, with the latency of every command (state sent -> command
received, wall clock), the deadline overruns of the real-time loop and the stale periods.
"""

from __future__ import annotations

import math
import socket
import struct
import time
from dataclasses import dataclass

import numpy as np

from auv_mj.loop.autopilot import Autopilot
from auv_mj.loop.disturbances import Disturbances
from auv_mj.loop.metrics import from_log
from auv_mj.guidance.path_table import PathTable, lookup, path_frame
from auv_mj.physics.plants import MujocoPlant
from auv_mj.loop.scenario import Scenario

__all__ = ["HILError", "HILConfig", "run_plant", "run_controller", "STATE", "COMMAND", "STOP_SEQ"]

STATE = struct.Struct("<I7d")
COMMAND = struct.Struct("<I7d")
STOP_SEQ = 0xFFFFFFFF
STOP = struct.pack("<I", STOP_SEQ)


class HILError(RuntimeError):
    """A hardware-in-the-loop run could not proceed (no peer, timeout); one-line message."""


@dataclass(frozen=True)
class HILConfig:
    """Network and pacing of a HIL run.

    Attributes
    ----------
    host : str
        The peer's address (the controller's, seen from the plant, and vice versa).
    plant_port, controller_port : int
        UDP ports the plant and the controller listen on.
    realtime_factor : float
        Simulated seconds per wall-clock second (1 = real time).
    timeout : float
        Wall seconds to wait for the first command (plant) or for any state (controller).
    """

    host: str = "127.0.0.1"
    plant_port: int = 47810
    controller_port: int = 47811
    realtime_factor: float = 1.0
    timeout: float = 10.0


def _socket(port: int, timeout: float | None) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(("0.0.0.0", port))
    except OSError as exc:
        raise HILError(f"cannot listen on UDP port {port} ({exc.strerror})") from None
    sock.settimeout(timeout)
    return sock


def run_controller(scenario: Scenario, cfg: HILConfig) -> dict:
    """The controller side: answer every state with a command until the plant says stop."""
    autopilot = Autopilot.from_scenarios([scenario])
    sock = _socket(cfg.controller_port, cfg.timeout)
    peer = (cfg.host, cfg.plant_port)
    answered, compute = 0, []
    try:
        while True:
            try:
                data, _ = sock.recvfrom(256)
            except TimeoutError:
                raise HILError(f"no state from the plant for {cfg.timeout:g} s (listening on UDP "
                               f"{cfg.controller_port})") from None
            if len(data) == 4 and struct.unpack("<I", data)[0] == STOP_SEQ:
                break
            if len(data) != STATE.size:
                continue  # not ours
            t0 = time.perf_counter()
            seq, _t, *state = STATE.unpack(data)
            sock.sendto(command_message(seq, autopilot.command(np.array([state]))), peer)
            compute.append(time.perf_counter() - t0)
            answered += 1
    finally:
        sock.close()
    return {"answered": answered, "compute_ms_p50": 1e3 * float(np.median(compute)) if compute else math.nan}


def command_message(seq: int, out) -> bytes:
    """The command datagram answering state `seq`, from an `AutopilotOutput` of one run."""
    return COMMAND.pack(seq, out.thrust_port[0], out.thrust_stbd[0], out.s[0], out.psi_d[0], out.N[0],
                        out.sigma[0], float(out.saturated[0]))


def run_plant(scenario: Scenario, cfg: HILConfig) -> dict:
    """The plant side: real-time stepping, sending states, applying commands; returns the run."""
    if not cfg.realtime_factor > 0:
        raise ValueError("realtime_factor must be > 0")
    p_nom = scenario.vehicle_params()
    true = scenario.disturbance.true_params(p_nom)
    plant = MujocoPlant(true, dt=scenario.dt, integrator=scenario.integrator)
    plant.reset(np.array([scenario.initial_state]))
    dist = Disturbances([scenario.disturbance], [scenario.seed], [true], scenario.control_period)
    table = PathTable.from_path(scenario.make_path())
    sub, K = scenario.substeps, scenario.updates
    sock = _socket(cfg.plant_port, 0.0)
    sock.setblocking(False)
    peer = (cfg.host, cfg.controller_port)
    cols = ("t", "x", "y", "psi", "u", "v", "r", "thrust_port", "thrust_stbd", "s", "x_e", "y_e", "psi_d",
            "N", "sigma", "saturated", "command_age_ms", "stale")
    log = np.full((K, len(cols)), np.nan)
    sent_at = np.full(K, np.nan)
    latency = np.full(K, np.nan)
    cmd = np.zeros((1, 2))
    telemetry = (math.nan,) * 5
    last_seq, overruns, stale = -1, 0, 0
    h_wall = scenario.dt / cfg.realtime_factor

    def drain():
        nonlocal cmd, telemetry, last_seq
        while True:
            try:
                data = sock.recv(256)
            except (BlockingIOError, InterruptedError):
                return
            if len(data) != COMMAND.size:
                continue
            seq, tp, ts, *tel = COMMAND.unpack(data)
            if seq > last_seq and seq < K:      # drop late duplicates and out-of-order answers
                last_seq = seq
                cmd = np.array([[tp, ts]])
                telemetry = tuple(tel)
                latency[seq] = time.perf_counter() - sent_at[seq]

    # wait for the controller to answer a first state before starting the clock
    t_start = time.perf_counter()
    while last_seq < 0:
        sock.sendto(STATE.pack(0, 0.0, *plant.state[0]), peer)
        sent_at[0] = time.perf_counter()
        time.sleep(0.01)
        drain()
        if time.perf_counter() - t_start > cfg.timeout:
            sock.close()
            raise HILError(f"no command from a controller at {cfg.host}:{cfg.controller_port} within "
                           f"{cfg.timeout:g} s (start one with: auv-mj hil SCENARIO --role controller)")
    latency[0] = np.nan  # the start-up handshake is not a control-loop latency
    next_wall = t_loop = time.perf_counter()
    try:
        for k in range(K):
            state = plant.state
            meas = dist.measure(state)
            if k > 0:
                sock.sendto(STATE.pack(k, k * scenario.control_period, *meas[0]), peer)
                sent_at[k] = time.perf_counter()
            plant.set_disturbance(dist.forces(k * scenario.control_period))
            if dist.has_current:
                plant.set_current(dist.current())
            for _ in range(sub):
                drain()
                plant.step(cmd)
                next_wall += h_wall
                delay = next_wall - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                elif -delay > h_wall:
                    overruns += 1
            if last_seq < k:
                stale += 1   # this period's state was not answered during the period
            s = telemetry[0]
            x, y = state[0, 0], state[0, 1]
            if math.isfinite(s):
                px, py, psi_f, _, _ = lookup(table.data, table.ds, table.length, table.closed, table.turn, s)
                x_e, y_e = path_frame(x, y, px, py, psi_f)
            else:
                x_e = y_e = math.nan
            log[k] = (k * scenario.control_period, *state[0], *plant.saturate(cmd)[0], s, x_e, y_e,
                      *telemetry[1:], 1e3 * latency[k], float(last_seq < k))
    finally:
        for _ in range(3):
            sock.sendto(STOP, peer)
        sock.close()
    wall = time.perf_counter() - t_loop
    columns = {c: log[:, j] for j, c in enumerate(cols)}
    ok = np.isfinite(columns["x_e"])
    metrics = from_log(columns["t"][ok], columns["x_e"][ok], columns["y_e"][ok], columns["N"][ok],
                       columns["saturated"][ok] > 0.5, scenario.control_period, scenario.metrics,
                       columns["sigma"][ok])
    lat = latency[np.isfinite(latency)] * 1e3
    return {
        "columns": columns,
        "metrics": metrics,
        "hil": {
            "realtime_factor_requested": cfg.realtime_factor,
            "realtime_factor_achieved": scenario.duration / wall,
            "wall_s": wall,
            "commands_received": int(lat.size),
            "latency_ms_p50": float(np.median(lat)) if lat.size else math.nan,
            "latency_ms_p99": float(np.percentile(lat, 99)) if lat.size else math.nan,
            "latency_ms_max": float(lat.max()) if lat.size else math.nan,
            "stale_periods": int(stale),
            "deadline_overruns": int(overruns),
        },
    }
