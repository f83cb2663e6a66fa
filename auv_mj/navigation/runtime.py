"""The navigation layer inside the control loop: sensors + EKF per control update, for every engine.

One control update k of run i with the filter on (docs/model.md §8.3), called by the compiled loop
(`auv_mj.loop.compiled`), the reference loop (`auv_mj.loop.simulation`) and the HIL controller
(`auv_mj.experiments.hil`) through the same compiled `nav_step`:

    1. k = 0: the estimate starts at the truth plus the drawn initial error, P = the prior;
       k > 0: time update from k-1 with the thrusts commanded at k-1 (`ekf.predict`)
    2. the true gyro bias takes its random-walk step
    3. a fix pinged earlier arrives (k = ping + delay): update on the cloned ping position
    4. a new fix is pinged (k a multiple of its spacing): the position is cloned (delay > 0) or
       updated at once (delay 0); lost fixes and outliers are drawn here
    5. compass, gyro and DVL updates at their own sample times (their NIS recorded; only fixes,
       the one sensor with gross outliers, are gated: gating a sensor without outliers only lets
       an overconfident filter reject the measurements that would correct it)
    6. the autopilot's input is the estimate (x, y, psi, u, v, r); the errors against the truth and
       the NEES of (x, y, psi) are accumulated
After the autopilot, `nav_command` stores the commanded thrusts for the next time update.
"""

from __future__ import annotations

import math
import time
from collections import namedtuple
from collections.abc import Sequence

import numpy as np
from numba import njit

from auv_mj.jit import kernel
from auv_mj.loop.disturbances import BLOCK
from auv_mj.loop.run_log import LOG, NAV_COLUMNS
from auv_mj.navigation import ekf
from auv_mj.navigation.config import NavigationConfig
from auv_mj.navigation.layout import ACC, DRAWS, MEMORY, REJECT_LIMIT, SENSORS, STATE
from auv_mj.navigation.sensors import block_draws, generators, sensor_row

__all__ = ["Navigation", "NavigationRuns", "nav_step", "nav_command", "nav_record", "NAV_COLUMNS",
           "filter_cost_us"]

_S, _C, _D, _M, _Q = STATE.index, SENSORS.index, DRAWS.index, MEMORY.index, ACC.index
_L = LOG.index
NX = STATE.size

#: what the compiled loop receives (one per block): on flag, estimate (n, NX), covariance (n, NX, NX),
#: MEMORY (n, ...), ACC (n, ...), SENSORS (n, ...), nominal model (PARAMS), this block's DRAWS
#: (BLOCK, n, ...), control period [s], discrete process noise (n, NX), and per-run scratch of an update
#: (allocated once, not per update: FP (n, NX, NX), the measurement rows H (n, 2, NX), zero between
#: uses, innovation and noise (n, 2), P H^T and the gain (n, NX, 2), the Jacobian block (n, 6, 6))
Navigation = namedtuple("Navigation", ("on", "xh", "P", "mem", "acc", "sp", "prm", "draws", "period", "qd",
                                       "work", "H", "nu", "R", "PHt", "K", "A6"))



@kernel
def _start(xh, P, sp, mem, state):
    for a in range(NX):
        xh[a] = 0.0
        for b in range(NX):
            P[a, b] = 0.0
    xh[_S.x], xh[_S.y] = state[0] + sp[_C.e0_x], state[1] + sp[_C.e0_y]
    xh[_S.psi] = state[2] + sp[_C.e0_psi]
    xh[_S.u], xh[_S.v], xh[_S.r] = state[3] + sp[_C.e0_u], state[4] + sp[_C.e0_v], state[5] + sp[_C.e0_r]
    P[0, 0] = P[1, 1] = sp[_C.p0_position] ** 2
    P[2, 2] = sp[_C.p0_heading] ** 2
    P[3, 3] = P[4, 4] = sp[_C.p0_velocity] ** 2
    P[5, 5] = sp[_C.p0_yaw_rate] ** 2
    P[6, 6] = P[7, 7] = sp[_C.p0_current] ** 2
    P[8, 8] = sp[_C.p0_bias] ** 2
    P[9, 9] = P[10, 10] = 1.0
    mem[_M.gyro_bias] = sp[_C.gyro_bias0]
    mem[_M.outage_left] = 0.0
    mem[_M.fix_pending] = 0.0
    mem[_M.fix_rejects_in_row] = 0.0
    mem[_M.last_fix_t] = 0.0
    mem[_M.thrust_port] = mem[_M.thrust_stbd] = 0.0
    mem[_M.started] = 1.0


