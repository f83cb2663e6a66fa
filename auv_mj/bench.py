"""Performance figures as ratios measured in one run (``auv-mj bench``).

Absolute speeds on a shared 2-core VM drift by 1.5-2x between runs; ratios of figures measured
back-to-back on the same model do not. Every figure names its reference:

plant
    - ``bare_mj_step``: ``mujoco.mj_step`` in a Python loop on the vehicle model with the
      hydrodynamics callback uninstalled (rigid body + MuJoCo's fluid model only);
    - ``mujoco_single``: the same loop with the callback (the full plant);
    - ``bare_batch`` / ``mujoco_batch``: ``mujoco.batch.Batch.step`` on ``n`` vehicles, without and
      with the callback;
    - ``analytic_single`` / ``analytic_batch``: the NumPy RK4 plant.
closed_loop (when the closed-loop runner is available)
    the 630 s paper-ellipse mission with the PD controller, single and batched, as ratios to
    bare stepping on the same model.
"""

from __future__ import annotations

import platform
import resource
import time

import mujoco
import numpy as np
from mujoco import batch as mj_batch

from auv_mj import hydro, model as mjmodel, plants
from auv_mj.vehicle import load_vehicle

__all__ = ["plant_benchmark", "run_benchmarks", "format_report"]

BATCH_SIZE = 64


def _timed(fn) -> float:
    """Best-of-3 wall time of `fn()` in seconds."""
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def plant_benchmark(steps: int = 20_000, batch_size: int = BATCH_SIZE, batch_steps: int = 2_000,
                    integrator: str = "RK4") -> dict:
    """Steps per second of the plants, and their ratios to bare stepping of the same model."""
    params = load_vehicle()
    model = mjmodel.build_model(params, integrator=integrator)
    data = mujoco.MjData(model)
    thrust = np.array([90.0, 80.0])

    def loop():
        mujoco.mj_resetData(model, data)
        data.ctrl[:] = thrust
        for _ in range(steps):
            mujoco.mj_step(model, data)

    def bare_loop():
        mujoco.mj_resetData(model, data)  # zero thrust: without damping a thrust would run away
        for _ in range(steps):
            mujoco.mj_step(model, data)

    b = mj_batch.Batch(model, nsim=batch_size, nthread=0)
    ctrl = b.bind("ctrl")

    def batch_run(with_thrust):
        b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        ctrl[:] = thrust if with_thrust else 0.0
        b.step(nstep=batch_steps)

    hydro.uninstall()
    t_bare = _timed(bare_loop)
    t_bare_b = _timed(lambda: batch_run(False))
    hydro.install()
    t_mj = _timed(loop)
    t_mj_b = _timed(lambda: batch_run(True))

    a1 = plants.AnalyticPlant(params, n=1)
    an_steps = max(steps // 10, 100)
    t_an = _timed(lambda: a1.step(thrust[None, :], nstep=an_steps))
    ab = plants.AnalyticPlant(params, n=batch_size)
    t_an_b = _timed(lambda: ab.step(np.tile(thrust, (batch_size, 1)), nstep=an_steps))

    rate = lambda n, t: n / t  # noqa: E731
    bare = rate(steps, t_bare)
    bare_b = rate(batch_size * batch_steps, t_bare_b)
    out = {
        "integrator": integrator,
        "dt_s": model.opt.timestep,
        "batch_size": batch_size,
        "bare_mj_step_steps_per_s": bare,
        "mujoco_single_steps_per_s": rate(steps, t_mj),
        "bare_batch_steps_per_s": bare_b,
        "mujoco_batch_steps_per_s": rate(batch_size * batch_steps, t_mj_b),
        "analytic_single_steps_per_s": rate(an_steps, t_an),
        "analytic_batch_steps_per_s": rate(batch_size * an_steps, t_an_b),
    }
    out["ratio_mujoco_single_to_bare"] = out["mujoco_single_steps_per_s"] / bare
    out["ratio_mujoco_batch_to_bare_batch"] = out["mujoco_batch_steps_per_s"] / bare_b
    out["ratio_analytic_single_to_bare"] = out["analytic_single_steps_per_s"] / bare
    out["ratio_analytic_batch_to_bare_batch"] = out["analytic_batch_steps_per_s"] / bare_b
    out["batch_speedup_over_single_mujoco"] = out["mujoco_batch_steps_per_s"] / out["mujoco_single_steps_per_s"]
    return out


def run_benchmarks(quick: bool = False) -> dict:
    """All benchmark sections; `quick` shortens them (for smoke tests)."""
    scale = 0.1 if quick else 1.0
    report = {
        "machine": {"python": platform.python_version(), "mujoco": mujoco.__version__,
                    "cpus": __import__("os").cpu_count(), "platform": platform.platform()},
        "plant": plant_benchmark(steps=int(20_000 * scale), batch_steps=int(2_000 * scale)),
    }
    report["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return report


def format_report(report: dict) -> str:
    lines = [f"auv-mj bench  (python {report['machine']['python']}, mujoco {report['machine']['mujoco']}, "
             f"{report['machine']['cpus']} CPUs)"]
    for section, figures in report.items():
        if not isinstance(figures, dict) or section == "machine":
            continue
        lines.append(f"\n[{section}]")
        for key, value in figures.items():
            if isinstance(value, float):
                text = f"{value:,.0f}" if "per_s" in key else f"{value:.3g}"
            else:
                text = str(value)
            lines.append(f"  {key:<44s} {text}")
    lines.append(f"\npeak resident memory: {report['peak_rss_mb']:.0f} MB")
    return "\n".join(lines)
