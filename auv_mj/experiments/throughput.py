"""What a study's simulation could cost at best, measured on the workers that run it.

`worker_rates` runs one `measure` job per worker of the study's pool, all at once, so the figure is
the bare rate of the plant *with the same workers* under the same load as the study:

``mujoco``
    ``mujoco.batch.Batch.step`` of the vehicle's MjModel, hydrodynamics callback installed (the
    full plant, no controller), `BATCH` simulations on one thread per worker;
``analytic``
    the compiled plant-only RK4 (`auv_mj.physics.dynamics.batch_rk4`, the step the closed loop
    calls), `BATCH` vehicles per worker;

and, for the analytic plant, the compiled closed loop itself (`auv_mj.loop.compiled`, PD on a
short paper-ellipse run, metrics only) per worker: the kernel rate that the study's simulation
phase is measured against. ``physics_bound_s`` of ``timing.json`` is the study's physics steps
divided by the summed bare rate.

Each job first loads (or, on a cold cache, compiles) the compiled kernels by running one tiny
closed-loop batch, and reports that start-up time apart, so that compilation never counts as
simulation time.
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["measure", "worker_rates", "load_kernels", "BATCH"]

BATCH = 16
#: physics steps per timed repetition of one job (about 0.3 s on MuJoCo at ~50 k steps/s)
STEPS = {"mujoco": 16_000, "analytic": 400_000}


def _best(fn, repeats: int = 3) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def load_kernels(scenario, plant: str) -> float:
    """Seconds to load (warm cache) or compile (cold) the compiled kernels `scenario` needs on
    `plant`: one control update of it, metrics only (so a command can report start-up apart from
    simulation wall time)."""
    from dataclasses import replace

    from auv_mj.loop.simulation import simulate

    t0 = time.perf_counter()
    simulate([replace(scenario, duration=scenario.control_period)], plant=plant, record=False)
    return time.perf_counter() - t0


def measure(job: tuple[str, float, str, bool]) -> dict:
    """One worker's start-up time and rates: `job` = (plant, dt [s], integrator, kernel)."""
    from auv_mj.loop.scenario import load_scenario
    from auv_mj.loop.simulation import simulate
    from auv_mj.physics.vehicle import load_vehicle

    plant, dt, integrator, kernel = job
    t0 = time.perf_counter()
    warm = load_scenario("paper-ellipse", ["duration=0.1", f"dt={dt}"])
    simulate([warm, warm], plant=plant, record=False, nthread=1)   # load the cached kernels
    startup = time.perf_counter() - t0
    params = load_vehicle()
    steps = STEPS[plant]
    per_sim = max(steps // BATCH, 1)
    if plant == "mujoco":
        import mujoco
        from mujoco import batch as mj_batch

        from auv_mj.physics import hydro
        from auv_mj.physics import model as mjmodel

        hydro.install()
        model = mjmodel.build_model(params, dt, integrator)
        b = mj_batch.Batch(model, nsim=BATCH, nthread=1)
        ctrl = b.bind("ctrl")

        def run():
            b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
            ctrl[:] = (90.0, 80.0)
            b.step(nstep=per_sim)
    else:
        from auv_mj.physics.dynamics import batch_rk4, param_vector

        prm = np.ascontiguousarray(param_vector([params] * BATCH))
        x = np.zeros((BATCH, 8 if params.thruster_tau > 0 else 6))   # 8 columns: thruster lag states
        cmd = np.tile((90.0, 80.0), (BATCH, 1))
        zeros2, zeros3, active = np.zeros((BATCH, 2)), np.zeros((BATCH, 3)), np.ones(BATCH, dtype=bool)

        def run():
            x[:] = 0.0
            batch_rk4(x, cmd, prm, zeros2, zeros3, dt, per_sim, active)
    out = {"startup_s": startup, "bare_steps_per_s": BATCH * per_sim / _best(run)}
    if kernel:
        runs = [load_scenario("paper-ellipse", ["duration=20", f"dt={dt}", f"seed={k}"]) for k in range(BATCH)]
        n = len(runs) * runs[0].updates * runs[0].substeps
        out["closed_loop_steps_per_s"] = n / _best(lambda: simulate(runs, plant=plant, record=False, nthread=1), 2)
    return out


def worker_rates(pool, plant: str, dt: float, integrator: str = "RK4", kernel: bool = False) -> dict:
    """Summed rates of all the pool's workers, measured at once (one `measure` job each), and the
    longest start-up; on a serial pool, one job (its rate times the usable cores: the serial engine's
    compiled loop threads over all of them)."""
    from auv_mj.batch.executors import available_cores, map_ordered

    serial = pool.kind == "serial"
    workers = 1 if serial else max(int(pool.workers or available_cores()), 1)
    jobs = [(plant, float(dt), integrator, kernel)] * workers
    res = map_ordered(measure, jobs, pool, desc=None)
    scale = available_cores() if serial else 1
    out = {"workers": workers if not serial else available_cores(),
           "startup_s": max(r["startup_s"] for r in res),
           "bare_steps_per_s": scale * sum(r["bare_steps_per_s"] for r in res)}
    if kernel:
        out["closed_loop_steps_per_s"] = scale * sum(r["closed_loop_steps_per_s"] for r in res)
    return out
