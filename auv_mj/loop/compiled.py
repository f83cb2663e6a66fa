"""The compiled closed loop: a whole batch of runs in Numba, without Python per control update.

`auv_mj.loop.simulation.simulate` (``engine="compiled"``, the default) hands its batch to `run`:
the autopilot (`auv_mj.loop.autopilot.update_run`), the disturbances, the divergence check,
the metrics (`auv_mj.loop.metrics.accumulate`), the log (`simulation.record_row`) and the plant
run inside one compiled function per block of control updates. Python only refills the random
draws every `auv_mj.loop.disturbances.BLOCK` updates (when a random source is on) and reports
progress; without random sources a run is one call.

One control update of run i at t = k T (the same steps, formulas and draws as the reference loop
in `simulation`, ``engine="reference"``):

    state      plant state (x, y, psi, u, v, r)                         analytic: `_ANALYTIC` x row
                                                                        MuJoCo: qpos, qvel of run i
    measure    + noise_sigma * n_k                                      disturbances.py, model §6
               or, with a navigation filter, the EKF's estimate from the   navigation/runtime.py,
               sensors sampling the true state (nav_step)                  model §8
    autopilot  guidance, law, surge, allocation, anti-windup            autopilot.py (model §2-§3)
    diverged?  non-finite, |U| > MAX_SPEED, |r| > MAX_YAW_RATE, |s1|, |y1| > limit: the run stops
    reference  trajectory tracking: s_r, U_r, dU_r/dt of update k (laws.set_reference_one, model §2.5)
    thrust     commanded thrusts x each thruster's effectiveness (and 1 - fault fraction on a
               faulty thruster from the fault time), within the limits     allocation.py, disturbances.py
    forces     tau_E = bias m_ii + delta_k sin(w t)                     disturbances.py, model §6
    current    V_c + w_k, w_{k+1} = a w_k + sigma sqrt(1 - a^2) n_k     disturbances.py, model §6
    metrics    accumulate(true errors, N, sigma, saturated)             metrics.py, model §5.1
               and, on survey paths, the per-leg metrics                leg_metrics.py
    log        record_row (if the run is recorded)                      simulation.LOG
    plant      `substeps` steps of dt with thrusts, forces and current held (zero-order hold):
               analytic: classical RK4 of M nu_r_dot + C nu_r + D nu_r = tau (`dynamics.rk4_step`,
               model §1.1, the same step as `AnalyticPlant`);
               MuJoCo: MuJoCo's C ``mj_step`` on the run's own MjModel (its true parameters and
               current) and MjData, called directly from the compiled code (`_call_mj_step`); the
               pairs are reused by the process's later batches (`_MujocoRuns`).

Threads: the runs of a batch are independent; the compiled loop releases the GIL, so with several
threads each one steps its own interleaved share of the runs (``nthread``; workers of a process
pool use one thread each).
"""

from __future__ import annotations

import ctypes
import functools
import glob
import math
import os
import threading
from collections import namedtuple
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np
from llvmlite import ir
from numba import njit, types  # pyright: ignore[reportPrivateImportUsage]
from numba.extending import intrinsic

from auv_mj.controllers import registry
from auv_mj.controllers.base import LAW_INPUT
from auv_mj.guidance.laws import STATE as GUIDANCE_STATE
from auv_mj.guidance.laws import set_reference_one
from auv_mj.guidance.path_table import path_frame
from auv_mj.jit import kernel
from auv_mj.loop import autopilot as _autopilot
from auv_mj.loop.autopilot import OUTPUT, update_run
from auv_mj.loop.disturbances import BLOCK, delivered_thrust, gauss_markov_step, thrust_effectiveness
from auv_mj.loop.leg_metrics import LEG_ACCUMULATOR, LEG_TABLE, leg_accumulate_one
from auv_mj.loop.metrics import ACCUMULATOR, LAST_OUT, LAST_OUT_XY, accumulate
from auv_mj.loop.run_log import LOG, record_row
from auv_mj.navigation.runtime import nav_command, nav_record, nav_step
from auv_mj.physics import hydro
from auv_mj.physics import model as mjmodel
from auv_mj.physics.dynamics import MEASURED, PARAMS, STATE, S, rk4_step