@kernel
def _nx(mem):
    """The states the filter's kernels work on: all, or without the position clone while no fix
    is in flight (its rows and columns are then zero with unit variance: `ekf.drop_clone`)."""
    return NX if mem[_M.fix_pending] > 0.5 else NX - 2


@kernel
def _due(k, every):
    return k % int(every) == 0


@kernel
def nav_step(nav, i, k, kb, state, meas, sense=True):
    """Update k of run i (module docstring): sensors sample the true `state` (6,), the filter runs,
    and `meas` (6,) receives the estimate the autopilot uses. `kb` is k's row in `nav.draws`.
    With `sense` False the update only predicts (no sensor data reached the filter: a lost HIL
    state packet); the estimate still goes to `meas` but no statistics are accumulated."""
    xh, P, sp, mem, acc = nav.xh[i], nav.P[i], nav.sp[i], nav.mem[i], nav.acc[i]
    d = nav.draws[kb, i]
    T = nav.period
    t = k * T
    FP, H, nu, R, PHt, K, A6 = nav.work[i], nav.H[i], nav.nu[i], nav.R[i], nav.PHt[i], nav.K[i], nav.A6[i]
    if mem[_M.started] < 0.5:
        _start(xh, P, sp, mem, state)
    else:
        ekf.predict(xh, P, nav.prm, T, mem[_M.thrust_port], mem[_M.thrust_stbd], nav.qd[i], A6, FP, _nx(mem))
        mem[_M.gyro_bias] += sp[_C.gyro_walk] * math.sqrt(T) * d[_D.n_walk]
    mem[_M.fix_now] = 0.0
    if not sense:
        for j in range(6):
            meas[j] = xh[j]
        return
    # 3. the fix in flight arrives
    if mem[_M.fix_pending] > 0.5 and k >= mem[_M.fix_arrival]:
        H[0, _S.x_ping] = 1.0
        H[1, _S.y_ping] = 1.0
        nu[0], nu[1] = mem[_M.fix_z_x] - xh[_S.x_ping], mem[_M.fix_z_y] - xh[_S.y_ping]
        R[0] = R[1] = sp[_C.fix_sigma] ** 2
        _fix_update(xh, P, H, nu, R, sp, mem, acc, t, PHt, K)
        ekf.drop_clone(xh, P)
        H[0, _S.x_ping] = 0.0
        H[1, _S.y_ping] = 0.0
    # 4. a new ping
    if (sp[_C.fix_enabled] > 0.5 and _due(k, sp[_C.fix_every])
            and not (sp[_C.fix_off_t0] <= t < sp[_C.fix_off_t1])):
        if d[_D.u_fix] < sp[_C.fix_dropout]:
            acc[_Q.fixes_lost] += 1.0
        else:
            zx = state[0] + sp[_C.fix_sigma] * d[_D.n_fix_x]
            zy = state[1] + sp[_C.fix_sigma] * d[_D.n_fix_y]
            outlier = d[_D.u_outlier] < sp[_C.fix_outlier_p]
            if outlier:
                zx += sp[_C.fix_outlier_sigma] * d[_D.n_out_x]
                zy += sp[_C.fix_outlier_sigma] * d[_D.n_out_y]
                acc[_Q.outliers] += 1.0
            mem[_M.fix_outlier] = 1.0 if outlier else 0.0
            mem[_M.fix_z_x], mem[_M.fix_z_y] = zx, zy
            if sp[_C.fix_delay] < 0.5:
                H[0, _S.x] = 1.0
                H[1, _S.y] = 1.0
                nu[0], nu[1] = zx - xh[_S.x], zy - xh[_S.y]
                R[0] = R[1] = sp[_C.fix_sigma] ** 2
                _fix_update(xh, P, H, nu, R, sp, mem, acc, t, PHt, K)
                H[0, _S.x] = 0.0
                H[1, _S.y] = 0.0
            else:
                ekf.clone_position(xh, P)
                mem[_M.fix_pending] = 1.0
                mem[_M.fix_arrival] = k + sp[_C.fix_delay]
    # 5. compass, gyro, DVL
    if _due(k, sp[_C.compass_every]) and not d[_D.u_compass] < sp[_C.compass_dropout]:
        z = ekf.wrap(state[2] + sp[_C.compass_bias] + sp[_C.compass_sigma] * d[_D.n_compass])
        H[0, _S.psi] = 1.0
        nu[0] = ekf.wrap(z - xh[_S.psi])
        R[0] = sp[_C.compass_sigma] ** 2
        nis, ok = ekf.update(xh, P, H, 1, nu, R, math.inf, PHt, K, _nx(mem))
        _count(acc, _Q.nis_compass, _Q.n_compass, _Q.rej_compass, nis, ok)
        H[0, _S.psi] = 0.0
    if _due(k, sp[_C.gyro_every]) and not d[_D.u_gyro] < sp[_C.gyro_dropout]:
        z = state[5] + mem[_M.gyro_bias] + sp[_C.gyro_sigma] * d[_D.n_gyro]
        H[0, _S.r] = 1.0
        H[0, _S.gyro_bias] = 1.0
        nu[0] = z - xh[_S.r] - xh[_S.gyro_bias]
        R[0] = sp[_C.gyro_sigma] ** 2
        nis, ok = ekf.update(xh, P, H, 1, nu, R, math.inf, PHt, K, _nx(mem))
        _count(acc, _Q.nis_gyro, _Q.n_gyro, _Q.rej_gyro, nis, ok)
        H[0, _S.r] = 0.0
        H[0, _S.gyro_bias] = 0.0
    if _due(k, sp[_C.dvl_every]):
        lost = False
        if mem[_M.outage_left] > 0.0:
            mem[_M.outage_left] -= sp[_C.dvl_every]
            lost = True
        elif d[_D.u_outage] < sp[_C.dvl_outage_p]:
            mem[_M.outage_left] = -math.log(1.0 - d[_D.u_outage_len]) * sp[_C.dvl_outage_updates]
            lost = True
        elif d[_D.u_dvl] < sp[_C.dvl_dropout]:
            lost = True
        if lost:
            acc[_Q.dvl_lost] += 1.0
        else:
            sg = sp[_C.dvl_fraction] * math.hypot(state[3], state[4]) + sp[_C.dvl_floor]
            sh = sp[_C.dvl_fraction] * math.hypot(xh[_S.u], xh[_S.v]) + sp[_C.dvl_floor]
            H[0, _S.u] = 1.0
            H[1, _S.v] = 1.0
            nu[0] = state[3] + sg * d[_D.n_dvl_u] - xh[_S.u]
            nu[1] = state[4] + sg * d[_D.n_dvl_v] - xh[_S.v]
            R[0] = R[1] = sh * sh
            nis, ok = ekf.update(xh, P, H, 2, nu, R, math.inf, PHt, K, _nx(mem))
            _count(acc, _Q.nis_dvl, _Q.n_dvl, _Q.rej_dvl, nis, ok)
            H[0, _S.u] = 0.0
            H[1, _S.v] = 0.0
    # 6. the autopilot's input; errors against the truth
    for j in range(6):
        meas[j] = xh[j]
    ex, ey, ep = state[0] - xh[0], state[1] - xh[1], ekf.wrap(state[2] - xh[2])
    e2 = ex * ex + ey * ey
    acc[_Q.n] += 1.0
    acc[_Q.sum_pos2] += e2
    acc[_Q.max_pos] = max(acc[_Q.max_pos], math.sqrt(e2))
    acc[_Q.sum_psi2] += ep * ep
    acc[_Q.max_psi] = max(acc[_Q.max_psi], abs(ep))
    acc[_Q.sum_nees] += _nees3(P, ex, ey, ep)
    acc[_Q.n_nees] += 1.0
    acc[_Q.longest_gap] = max(acc[_Q.longest_gap], t - mem[_M.last_fix_t])


