"""What a study's simulation could cost at best, measured on the workers that run it, while it runs.

The physics bound of ``timing.json`` is the study's physics steps divided by the bare rate of its
plant on the same workers. On a shared machine that rate moves by 2-3x within seconds (the
development VM's bare ``mj_step`` took 6-14 us in one quiet process), so one measurement before the
study says little about the minutes that follow (it gave 0.59-1.03x for the same code). The rate is
therefore sampled *during* the simulation: `Probe` items are interleaved with the study's jobs
(`auv_mj.batch.runs.run_many`, ``probe=``), spread evenly over its estimated cost, and each one
times, on whichever worker takes it, by that worker's CPU clock (so that time the worker waits for a
core -- the study's own main process writing files, anything else -- is not taken from the bound: it
counts against the study) but at the speed the machine's cores have at that moment,

``mujoco``
    ``mujoco.batch.Batch.step`` of the vehicle's MjModel, hydrodynamics callback installed (the
    full plant, no controller): `BATCH` simulations on one thread, `PROBE_STEPS` physics steps;
``analytic``
    the compiled plant-only RK4 (`auv_mj.physics.dynamics.batch_rk4`, the step the closed loop
    calls) of `BATCH` vehicles;

and, for the analytic plant, the compiled closed loop (`auv_mj.loop.compiled`) on `KERNEL_BATCH`
seeds of a run of the study's own kind (`Probe.scenario`, metrics only): the kernel rate, timed as
the difference between the batch run for 2 `KERNEL_UPDATES` and for `KERNEL_UPDATES` updates, so
that the per-run set-up (draws, initial states: the same in both) cancels. `ProbeLog`
collects the probes in the parent: a worker's rate is the probes' steps over their summed time
(every probe weighs by its duration, as the study's own steps do), the pool's rate that times the
workers. The probes' own time stays inside the simulation's wall time (about 1 % of it), so the
ratio reported errs against the study.

`warm_workers`, before the study, has every worker load (or, on a cold cache, compile) the compiled
kernels, so that compilation never counts as simulation time.
"""

from __future__ import annotations

import operator
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from auv_mj.loop.scenario import Scenario

__all__ = ["Probe", "ProbeLog", "probes_for", "warm_workers", "load_kernels", "BATCH", "PROBES", "PROBE_STEPS"]

BATCH = 16
#: probes per simulation phase (spread over its estimated cost), and how often one of them also times
#: the kernel (every KERNEL_EVERY-th: a kernel probe costs ~3x a bare one)
PROBES, KERNEL_EVERY = 48, 4
#: physics steps of one bare probe: ~25-50 ms on MuJoCo, ~10-20 ms analytic (small next to a job)
PROBE_STEPS = {"mujoco": 4_000, "analytic": 200_000}
#: runs and control updates of a kernel probe (timed at KERNEL_UPDATES and twice as many)
KERNEL_BATCH, KERNEL_UPDATES = 8, 500


def load_kernels(scenario, plant: str) -> float:
    """Seconds to load (warm cache) or compile (cold) the compiled kernels `scenario` needs on
    `plant`: one control update of it, metrics only (so a command can report start-up apart from
    simulation wall time)."""
    from auv_mj.loop.simulation import simulate

    t0 = time.perf_counter()
    simulate([replace(scenario, duration=scenario.control_period)], plant=plant, record=False)
    return time.perf_counter() - t0


def _warm(job: tuple[str, float]) -> float:
    """One worker's start-up: load the cached kernels (two tiny runs of paper-ellipse)."""
    from auv_mj.loop.scenario import load_scenario
    from auv_mj.loop.simulation import simulate

    plant, dt = job
    t0 = time.perf_counter()
    warm = load_scenario("paper-ellipse", ["duration=0.1", f"dt={dt}"])
    simulate([warm, warm], plant=plant, record=False, nthread=1)
    return time.perf_counter() - t0


def warm_workers(pool, plant: str, dt: float) -> dict:
    """Load the compiled kernels on every worker of `pool` (one job each, all at once); returns the
    workers and the longest start-up [s]."""
    from auv_mj.batch.executors import available_cores, map_ordered

    serial = pool.kind == "serial"
    workers = 1 if serial else max(int(pool.workers or available_cores()), 1)
    res = map_ordered(_warm, [(plant, float(dt))] * workers, pool, desc=None)
    return {"workers": available_cores() if serial else workers, "startup_s": max(res)}


#: per worker process: the bare stepping function of each (plant, dt, integrator), built once
_BARE: dict[tuple, Callable[[], int]] = {}