__all__ = ["run", "PlantArrays", "Environment", "LoopSettings", "RunState", "ANALYTIC", "MUJOCO", "REASONS"]

ANALYTIC, MUJOCO = 0, 1
#: divergence reasons by code (0: none)
REASONS = ("", "non-finite state", "speed above {speed} m/s", "yaw rate above {rate} rad/s",
           "path error beyond {limit} m")
_A = OUTPUT.index
_NI, _NO, _NLOG = LAW_INPUT.size, OUTPUT.size, LOG.size
_LEG = GUIDANCE_STATE.col("leg")

#: the plant of the batch: kind (ANALYTIC | MUJOCO), physics step dt [s], thruster lag flag;
#: analytic: states x (n, 8) = (x, y, psi, u, v, r, T_port, T_stbd) and true parameters (n, PARAMS);
#: MuJoCo: the address of mj_step and, per run, the addresses of its MjModel, MjData and of the
#: MjData arrays qpos, qvel, ctrl, userdata and of the model's opt.wind
PlantArrays = namedtuple("PlantArrays", ("kind", "dt", "lag", "x", "prm", "mj_step", "model", "data", "qpos",
                                         "qvel", "ctrl", "userdata", "wind"))
#: per-run disturbance settings (`Disturbances`) and the current block of random draws
#: thruster effectiveness (delivered / commanded, (n, 2)) and a partial fault of one thruster
#: (index 0 port, 1 starboard, -1 none; time [s]; fraction lost), delivered thrust kept in [t_min, t_max];
#: the navigation layer (`auv_mj.navigation.runtime.Navigation`, its `on` flag False without a filter)
Environment = namedtuple("Environment", ("bias", "frequency", "current0", "current_sigma", "current_a",
                                         "noise_sigma", "delta", "gm_noise", "noise", "has_force", "has_gm",
                                         "has_current", "has_noise", "thrust_gain", "fault_thruster", "fault_time",
                                         "fault_fraction", "t_min", "t_max", "has_thrust_change", "nav"))
#: loop constants: control period [s], physics steps per period, divergence limits, metrics settings,
#: and in trajectory tracking the reference per update (K, 3) (`tracking`)
LoopSettings = namedtuple("LoopSettings", ("period", "substeps", "limit", "max_speed", "max_rate", "transient",
                                           "band", "timing", "tracking"))
#: per-run results and loop memory: active flags, divergence time and reason code, the current's
#: Gauss-Markov state (n, 2), metrics accumulators (n, ACCUMULATOR), log (recorded, K, LOG) and
#: each run's log row (-1: not recorded)
RunState = namedtuple("RunState", ("active", "diverged_at", "reason", "gm", "acc", "log", "slot", "legs"))
#: per-leg metrics of survey paths (`auv_mj.loop.leg_metrics`): on, leg rows, lap length, closed
LegArrays = namedtuple("LegArrays", ("on", "rows", "length", "closed", "switching"))


# -- calling MuJoCo's C API from compiled code ------------------------------------------------------

@intrinsic
def _call_mj_step(typingctx, fn, m, d):
    """``mj_step(m, d)`` through the C function pointer `fn` (addresses as integers)."""
    sig = types.void(types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        ptr = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [ptr, ptr])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], ptr), builder.inttoptr(args[2], ptr)])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _f64_ptr(typingctx, addr):
    """The float64 pointer at address `addr` (indexed as an array: MuJoCo's qpos, qvel, ctrl, userdata, wind)."""
    sig = types.CPointer(types.float64)(types.intp)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))

    return sig, codegen