@kernel
def _fix_update(xh, P, H, nu, R, sp, mem, acc, t, PHt, K):
    gate = sp[_C.gate2] if mem[_M.fix_rejects_in_row] < REJECT_LIMIT else math.inf
    nis, ok = ekf.update(xh, P, H, 2, nu, R, gate, PHt, K, _nx(mem))
    mem[_M.fix_rejects_in_row] = 0.0 if ok else mem[_M.fix_rejects_in_row] + 1.0
    mem[_M.fix_pending] = 0.0
    mem[_M.fix_now] = 1.0
    mem[_M.fix_nis] = nis
    mem[_M.fix_rejected] = 0.0 if ok else 1.0
    mem[_M.fix_x], mem[_M.fix_y] = mem[_M.fix_z_x], mem[_M.fix_z_y]
    if ok:
        acc[_Q.fixes] += 1.0
        acc[_Q.nis_fix] += nis
        acc[_Q.n_fix] += 1.0
        mem[_M.last_fix_t] = t
    else:
        acc[_Q.fixes_rejected] += 1.0
        if mem[_M.fix_outlier] > 0.5:
            acc[_Q.outliers_rejected] += 1.0


@kernel
def _count(acc, i_nis, i_n, i_rej, nis, ok):
    if ok:
        acc[i_nis] += nis
        acc[i_n] += 1.0
    else:
        acc[i_rej] += 1.0