def _bare_stepper(plant: str, dt: float, integrator: str) -> Callable[[], int]:
    """A function that steps `BATCH` bare plants `PROBE_STEPS[plant]` steps from rest (thrusts
    90 / 80 N held) and returns the steps taken; built once per process."""
    key = (plant, float(dt), integrator)
    if key in _BARE:
        return _BARE[key]
    from auv_mj.physics.vehicle import load_vehicle

    params = load_vehicle()
    per_sim = max(PROBE_STEPS[plant] // BATCH, 1)
    if plant == "mujoco":
        import mujoco
        from mujoco import batch as mj_batch

        from auv_mj.physics import hydro
        from auv_mj.physics import model as mjmodel

        hydro.install()
        b = mj_batch.Batch(mjmodel.build_model(params, dt, integrator), nsim=BATCH, nthread=1)
        ctrl = b.bind("ctrl")

        def run() -> int:
            b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
            ctrl[:] = (90.0, 80.0)
            b.step(nstep=per_sim)
            return BATCH * per_sim
    else:
        from auv_mj.physics.dynamics import plant_only_stepper

        run = plant_only_stepper(params, BATCH, dt, per_sim)
    run()   # first call: any lazy set-up out of the timing
    _BARE[key] = run
    return run


@dataclass(frozen=True)
class Probe:
    """One timing sample, evaluated by a worker between two of the study's jobs (picklable).

    plant, dt, integrator : the study's plant and physics step
    scenario : a run of the study's kind, or None: with it, the probe also times the compiled closed
        loop on `KERNEL_BATCH` seeds of it, metrics only (the kernel rate, module docstring)
    """

    plant: str
    dt: float
    integrator: str = "RK4"
    scenario: Scenario | None = None

    def __call__(self) -> dict:
        run = _bare_stepper(self.plant, self.dt, self.integrator)
        t0 = time.process_time()
        steps = run()
        out = {"bare_steps": steps, "bare_s": time.process_time() - t0}
        if self.scenario is not None:
            from auv_mj.loop.simulation import simulate

            s = self.scenario
            seconds = []
            for m in (1, 2):
                runs = [replace(s, duration=m * KERNEL_UPDATES * s.control_period, seed=s.seed + k)
                        for k in range(KERNEL_BATCH)]
                t0 = time.process_time()
                simulate(runs, plant=self.plant, record=False, nthread=1)
                seconds.append(time.process_time() - t0)
            out["kernel_s"] = max(seconds[1] - seconds[0], 1e-9)
            out["kernel_steps"] = KERNEL_BATCH * KERNEL_UPDATES * s.substeps
        return out


def probes_for(plant: str, dt: float, kernel_scenario: Scenario | None = None,
               integrator: str = "RK4") -> list[Probe]:
    """The probes a study interleaves with its jobs, taken in turn (`auv_mj.batch.runs.run_many`):
    bare ones, and with `kernel_scenario` every `KERNEL_EVERY`-th also timing the kernel on it."""
    bare = Probe(plant, float(dt), integrator)
    if kernel_scenario is None:
        return [bare]
    return [Probe(plant, float(dt), integrator, kernel_scenario)] + [bare] * (KERNEL_EVERY - 1)


class ProbeLog:
    """The probes' results, collected in the parent (`add` is run_many's ``on_probe``)."""

    def __init__(self, workers: int):
        self.workers = max(int(workers), 1)
        self.items: list[dict] = []

    def add(self, result: dict) -> None:
        self.items.append(result)

    def fill(self, pool, probes: list[Probe], count: int = PROBES) -> None:
        """If no probe ran (every run was read back by ``--resume``), run `count` of `probes` (taken
        in turn) now, on the pool's idle workers: a bound of a moment, not of the study's minutes."""
        from auv_mj.batch.executors import map_ordered

        if not self.items:
            for r in map_ordered(operator.call, [probes[k % len(probes)] for k in range(count)], pool, desc=None):
                self.add(r)

    def _rate(self, steps: str, seconds: str) -> float:
        got = [r for r in self.items if steps in r]
        if not got:
            raise RuntimeError("no probe ran: the bound cannot be measured")
        return self.workers * sum(r[steps] for r in got) / sum(r[seconds] for r in got)

    def bare_steps_per_s(self) -> float:
        """The pool's bare rate: a worker's (probes' steps over their time) times the workers."""
        return self._rate("bare_steps", "bare_s")

    def kernel_steps_per_s(self) -> float:
        """The pool's compiled closed-loop rate (probes with a scenario)."""
        return self._rate("kernel_steps", "kernel_s")

    def spread(self) -> tuple[float, float]:
        """The slowest and fastest single bare probe, as pool rates [steps/s] (how much the machine
        moved during the phase)."""
        r = [self.workers * x["bare_steps"] / x["bare_s"] for x in self.items]
        return min(r), max(r)