@functools.cache
def mj_step_address() -> int:
    """Address of ``mj_step`` in the libmujoco that the ``mujoco`` package loaded."""
    libs = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")))
    if not libs:
        raise RuntimeError("libmujoco not found next to the mujoco package")
    lib = ctypes.CDLL(libs[0])
    return ctypes.cast(lib.mj_step, ctypes.c_void_p).value  # pyright: ignore[reportReturnType]


# -- one run -----------------------------------------------------------------------------------------

@njit(cache=True, inline="always")
def _read_state(kind, x, qpos, qvel, out):
    """The true state (x, y, psi, u, v, r) of one run into out (6,): analytic, its state row `x`;
    MuJoCo, the addresses of its qpos and qvel (the body velocity rotated into the body frame)."""
    if kind == ANALYTIC:
        for j in range(MEASURED):
            out[j] = x[j]
    else:
        q, qd = _f64_ptr(qpos), _f64_ptr(qvel)  # pyright: ignore[reportCallIssue]  (float64 pointers)
        c, s = math.cos(q[2]), math.sin(q[2])
        out[S.x], out[S.y], out[S.psi] = q[0], q[1], q[2]
        out[S.u] = c * qd[0] + s * qd[1]
        out[S.v] = -s * qd[0] + c * qd[1]
        out[S.r] = qd[2]


@kernel
def _step_plant(plant, i, x, p, nsub, t_p, t_s, tau, cur, has_current):
    """`nsub` physics steps of run i with thrusts, disturbance force and current held; analytic:
    on its state row `x` with its parameter row `p`."""
    if plant.kind == ANALYTIC:
        lag, h = plant.lag, plant.dt
        for _ in range(nsub):
            rk4_step(x, p, lag, h, t_p, t_s, cur[0], cur[1], tau[0], tau[1], tau[2])
    else:
        ctrl, ud = _f64_ptr(plant.ctrl[i]), _f64_ptr(plant.userdata[i])  # pyright: ignore[reportCallIssue]
        ctrl[0], ctrl[1] = t_p, t_s
        ud[0], ud[1], ud[2] = tau[0], tau[1], tau[2]
        if has_current:
            wind = _f64_ptr(plant.wind[i])  # pyright: ignore[reportCallIssue]
            wind[0], wind[1], wind[2] = cur[0], cur[1], 0.0
        for _ in range(nsub):
            _call_mj_step(plant.mj_step, plant.model[i], plant.data[i])


@njit(cache=True, inline="always")
def _divergence(state, s1, y1, ls):
    """Reason code (`REASONS`) of a diverged state, 0 if fine (the reference's `_diverged`)."""
    for j in range(6):
        if not math.isfinite(state[j]):
            return 1
    u, v = state[S.u], state[S.v]
    if u ** 2 + v ** 2 > ls.max_speed * ls.max_speed:   # as the reference loop
        return 2
    if abs(state[S.r]) > ls.max_rate:
        return 3
    if not abs(s1) <= ls.limit or not abs(y1) <= ls.limit:
        return 4
    return 0