@kernel
def _nees3(P, ex, ey, ep):
    """e^T P3^-1 e for the (x, y, psi) block P3 of P (explicit 3 x 3 inverse)."""
    a, b, c = P[0, 0], P[0, 1], P[0, 2]
    e, f = P[1, 1], P[1, 2]
    i_ = P[2, 2]
    c00 = e * i_ - f * f
    c01 = -(b * i_ - c * f)
    c02 = b * f - c * e
    c11 = a * i_ - c * c
    c12 = -(a * f - b * c)
    c22 = a * e - b * b
    det = a * c00 + b * c01 + c * c02
    q = (ex * (c00 * ex + c01 * ey + c02 * ep) + ey * (c01 * ex + c11 * ey + c12 * ep)
         + ep * (c02 * ex + c12 * ey + c22 * ep))
    return q / det


@kernel
def nav_command(nav, i, thrust_port, thrust_stbd):
    """Keep the thrusts the autopilot commanded at this update [N] (the next time update's input)."""
    nav.mem[i, _M.thrust_port] = thrust_port
    nav.mem[i, _M.thrust_stbd] = thrust_stbd


@njit(cache=True)
def nav_record(row, nav, i, state, meas, noise_sigma, has_noise):
    """The navigation columns of a `LOG` row: with the filter, the estimate, its 1-sigma, the
    current and gyro-bias estimates, the NEES and this update's fix; without, what the autopilot
    measured and the noise's sigma (0 without noise)."""
    row[_L.x_hat], row[_L.y_hat], row[_L.psi_hat] = meas[0], meas[1], meas[2]
    row[_L.u_hat], row[_L.v_hat], row[_L.r_hat] = meas[3], meas[4], meas[5]
    if nav.on:
        P, xh, mem = nav.P[i], nav.xh[i], nav.mem[i]
        row[_L.x_hat_sd], row[_L.y_hat_sd] = math.sqrt(P[0, 0]), math.sqrt(P[1, 1])
        row[_L.psi_hat_sd], row[_L.xy_hat_cov] = math.sqrt(P[2, 2]), P[0, 1]
        row[_L.current_x_hat], row[_L.current_y_hat] = xh[_S.current_x], xh[_S.current_y]
        row[_L.gyro_bias_hat] = xh[_S.gyro_bias]
        row[_L.nees] = _nees3(P, state[0] - xh[0], state[1] - xh[1], ekf.wrap(state[2] - xh[2]))
        if mem[_M.fix_now] > 0.5:
            row[_L.fix_x], row[_L.fix_y] = mem[_M.fix_x], mem[_M.fix_y]
            row[_L.fix_nis], row[_L.fix_rejected] = mem[_M.fix_nis], mem[_M.fix_rejected]
    else:
        s = noise_sigma if has_noise else np.zeros(6)
        row[_L.x_hat_sd], row[_L.y_hat_sd], row[_L.psi_hat_sd] = s[0], s[1], s[2]
        row[_L.xy_hat_cov] = 0.0


