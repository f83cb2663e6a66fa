"""The closed-loop runner: one entry point, `simulate`, for a single run and for a batch of runs.

Two engines run the same steps with the same kernels and give the same numbers (tested to 1e-9):
``engine="compiled"`` (default) hands the batch to `auv_mj.loop.compiled`, where whole blocks of
control updates -- autopilot, disturbances, divergence, metrics, log and the plant (the analytic
RK4 or MuJoCo's C ``mj_step``) -- run in Numba without Python between updates;
``engine="reference"`` is the Python loop below over the batched `auv_mj.physics.plants`.

Per control update k (t_k = k T, T = control period), for all runs of the batch at once:

    1. measure      state (true) -> measured state (+ noise)             auv_mj.loop.disturbances
                    or, with a navigation filter, the EKF's estimate       auv_mj.navigation.runtime
    2. autopilot    guidance, heading law, surge loop, allocation and     auv_mj.loop.autopilot
                    anti-windup (one `Autopilot.command`)
    3. environment  disturbance forces and current for the coming period
    4. metrics/log  sample k (true errors, commanded N, saturation)      auv_mj.loop.metrics
    5. plant        `substeps` physics steps of dt with the thrusts held (zero-order hold)

Runs that diverge (non-finite state, an error beyond ``metrics.divergence_distance``, or a speed or
yaw rate beyond physical bounds) stop stepping; their status is
``"diverged"`` and their metrics are infinite, while the rest of the batch finishes.

A batch holds runs with the same `batch_key` (structure and timing); gains, seeds, disturbances,
uncertainty and initial states may differ per run. Each run's randomness comes only from its own
seed, so a batch of N runs gives the numbers of N single runs.

``record=False`` is the metrics-only mode used by tuning and large studies: no per-step history is
kept, so memory does not grow with the horizon.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from auv_mj.guidance.laws import STATE as GUIDANCE_STATE
from auv_mj.guidance.path_table import path_frame
from auv_mj.loop import compiled
from auv_mj.loop.autopilot import OUTPUT, Autopilot
from auv_mj.loop.disturbances import Disturbances, draw
from auv_mj.loop.leg_metrics import LegMetricsAccumulator, leg_table
from auv_mj.loop.metrics import MetricsAccumulator
from auv_mj.loop.run_log import LOG, record_row
from auv_mj.loop.scenario import Scenario, batch_key
from auv_mj.navigation.runtime import NavigationRuns, nav_record
from auv_mj.physics.dynamics import STATE
from auv_mj.physics.plants import PLANTS, make_plant

_X = STATE.index   # the plant state by name

__all__ = ["RunResult", "simulate", "LOG", "LOG_COLUMNS", "MAX_SPEED", "MAX_YAW_RATE", "ENGINES"]

ENGINES = ("compiled", "reference")

LOG_COLUMNS = LOG.fields
_A = OUTPUT.index
_LEG = GUIDANCE_STATE.col("leg")
MAX_SPEED = 20.0      # [m/s] beyond this a run has diverged (the hull's top speed is ~1.4 m/s)
MAX_YAW_RATE = 20.0   # [rad/s]


@dataclass
class RunResult:
    """One run's outcome.

    Attributes
    ----------
    scenario : Scenario
    plant : str
    status : {"ok", "diverged"}
    metrics : dict (see auv_mj.loop.metrics)
    log : dict of column -> (K,) array, or None in metrics-only mode
    diverged_at : float or None
        Time of the update at which divergence was detected [s].
    reason : str
    draws : dict or None
        The run's random draws (true parameters, current, thruster fault; `Draws.to_dict`).
    """

    scenario: Scenario
    plant: str
    status: str
    metrics: dict
    log: dict | None
    diverged_at: float | None = None
    reason: str = ""
    draws: dict | None = None

    def metrics_document(self, config=None) -> dict:
        """``metrics.json`` content (contracts): identification, status, metrics, configuration
        (`config`: what to store as the configuration, default the scenario's ``to_dict()``)."""
        s = self.scenario
        return {"scenario": s.name, "controller": s.controller.name, "plant": self.plant, "seed": s.seed,
                "status": self.status, "diverged_at": self.diverged_at, "reason": self.reason,
                "duration": s.duration, "dt": s.dt, "control_period": s.control_period,
                **self.metrics, "draws": self.draws, "config": s.to_dict() if config is None else config}


def simulate(scenarios: Sequence[Scenario], plant: str = "mujoco", record: bool | Sequence[bool] = True,
             nthread: int | None = None, progress=None, engine: str = "compiled") -> list[RunResult]:
    """Run a batch of closed-loop scenarios together.

    Parameters
    ----------
    scenarios : sequence of Scenario
        All with the same `batch_key`.
    plant : {"mujoco", "analytic"}
    record : bool or sequence of bool (one per run)
        Keep the per-update log (`LOG_COLUMNS`) of all runs, or of the flagged ones; False for
        metrics only.
    nthread : int, optional
        Threads (default: one below 16 runs, else all cores; 0: all cores).
    progress : callable, optional
        Called as ``progress(k, K)`` during the run (every `BLOCK` updates in the compiled engine,
        every 1 % in the reference one).
    engine : {"compiled", "reference"}
        ``"compiled"``: the whole loop in compiled code (`auv_mj.loop.compiled`). ``"reference"``:
        the same loop with Python per control update over the batched plants of
        `auv_mj.physics.plants` (the reference the compiled loop is tested against).
    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES} (got {engine!r})")
    runs = list(scenarios)
    if not runs:
        return []
    key = batch_key(runs[0])
    if any(batch_key(s) != key for s in runs[1:]):
        raise ValueError("scenarios of one batch must share structure and timing (auv_mj.loop.scenario.batch_key)")
    s0 = runs[0]
    n = len(runs)
    T, sub, K = s0.control_period, s0.substeps, s0.updates
    nominal = s0.vehicle_params()
    path = s0.make_path()
    draws = [draw(s.disturbance, s.seed, nominal, s.duration) for s in runs]   # per-seed plant, current, fault
    true_params = [d.true_params for d in draws]
    state0 = np.array([s.initial() for s in runs], dtype=float)
    autopilot = Autopilot(path, s0.guidance, s0.controller.name, [s.controller.gains for s in runs],
                          [s.controller.surge for s in runs], s0.controller.allocation, nominal, T, updates=K)
    nav = NavigationRuns([s.navigation for s in runs], [s.seed for s in runs], autopilot.config.nominal, T)
    # with the navigation filter its sensors replace the measurement noise (docs/model.md §8): the
    # noise stream is not drawn (its numbers would go unused; the other streams are their own)
    dist = Disturbances([s.disturbance for s in runs], [s.seed for s in runs], true_params, T, draws,
                        noise=not nav.on)
    acc = MetricsAccumulator(n, T, s0.metrics)
    switching = s0.guidance.switching != "off"
    table = leg_table(path, switching)
    legs = None if table is None else LegMetricsAccumulator(n, T, table, path.points)   # pyright: ignore[reportAttributeAccessIssue]  # survey paths only
    limit = s0.metrics.divergence_distance
    keep = np.broadcast_to(np.asarray(record, dtype=bool), (n,)).copy()
    slot = np.cumsum(keep) - 1                       # run -> row of the log array
    if engine == "compiled":
        if plant not in PLANTS:
            raise ValueError(f"plant must be one of {PLANTS} (got {plant!r})")
        rs = compiled.run(autopilot, dist, plant, true_params, s0.dt, s0.integrator, state0, K, sub, s0.metrics,
                          (limit, MAX_SPEED, MAX_YAW_RATE), keep, nthread, progress, legs, switching, nav)
        acc.acc = rs.acc
        if legs is not None:
            legs.acc = rs.legs
        reasons = [compiled.REASONS[c].format(speed=MAX_SPEED, rate=MAX_YAW_RATE, limit=limit) for c in rs.reason]
        return _results(runs, plant, acc, legs, rs.diverged_at, reasons, keep, slot, rs.log, T, K, draws, nav)
    options = {"integrator": s0.integrator, "nthread": nthread} if plant == "mujoco" else {}
    pl = make_plant(plant, true_params, n=n, dt=s0.dt, **options)
    pl.reset(state0)
    noisy = dist.noise_sigma.any() or nav.on
    rec_ids = np.flatnonzero(keep)
    log = np.full((rec_ids.size, K, LOG.size), np.nan)
    record_any = rec_ids.size > 0

    active = np.ones(n, dtype=bool)
    diverged_at = np.full(n, np.nan)
    reasons = [""] * n
    no_current = np.zeros((n, 2))
    every = max(K // 100, 1)
    newly = np.zeros(n, dtype=bool)
    all_active = True
    has_current = dist.has_current
    for k in range(K):
        t = k * T
        state = pl.state
        meas = dist.measure(state)
        if nav.on:   # the sensors sample the truth, the autopilot sees the EKF's estimate (model §8)
            ids = np.flatnonzero(active)
            meas = meas.copy()
            meas[ids] = nav.estimate(k, state[ids], ids)
        cmd = autopilot.command(meas)
        if nav.on:
            nav.command(cmd.thrust[ids], ids)
        if noisy:  # metrics and logs use the true errors, the controller the measured ones
            s1, y1 = _true_errors(state, cmd.array)
        else:
            s1, y1 = cmd.s1, cmd.y1
        # divergence: non-finite or unphysical state, or an error beyond the divergence distance
        if _diverged(state, s1, y1, limit, MAX_SPEED, MAX_YAW_RATE, active, newly):
            for i in np.flatnonzero(newly):
                diverged_at[i] = t
                reasons[i] = _reason(state[i], s1[i], y1[i], limit)
            active &= ~newly
            all_active = False
        thrust, sat = np.ascontiguousarray(cmd.thrust), cmd.saturated
        if dist.has_thrust_change:   # thrust effectiveness and thruster fault: what the plant delivers
            thrust = dist.thrust(thrust, t, nominal.thrust_min, nominal.thrust_max)
            cmd.array[:, _A.thrust_port], cmd.array[:, _A.thrust_stbd] = thrust[:, 0], thrust[:, 1]
        tau_e = dist.forces(t)
        pl.set_disturbance(tau_e)
        current = no_current
        if has_current:
            current = dist.current()
            pl.set_current(current)
        acc.update(t, s1, y1, cmd.N, cmd.sigma, sat, active)
        if legs is not None:   # switching: the active leg of this sample is the guidance state's
            legs.update(cmd.s, y1, active, autopilot.state.guidance[:, _LEG] if switching else None)
        if record_any:
            _record(log, rec_ids, k, t, state, cmd.array, thrust, s1, y1, tau_e, current, autopilot.config,
                    autopilot.state)
            for j, i in enumerate(rec_ids):
                nav_record(log[j, k], nav.arrays(nav._block), i, state[i], meas[i], dist.noise_sigma[i],
                           bool(dist.noise_sigma.any()))
        if all_active:
            pl.step(thrust, nstep=sub)
        elif active.any():
            pl.step(thrust, nstep=sub, ids=np.flatnonzero(active))
        else:
            break
        if progress is not None and k % every == 0:
            progress(k, K)

    return _results(runs, plant, acc, legs, diverged_at, reasons, keep, slot, log, T, K, draws, nav)


def _results(runs, plant, acc, legs, diverged_at, reasons, keep, slot, log, T, K, draws, nav) -> list[RunResult]:
    results = []
    for i, s in enumerate(runs):
        div = not np.isnan(diverged_at[i])
        run_log = None
        if keep[i]:
            last = K if not div else int(round(diverged_at[i] / T))
            run_log = {c: col.copy() for c, col in LOG.view(log[slot[i], :last]).items()}
        metrics = acc.result(i, div)
        if legs is not None:
            metrics["legs"] = None if div else legs.result(i)
        metrics["navigation"] = nav.result(i)
        run_draws = draws[i].to_dict()
        if nav.on:
            run_draws["navigation"] = nav.draws_dict(i)
        results.append(RunResult(s, plant, "diverged" if div else "ok", metrics, run_log,
                                 float(diverged_at[i]) if div else None, reasons[i], run_draws))
    return results


@njit(cache=True)
def _diverged(state, s1, y1, limit, max_speed, max_rate, active, newly):
    """Flag (in `newly`) the active runs that diverged at this update; True if any did."""
    found = False
    for i in range(state.shape[0]):
        bad = False
        for j in range(6):
            if not math.isfinite(state[i, j]):
                bad = True
        bad = (bad or state[i, 3] ** 2 + state[i, 4] ** 2 > max_speed * max_speed or abs(state[i, 5]) > max_rate
               or not abs(s1[i]) <= limit or not abs(y1[i]) <= limit)
        newly[i] = bad and active[i]
        found = found or newly[i]
    return found


@njit(cache=True)
def _true_errors(state, g):
    """Path-frame errors of the true state w.r.t. the target of autopilot output g (n, OUTPUT)."""
    n = state.shape[0]
    s1, y1 = np.empty(n), np.empty(n)
    for i in range(n):
        s1[i], y1[i] = path_frame(state[i, _X.x], state[i, _X.y], g[i, _A.x_t], g[i, _A.y_t], g[i, _A.psi_f])
    return s1, y1


@njit(cache=True)
def _record(log, ids, k, t, state, a, thrust, s1, y1, tau_e, current, cfg, ap):
    """Write update k of runs `ids` into log (len(ids), K, LOG.size); `cfg`, `ap`: the autopilot's
    config and state (`AutopilotConfig`, `AutopilotState`) after the update."""
    for j in range(ids.shape[0]):
        i = ids[j]
        record_row(log[j, k], t, state[i], a[i], thrust[i, 0], thrust[i, 1], s1[i], y1[i], tau_e[i], current[i], cfg,
                   ap.law[i], ap.law_rate[i], ap.memory[i])


def _reason(state, s1, y1, limit) -> str:
    if not np.isfinite(state).all():
        return "non-finite state"
    if np.hypot(state[_X.u], state[_X.v]) > MAX_SPEED:
        return f"speed above {MAX_SPEED} m/s"
    if abs(state[_X.r]) > MAX_YAW_RATE:
        return f"yaw rate above {MAX_YAW_RATE} rad/s"
    if not (abs(s1) <= limit and abs(y1) <= limit):
        return f"path error beyond {limit} m"
    return "unknown"