def _run_one_py(i, k0, k1, plant, cfg, ap, env, ls, rs, lg):
    """Control updates k0 <= k < k1 of run i (module docstring).

    Every array and flag of the argument tuples is read into a local once per block: an array read
    out of a tuple costs Numba a reference-count increment and decrement. The kernels called per
    update are compiled without reference counting (`auv_mj.jit.kernel`, docs/architecture.md §4):
    that, not this hoisting, removed the ~40 counting calls per update that cost as much as the
    guidance."""
    T = ls.period
    state = np.empty(6)
    meas = np.empty(6)
    inp = np.empty(_NI)
    out = np.empty(_NO)
    tau = np.empty(3)
    cur = np.zeros(2)
    # the run's rows of the autopilot's arrays
    gains, surge_gains = cfg.gains[i], cfg.surge_gains[i]
    gst, law_state, law_rate, mem = ap.guidance[i], ap.law[i], ap.law_rate[i], ap.memory[i]
    acc, gm = rs.acc[i], rs.gm[i]
    # the plant: analytic, the run's state and parameter rows; MuJoCo, its qpos and qvel addresses
    kind, nsub = plant.kind, ls.substeps
    row = i if kind == ANALYTIC else 0
    x_row, p_row = plant.x[row], plant.prm[row]
    qpos, qvel = plant.qpos[i], plant.qvel[i]
    # the environment of the run
    nav = env.nav
    nav_on, has_noise, has_force, has_gm = nav.on, env.has_noise, env.has_force, env.has_gm
    has_current, has_change = env.has_current, env.has_thrust_change
    bias, noise_sigma, noise, delta, gm_noise = env.bias[i], env.noise_sigma[i], env.noise, env.delta, env.gm_noise
    omega, current0, sg, a = env.frequency[i], env.current0[i], env.current_sigma[i], env.current_a[i]
    gain_p, gain_s = env.thrust_gain[i, 0], env.thrust_gain[i, 1]
    ft, tf, ff, t_min, t_max = env.fault_thruster[i], env.fault_time[i], env.fault_fraction[i], env.t_min, env.t_max
    tracking, timing, transient, band = ls.tracking, ls.timing, ls.transient, ls.band
    slot = rs.slot[i]
    log = rs.log[slot] if slot >= 0 else rs.log[0:0].reshape((0, _NLOG))
    legs_on, switching = lg.on, lg.switching
    leg_acc, leg_rows, leg_length, leg_closed = rs.legs[i], lg.rows, lg.length, lg.closed
    for k in range(k0, k1):
        kb = k - k0
        t = k * T
        _read_state(kind, x_row, qpos, qvel, state)
        if nav_on:   # sensors + EKF: the autopilot sees the estimate (model §8)
            nav_step(nav, i, k, kb, state, meas)
        elif has_noise:
            for j in range(6):
                meas[j] = state[j] + noise_sigma[j] * noise[kb, i, j]
        else:
            for j in range(6):
                meas[j] = state[j]
        if tracking:   # trajectory tracking: the reference point of this update (model §2.5)
            set_reference_one(gst, timing, k)
        update_run(meas, cfg, gains, surge_gains, gst, law_state, law_rate, mem, inp, out, True)
        if nav_on:
            nav_command(nav, i, out[_A.thrust_port], out[_A.thrust_stbd])
        if has_noise or nav_on:   # metrics and logs use the true errors, the autopilot the measured ones
            s1, y1 = path_frame(state[S.x], state[S.y], out[_A.x_t], out[_A.y_t], out[_A.psi_f])
        else:
            s1, y1 = out[_A.s1], out[_A.y1]
        code = _divergence(state, s1, y1, ls)
        if code:
            rs.active[i] = False
            rs.diverged_at[i] = t
            rs.reason[i] = code
            return
        for j in range(3):
            tau[j] = bias[j]
        if has_force:
            d = delta[kb, i] * math.sin(omega * t)
            for j in range(3):
                tau[j] += d
        if has_gm:
            for j in range(2):   # from the stationary distribution at k = 0
                gm[j] = gauss_markov_step(gm[j], sg, a, gm_noise[kb, i, j], k == 0)
                cur[j] = current0[j] + gm[j]
        elif has_current:
            cur[0], cur[1] = current0[0], current0[1]
        t_p, t_s = out[_A.thrust_port], out[_A.thrust_stbd]
        if has_change:   # thruster effectiveness and fault: what the plant receives
            t_p = delivered_thrust(thrust_effectiveness(0, t, gain_p, ft, tf, ff), t_p, t_min, t_max)
            t_s = delivered_thrust(thrust_effectiveness(1, t, gain_s, ft, tf, ff), t_s, t_min, t_max)
        sat = out[_A.saturated] > 0.5
        accumulate(acc, t, s1, y1, out[_A.N], out[_A.sigma], sat, T, transient, band)
        if legs_on:
            leg = gst[_LEG] if switching else -1.0   # switching: the active leg
            leg_accumulate_one(leg_acc, leg_rows, leg_length, leg_closed, out[_A.s], leg, y1)
        if slot >= 0:
            record_row(log[k], t, state, out, t_p, t_s, s1, y1, tau, cur, cfg, law_state, law_rate, mem)
            nav_record(log[k], nav, i, state, meas, noise_sigma, has_noise)
        _step_plant(plant, i, x_row, p_row, nsub, t_p, t_s, tau, cur, has_current)