@njit(cache=True)
def nav_nees(nav, i, state):
    """NEES of run i's (x, y, psi) estimate against the true `state` (for the log)."""
    xh = nav.xh[i]
    return _nees3(nav.P[i], state[0] - xh[0], state[1] - xh[1], ekf.wrap(state[2] - xh[2]))


@njit(cache=True)
def _steps(nav, ids, k, kb, states, meas, sense):
    for j in range(ids.shape[0]):
        nav_step(nav, ids[j], k, kb, states[j], meas[j], sense)


@njit(cache=True)
def _commands(nav, ids, thrust):
    for j in range(ids.shape[0]):
        nav_command(nav, ids[j], thrust[j, 0], thrust[j, 1])


class NavigationRuns:
    """The navigation layer of a batch of n runs (one `NavigationConfig` and seed per run).

    ``runs.on`` tells whether a filter runs. The compiled loop takes `arrays` once per block of
    `BLOCK` updates; the Python-per-update users (reference loop, HIL controller) call
    ``estimate(k, states)`` and then ``command(thrust)`` once per control update.
    """

    def __init__(self, configs: Sequence[NavigationConfig], seeds: Sequence[int], nominal_prm: np.ndarray,
                 period: float):
        self.n = n = len(configs)
        self.configs = list(configs)
        self.on = bool(configs and configs[0].on)
        if any(c.on != self.on for c in self.configs):
            raise ValueError("the runs of one batch must all use the filter or none")
        self.period = float(period)
        self.prm = np.ascontiguousarray(nominal_prm, dtype=float)
        m = n if self.on else 0
        self.xh = np.zeros((m, NX))
        self.P = np.zeros((m, NX, NX))
        self.mem = np.zeros((m, MEMORY.size))
        self.acc = np.zeros((m, ACC.size))
        self.work = np.zeros((m, NX, NX))
        self.scratch = (np.zeros((m, 2, NX)), np.zeros((m, 2)), np.zeros((m, 2)), np.zeros((m, NX, 2)),
                        np.zeros((m, NX, 2)), np.zeros((m, 6, 6)))   # H, nu, R, PHt, K, A6 (Navigation)
        self.draws: list[dict | None] = [None] * n
        rows = []
        if self.on:
            for j, (c, s) in enumerate(zip(self.configs, seeds, strict=True)):
                row, doc = sensor_row(c, s, self.period)
                rows.append(row)
                self.draws[j] = doc
            self._gens = generators(seeds)
        self.sp = np.ascontiguousarray(np.array(rows).reshape(m, SENSORS.size))
        sp = SENSORS.view(self.sp)
        T = self.period
        self.qd = np.zeros((m, NX))
        for j, f in enumerate(("q_position", "q_position", "q_heading", "q_velocity", "q_velocity", "q_yaw_rate",
                               "q_current", "q_current", "gyro_walk")):
            self.qd[:, j] = sp[f] ** 2 * T
        self._empty = np.zeros((0, max(m, 1), DRAWS.size))
        self._block = self._empty
        self._k0 = None

    def block(self) -> np.ndarray:
        """The next `BLOCK` updates' draws (BLOCK, n, DRAWS.size) (empty without a filter)."""
        return block_draws(self._gens) if self.on else self._empty

    def arrays(self, draws: np.ndarray) -> Navigation:
        return Navigation(self.on, self.xh, self.P, self.mem, self.acc, self.sp, self.prm, draws, self.period,
                          self.qd, self.work, *self.scratch)

    # -- Python per update (reference loop, HIL) ---------------------------------------------------
    def estimate(self, k: int, states: np.ndarray, ids: np.ndarray | None = None, sense: bool = True) -> np.ndarray:
        """Update k (0, 1, 2, ... in order) of the runs `ids` (default all) for true states (len(ids), 6);
        returns the estimates (len(ids), 6). `sense` False: a prediction only (`nav_step`)."""
        ids = np.arange(self.n, dtype=np.int64) if ids is None else np.asarray(ids, dtype=np.int64)
        if k % BLOCK == 0 and k != self._k0:
            self._block = self.block()
            self._k0 = k
        states = np.ascontiguousarray(states, dtype=float).reshape(len(ids), 6)
        meas = np.empty_like(states)
        _steps(self.arrays(self._block), ids, int(k), int(k % BLOCK), states, meas, bool(sense))
        return meas

    def command(self, thrust: np.ndarray, ids: np.ndarray | None = None) -> None:
        """Keep the commanded thrusts (len(ids), 2) for the next time update."""
        ids = np.arange(self.n, dtype=np.int64) if ids is None else np.asarray(ids, dtype=np.int64)
        _commands(self.arrays(self._block), ids, np.ascontiguousarray(thrust, dtype=float).reshape(len(ids), 2))

    # -- results --------------------------------------------------------------------------------------
    def result(self, i: int) -> dict:
        """The ``navigation`` block of run i's ``metrics.json`` (docs/model.md §8.6)."""
        if not self.on:
            return {"filter": "none"}
        a = ACC.unpack(self.acc[i])
        n = max(a["n"], 1.0)

        def nis(name, dof=1):
            cnt = a[f"n_{name}"]
            return {"mean_nis": a[f"nis_{name}"] / cnt if cnt else None, "updates": int(cnt), "dof": dof}

        xh = self.xh[i]
        return {
            "filter": "ekf",
            "position_error_rms": math.sqrt(a["sum_pos2"] / n), "position_error_max": a["max_pos"],
            "heading_error_rms": math.sqrt(a["sum_psi2"] / n), "heading_error_max": a["max_psi"],
            "heading_error_rms_deg": math.degrees(math.sqrt(a["sum_psi2"] / n)),
            "mean_nees": a["sum_nees"] / max(a["n_nees"], 1.0), "nees_dof": 3,
            "fixes_accepted": int(a["fixes"]), "fixes_rejected": int(a["fixes_rejected"]),
            "fixes_lost": int(a["fixes_lost"]), "outliers_drawn": int(a["outliers"]),
            "outliers_rejected": int(a["outliers_rejected"]), "longest_time_without_fix": a["longest_gap"],
            "dvl_samples_lost": int(a["dvl_lost"]),
            "nis": {"compass": nis("compass"), "gyro": nis("gyro"), "dvl": nis("dvl", 2),
                    "fix": {"mean_nis": a["nis_fix"] / a["n_fix"] if a["n_fix"] else None,
                            "updates": int(a["n_fix"]), "dof": 2, "rejected": int(a["fixes_rejected"])}},
            "final_estimate": {"current": [float(xh[_S.current_x]), float(xh[_S.current_y])],
                               "gyro_bias": float(xh[_S.gyro_bias])},
        }

    def draws_dict(self, i: int) -> dict | None:
        return self.draws[i]


def filter_cost_us(updates: int = 20000) -> float:
    """Measured cost of one filter update (sensors + EKF, every sensor at its default rate, the
    fix delayed) [us], single run, best of 3."""
    from auv_mj.physics.dynamics import param_vector
    from auv_mj.physics.vehicle import load_vehicle

    prm = param_vector(load_vehicle("flatfish-185"))
    best = math.inf
    for _ in range(3):
        runs = NavigationRuns([NavigationConfig(filter="ekf")], [0], prm, 0.05)
        nav = runs.arrays(runs.block())
        state = np.array([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
        meas = np.empty((1, 6))
        ids = np.zeros(1, dtype=np.int64)
        _bench(nav, ids, 1, state, meas)   # compile / warm up
        t0 = time.perf_counter()
        _bench(nav, ids, updates, state, meas)
        best = min(best, time.perf_counter() - t0)
    return best / updates * 1e6


@njit(cache=True)
def _bench(nav, ids, updates, state, meas):
    for k in range(updates):
        _steps(nav, ids, k, k % nav.draws.shape[0], state, meas, True)
        nav_command(nav, 0, 100.0, 100.0)
