"""The physics bound of a study: its physics steps / the bare batch stepping rate of its plant.

``timing.json`` of ``reproduce`` records ``physics_bound_s``: how long the study's physics alone
would take if every step cost what bare batched stepping of the same plant costs on this machine,
measured in the same run (so the ratio ``simulation_s / physics_bound_s`` is the overhead of the
closed loop, the executor and the bookkeeping, independent of the machine's speed).

HOOK (issue 16, "speed"): the throughput work owns the reference measurement of the bare rate
(`auv_mj.bench`); `bare_batch_rate` uses ``auv_mj.bench.bare_batch_steps_per_s(plant, ...)`` when
that function exists and otherwise measures the rate itself here, the same way `auv_mj.bench`
does: ``mujoco.batch.Batch.step`` of the vehicle model with its hydrodynamics callback (one
thread per core), or the compiled analytic plant's batched RK4 step, on `nsim` vehicles.
"""

from __future__ import annotations

import time

__all__ = ["bare_batch_rate", "physics_bound"]


def bare_batch_rate(plant: str, params, dt: float, nsim: int = 64, nstep: int = 500) -> float:
    """Bare batched physics steps per second (vehicles x steps / s) of `plant` at step `dt`."""
    from auv_mj import bench

    hook = getattr(bench, "bare_batch_steps_per_s", None)
    if hook is not None:   # the speed work's implementation (issue 16)
        return float(hook(plant, params=params, dt=dt, nsim=nsim))
    import numpy as np

    if plant == "mujoco":
        import mujoco
        from mujoco import batch as mj_batch

        from auv_mj.physics import hydro
        from auv_mj.physics import model as mjmodel

        model = mjmodel.build_model(params)
        model.opt.timestep = dt
        b = mj_batch.Batch(model, nsim=nsim, nthread=0)
        hydro.install()

        def step():
            b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
            b.step(nstep=nstep)
    else:
        from auv_mj.physics.plants import AnalyticPlant

        p = AnalyticPlant(params, n=nsim, dt=dt)
        cmd = np.full((nsim, 2), 0.5 * params.thrust_max)

        def step():
            p.reset()
            p.step(cmd, nstep=nstep)
    step()                                    # warm up (compiled kernels, caches)
    best = min(_timed(step) for _ in range(3))
    return nsim * nstep / best


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def physics_bound(plant: str, params, dt: float, steps: int) -> dict:
    """``{"physics_bound_s": steps / rate, "bare_batch_steps_per_s": rate, "plant": plant}``."""
    rate = bare_batch_rate(plant, params, dt)
    return {"plant": plant, "physics_bound_s": steps / rate, "bare_batch_steps_per_s": rate}