def _run_runs_py(ids, k0, k1, plant, cfg, ap, env, ls, rs, lg):
    """Updates k0 <= k < k1 of the runs `ids` (the GIL is released: threads run disjoint runs)."""
    for j in range(ids.shape[0]):
        i = ids[j]
        if rs.active[i]:
            _run_one(i, k0, k1, plant, cfg, ap, env, ls, rs, lg)


_run_one = njit(cache=True)(_run_one_py)
_run_runs = njit(cache=True, nogil=True)(_run_runs_py)
_CUSTOM: dict[str, object] = {}
_POOL: dict[int, ThreadPoolExecutor] = {}


def _loop(law: str):
    """The loop for heading law `law`: the cached one for built-in laws; for a law registered at run
    time, a copy compiled (once per process) with its autopilot kernel."""
    if registry.is_builtin(law):
        return _run_runs
    if law not in _CUSTOM:
        one = njit(_autopilot.respecialise(_run_one_py, update_run=_autopilot.kernels_for(law)["update_run"]))
        _CUSTOM[law] = njit(nogil=True)(_autopilot.respecialise(_run_runs_py, _run_one=one))
    return _CUSTOM[law]


def _threads(nthread: int | None, n: int) -> int:
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    k = (1 if n < 16 else cores) if nthread is None else (cores if nthread == 0 else nthread)
    return max(1, min(k, n))


# -- the Python side: build the arrays, run the blocks ----------------------------------------------

#: per process, MjModel / MjData pairs not in use, by `auv_mj.physics.model.structure_key`: a
#: worker that runs many batches compiles and allocates once and rewrites the plant fields per run
#: (compiling the MJCF costs ~5 ms, a model copy ~0.8 ms, an MjData ~1 ms: together ~10 % of a
#: 150 s run at dt 0.05 s)
_FREE: dict[tuple, list[tuple[mujoco.MjModel, mujoco.MjData]]] = {}
_FREE_LOCK = threading.Lock()
#: pairs kept per structure key at most (the largest batch of `auv_mj.batch.runs.make_jobs` is 256)
_FREE_MAX = 512


class _MujocoRuns:
    """One MjModel and MjData per run, taken from the process's free pairs of the same structure
    (or made), with each run's plant fields written into its model, its data reset to the run's
    initial state and the current zeroed, and the addresses the compiled loop needs. `release`
    hands the pairs back; until then nothing else uses them."""

    def __init__(self, params, dt: float, integrator: str, state0: np.ndarray):
        hydro.install()
        n = len(params)
        self.key = mjmodel.structure_key(params[0], dt, integrator)
        keys = {mjmodel.structure_key(p, dt, integrator) for p in params[1:]}
        if keys - {self.key}:
            raise ValueError("the runs of one MuJoCo batch must share the vehicle's structure "
                             "(auv_mj.physics.model.structure_key)")
        with _FREE_LOCK:
            free = _FREE.setdefault(self.key, [])
            self.pairs = [free.pop() for _ in range(min(n, len(free)))]
        while len(self.pairs) < n:
            m = mjmodel.build_model(params[0], dt, integrator)
            self.pairs.append((m, mujoco.MjData(m)))
        self.models = [m for m, _ in self.pairs]
        self.datas = [d for _, d in self.pairs]
        lag = params[0].thruster_tau > 0
        for (m, d), p, s in zip(self.pairs, params, state0, strict=True):
            mjmodel.write_model_fields(m, p)
            mujoco.mj_resetData(m, d)
            c, sn = math.cos(s[S.psi]), math.sin(s[S.psi])
            d.qpos[0:3] = s[S.x:S.psi + 1]
            d.qvel[0:3] = (c * s[S.u] - sn * s[S.v], sn * s[S.u] + c * s[S.v], s[S.r])
            d.ctrl[:] = 0.0
            d.userdata[:] = 0.0
            m.opt.wind[:] = 0.0
        addr = lambda objs: np.array(objs, dtype=np.int64)  # noqa: E731
        self.arrays = PlantArrays(
            MUJOCO, float(dt), bool(lag), np.zeros((1, STATE.size)), np.zeros((1, PARAMS.size)),   # unused rows
            int(mj_step_address()),
            addr([m._address for m in self.models]), addr([d._address for d in self.datas]),
            addr([d.qpos.ctypes.data for d in self.datas]), addr([d.qvel.ctypes.data for d in self.datas]),
            addr([d.ctrl.ctypes.data for d in self.datas]), addr([d.userdata.ctypes.data for d in self.datas]),
            addr([m.opt.wind.ctypes.data for m in self.models]))

    def release(self) -> None:
        """Hand the pairs back to the process's free list (the arrays' addresses are void after)."""
        with _FREE_LOCK:
            free = _FREE.setdefault(self.key, [])
            free.extend(self.pairs[:max(_FREE_MAX - len(free), 0)])
        self.pairs, self.models, self.datas = [], [], []


def _analytic_arrays(prm: np.ndarray, dt: float, lag: bool, state0: np.ndarray) -> PlantArrays:
    x = np.zeros((state0.shape[0], STATE.size))
    x[:, :MEASURED] = state0
    empty = np.zeros(state0.shape[0], dtype=np.int64)
    return PlantArrays(ANALYTIC, float(dt), bool(lag), x, np.ascontiguousarray(prm), 0, empty, empty, empty, empty,
                       empty, empty, empty)


def run(autopilot, dist, plant: str, params, dt: float, integrator: str, state0: np.ndarray, K: int,
        substeps: int, metrics_cfg, limits: tuple[float, float, float], keep: np.ndarray, nthread: int | None,
        progress=None, legs=None, switching: bool = False, nav=None):
    """Run the batch; returns (RunState, K) with the accumulators, divergence data and log.

    Parameters
    ----------
    autopilot : auv_mj.loop.autopilot.Autopilot (reset)
    dist : auv_mj.loop.disturbances.Disturbances
    plant : {"mujoco", "analytic"}
    params : list of the runs' true VehicleParams
    dt, integrator : physics step [s] and MuJoCo integrator
    state0 : (n, 6) initial states
    K, substeps : control updates and physics steps per update
    metrics_cfg : MetricsConfig
    limits : (divergence distance [m], max speed [m/s], max yaw rate [rad/s])
    keep : (n,) bool, runs whose log is kept
    nthread : threads (None: 1 below 16 runs, else all; 0: all)
    progress : callable progress(k, K), called between blocks
    legs : auv_mj.loop.leg_metrics.LegMetricsAccumulator or None (survey paths)
    switching : waypoint switching guidance (legs by the guidance's active leg)
    nav : auv_mj.navigation.runtime.NavigationRuns or None (no filter)
    """
    from auv_mj.physics.dynamics import param_vector

    n = autopilot.n
    state0 = np.ascontiguousarray(state0, dtype=float).reshape(n, 6)
    lag = params[0].thruster_tau > 0
    if plant == "mujoco":
        holder = _MujocoRuns(params, dt, integrator, state0)
        arrays = holder.arrays
    elif plant == "analytic":
        holder = None
        arrays = _analytic_arrays(param_vector(params), dt, lag, state0)
    else:
        raise ValueError(f"plant must be 'mujoco' or 'analytic' (got {plant!r})")
    slot = np.where(keep, np.cumsum(keep) - 1, -1).astype(np.int64)
    acc = np.zeros((n, ACCUMULATOR.size))
    acc[:, LAST_OUT] = -np.inf
    acc[:, LAST_OUT_XY] = -np.inf
    if legs is not None:
        lg = LegArrays(True, np.ascontiguousarray(legs.rows, dtype=float), float(legs.length), bool(legs.closed),
                       bool(switching))
        leg_acc = legs.acc
    else:
        lg = LegArrays(False, np.zeros((1, LEG_TABLE.size)), 1.0, False, False)
        leg_acc = np.zeros((n, 1, LEG_ACCUMULATOR.size))
    rs = RunState(np.ones(n, dtype=np.bool_), np.full(n, np.nan), np.zeros(n, dtype=np.int64), np.zeros((n, 2)), acc,
                  np.full((int(keep.sum()), K, LOG.size), np.nan), slot, leg_acc)
    timing = autopilot.timing   # trajectory tracking: (K, 3) s_r, U_r, dU_r/dt per update, else None
    ls = LoopSettings(float(autopilot.period), int(substeps), float(limits[0]), float(limits[1]), float(limits[2]),
                      float(metrics_cfg.transient), float(metrics_cfg.settling_band),
                      np.ascontiguousarray(timing if timing is not None else np.zeros((1, 3)), dtype=float),
                      timing is not None)
    if nav is None:
        from auv_mj.navigation.runtime import NavigationRuns

        nav = NavigationRuns([], [], np.zeros(PARAMS.size), autopilot.period)
    random = dist._force is not None or dist._current is not None or dist._noise is not None or nav.on
    chunk = BLOCK if (random or progress is not None) else max(K, 1)
    threads = _threads(nthread, n)
    loop = _loop(autopilot.law.name)
    ids = [np.arange(j, n, threads, dtype=np.int64) for j in range(threads)]   # interleaved: balanced
    pool = _POOL.setdefault(threads, ThreadPoolExecutor(threads)) if threads > 1 else None
    # thruster effectiveness and faults (per-run draws of `Disturbances`, where it has them)
    f = lambda name, default: np.ascontiguousarray(getattr(dist, name, default))  # noqa: E731
    thrust_gain = f("thrust_gain", np.ones((n, 2))).astype(float)
    fault_thruster = f("fault_thruster", np.full(n, -1)).astype(np.int64)
    fault_time, fault_fraction = f("fault_time", np.full(n, np.inf)).astype(float), f("fault_fraction", np.zeros(n))
    thrust_change = bool((thrust_gain != 1.0).any() or (fault_thruster >= 0).any())
    nominal = autopilot.nominal
    for k0 in range(0, K, chunk):
        k1 = min(k0 + chunk, K)
        delta, gm, noise = dist.block_draws() if random else (np.zeros((0, n)), np.zeros((0, n, 2)),
                                                               np.zeros((0, n, 6)))
        env = Environment(np.ascontiguousarray(dist.bias, dtype=float),
                          np.ascontiguousarray(dist.frequency, dtype=float),
                          np.ascontiguousarray(dist.current0, dtype=float),
                          np.ascontiguousarray(dist.current_sigma, dtype=float),
                          np.ascontiguousarray(dist.current_a, dtype=float),
                          np.ascontiguousarray(dist.noise_sigma, dtype=float), delta, gm, noise,
                          dist._force is not None, dist._current is not None, bool(dist.has_current),
                          dist._noise is not None, thrust_gain, fault_thruster, fault_time,
                          fault_fraction.astype(float), float(nominal.thrust_min), float(nominal.thrust_max),
                          thrust_change, nav.arrays(nav.block()))
        if pool is None:
            loop(ids[0], k0, k1, arrays, autopilot.config, autopilot.state, env, ls, rs, lg)  # pyright: ignore[reportCallIssue]
        else:
            for f in [pool.submit(loop, part, k0, k1, arrays, autopilot.config, autopilot.state, env, ls, rs, lg)  # pyright: ignore[reportArgumentType, reportCallIssue]
                      for part in ids]:
                f.result()
        if progress is not None:
            progress(k1, K)
        if not rs.active.any():
            break
    if holder is not None:   # (after an exception the pairs are simply left to the garbage collector)
        holder.release()
    return rs
