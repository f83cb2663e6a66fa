"""Performance figures as ratios measured in one run (``auv-mj bench``).

Absolute speeds on a shared 2-core VM drift by 1.5-2x between runs; ratios of figures measured
back-to-back on the same model do not. Every figure names its reference:

plant
    - ``bare_mj_step``: ``mujoco.mj_step`` in a Python loop on the vehicle model with the
      hydrodynamics callback uninstalled (rigid body + MuJoCo's fluid model only);
    - ``mujoco_single``: the same loop with the callback (the full plant);
    - ``mujoco_timer_speedup``: that loop with the null ``mjcb_time`` auv-mj installs over MuJoCo's
      own profiling timers (`auv_mj.physics.hydro`: the clock read at every pipeline stage);
    - ``bare_batch`` / ``mujoco_batch``: ``mujoco.batch.Batch.step`` on ``n`` vehicles, without and
      with the callback;
    - ``analytic_single`` / ``analytic_batch``: the NumPy RK4 plant.
closed_loop
    the 630 s paper-ellipse mission with the PD controller, single and batched (64 seeds), as
    ratios to bare stepping on the same model.
memory
    peak resident memory of a metrics-only batch of 1000 runs, at two horizons, and of ``auv-mj
    compare`` with 1,000 and 10,000 seeds (``peak_rss_mb_by_seeds``, their ratio; flat: the study
    streams its runs); every subprocess imports the installed package whatever the working directory.
startup
    two fresh processes in turn import the loop and make a first run, sharing a new, empty Numba
    cache folder: the first compiles the kernels, the second must load them all (``kernels_compiled``
    0); the compile time apart from the run (``compile_s``).
hil
    seconds from process start until the HIL controller answers a first state and until the HIL
    plant sends its first one (``controller_ready_s``, ``plant_ready_s``; warm cache; target <= 5 s).
tuning
    two iterations of the salp-swarm tuning of STA-SOSMC at population 30, projected to 50, as a
    ratio to bare batched stepping and as a speed-up over one run at a time.
rl
    ``vector_env_steps_per_s``: environment steps per second of the compiled Gymnasium vector
    environment (auv_mj.envs.vector) with N = 1000 vehicles on the paper ellipse, one step = one
    control period of 0.05 s = 5 RK4 physics steps of 0.01 s on the analytic plant, random actions,
    per-episode randomisation and autoresets included (wall time, all threads); on one thread per
    CPU second (``vector_env_one_thread_steps_per_cpu_s``, process CPU time: insensitive to other
    load, the per-core figure) and over the one-thread compiled closed loop timed in turn with it
    (``ratio_to_compiled_loop``); beside them the MuJoCo single environment
    (``auv_mj/PathFollowing-v0``), the speed-up of the vector environment over it, and the 1-minute
    load average during the run.
compiled
    the compiled closed loop (PD, paper-ellipse) over the plant-only compiled RK4 on the same
    vehicles (``ratio_closed_loop_to_plant_only``: the two timed in turn, `_paired`), and on MuJoCo
    over bare batched stepping.
navigation
    the EKF's cost per control update and a mission with and without it.

Every ratio whose target is stated is of two measurements timed alternately (`_paired`: the median
of per-round ratios), not of two best-of-3 minutes apart: on this VM the speed of a core moves by
2x within a minute, which once made the closed loop read 0.49x of the plant-only step when timed
apart and 0.77x when timed in turn.

Longer than 600 lines because every section's measurement sits here beside the others (and the
fresh-process programs they run), so that one command measures them all back-to-back.
"""

from __future__ import annotations

import os
import platform
import resource
import time

import mujoco
import numpy as np
from mujoco import batch as mj_batch

from auv_mj.physics import hydro, plants
from auv_mj.physics import model as mjmodel
from auv_mj.physics.dynamics import plant_only_stepper
from auv_mj.physics.vehicle import load_vehicle

__all__ = ["plant_benchmark", "run_benchmarks", "format_report"]

BATCH_SIZE = 64


def _best_of_3(fn, clock) -> float:
    """Best of three `clock()` differences around `fn()` [s]."""
    best = np.inf
    for _ in range(3):
        t0 = clock()
        fn()
        best = min(best, clock() - t0)
    return best


def _cpu_timed(fn) -> float:
    """Best-of-3 CPU time of this process running `fn()` [s] (single-threaded work only; less
    sensitive than wall time to other processes sharing the cores)."""
    return _best_of_3(fn, time.process_time)


def _timed(fn) -> float:
    """Best-of-3 wall time of `fn()` in seconds."""
    return _best_of_3(fn, time.perf_counter)


def _paired(fa, fb, clock, rounds: int = 5) -> tuple[float, float, float]:
    """`fa` and `fb` timed alternately by `clock`, `rounds` times: (the median of the per-round time
    ratios b / a, the best time of a, the best time of b) [s]. Each round's two timings are seconds
    apart, so a machine whose speed drifts (this VM's moves by 2x within a minute) moves both; a
    ratio of two best-of-3 taken at different moments does not cancel that."""
    ta, tb = [], []
    for _ in range(rounds):
        for fn, out in ((fa, ta), (fb, tb)):
            t0 = clock()
            fn()
            out.append(clock() - t0)
    return float(np.median(np.array(tb) / np.array(ta))), min(ta), min(tb)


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
    hydro.default_timers()   # MuJoCo's own profiling timers: what `install`'s null timer saves
    try:
        t_mj_timers = _timed(loop)
    finally:
        hydro.install()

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
        # mj_step with the callback, null timer (auv-mj's default) over MuJoCo's own timers
        "mujoco_timer_speedup": t_mj_timers / t_mj,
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


def _bare_rates(model, steps: int, nsim: int, batch_steps: int) -> tuple[float, float]:
    """Bare mj_step steps/s (Python loop) and bare Batch steps/s on `model`, callback uninstalled."""
    data = mujoco.MjData(model)
    b = mj_batch.Batch(model, nsim=nsim, nthread=0)
    hydro.uninstall()
    try:
        def loop():
            mujoco.mj_resetData(model, data)
            for _ in range(steps):
                mujoco.mj_step(model, data)
        single = steps / _timed(loop)

        def batch():
            b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
            b.step(nstep=batch_steps)
        batched = nsim * batch_steps / _timed(batch)
    finally:
        hydro.install()
    return single, batched


def closed_loop_benchmark(duration: float = 630.0, batch: int = 64, batch_duration: float = 100.0) -> dict:
    """The 630 s paper-ellipse mission with PD (single run) and a batch of seeds, vs bare stepping."""
    from auv_mj.loop.scenario import load_scenario
    from auv_mj.loop.simulation import simulate

    s = load_scenario("paper-ellipse", [f"duration={duration}"])
    simulate([load_scenario("paper-ellipse", ["duration=1"])])  # load compiled kernels first
    t0 = time.perf_counter()
    simulate([s], record=False)
    wall = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate([s], record=True)
    wall_logged = time.perf_counter() - t0
    steps = s.updates * s.substeps
    seeds = [load_scenario("paper-ellipse", [f"duration={batch_duration}", "disturbance.preset=paper",
                                             f"seed={k}"]) for k in range(batch)]
    t0 = time.perf_counter()
    simulate(seeds, record=False, nthread=0)
    wall_b = time.perf_counter() - t0
    steps_b = batch * seeds[0].updates * seeds[0].substeps
    model = mjmodel.build_model(s.vehicle_params())
    bare, bare_b = _bare_rates(model, 20_000, batch, 1_000)
    return {
        "mission": f"paper-ellipse, PD, {duration:g} s, dt {s.dt:g} s, control period {s.control_period:g} s",
        "single_wall_s": wall,
        "single_wall_with_log_s": wall_logged,
        "single_steps_per_s": steps / wall,
        "bare_mj_step_steps_per_s": bare,
        "ratio_single_to_bare_mj_step": steps / wall / bare,
        "batch_runs": batch,
        "batch_steps_per_s": steps_b / wall_b,
        "bare_batch_steps_per_s": bare_b,
        "ratio_batch_to_bare_batch": steps_b / wall_b / bare_b,
    }


def _fresh_python(code: str, *args: str, env: dict | None = None) -> str:
    """stdout of ``python -c code args`` in a fresh interpreter that imports the *installed* auv_mj
    whatever the working directory (safe path: the current directory is not put on sys.path, so a
    source checkout there, without its native callback built, does not shadow the package); `env`
    adds to the environment."""
    import subprocess
    import sys
    import tempfile

    env = dict(os.environ, PYTHONSAFEPATH="1", **(env or {}))
    res = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, check=False,
                         env=env, cwd=tempfile.gettempdir())
    if res.returncode != 0:
        tail = (res.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise RuntimeError(f"bench subprocess failed: {tail}")
    return res.stdout


#: `auv-mj compare` in a fresh process: `n` seeds of paper-ellipse x (PD, SMC) under `robust` for
#: `d` s on the analytic plant, seed 0 logged (``--record first``), in this process (``--executor
#: serial``) into a temporary folder; prints its wall time [s] and the process's peak resident memory [MB]
_COMPARE_CODE = """
import contextlib, io, resource, sys, tempfile, time
from auv_mj.cli import main
n, d = sys.argv[1], sys.argv[2]
with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(io.StringIO()):
    t0 = time.perf_counter()
    rc = main(['compare', 'paper-ellipse', '--controllers', 'pd,smc', '--plant', 'analytic', '--duration', d,
               '--seeds', n, '--record', 'first', '--executor', 'serial', '--set', 'disturbance.preset=robust',
               '--out', tmp + '/study'])
    wall = time.perf_counter() - t0
if rc != 0:
    sys.exit(f'auv-mj compare exited with {rc}')
print(wall, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
"""


def memory_benchmark(runs: int = 1000, durations: tuple[float, ...] = (30.0, 60.0),
                     seeds: tuple[int, ...] = (1_000, 10_000), seed_duration: float = 5.0) -> dict:
    """Peak resident memory, in fresh processes:

    - ``peak_rss_mb_<d>s``: a metrics-only batch of `runs` runs for two horizons (metrics-only
      memory must not depend on the horizon);
    - ``peak_rss_mb_by_seeds``: {seeds: MB} of ``auv-mj compare`` itself (`_COMPARE_CODE`: 2
      controllers x `seeds` seeds of `seed_duration` s, analytic, in-process, every run written
      into its folder, then the table, statistics, figures, combined recording, plant check and
      manifest), for 1,000 and 10,000 seeds; the study streams its runs (`auv_mj.experiments.compare`),
      so the ratio ``rss_ratio_most_to_fewest_seeds`` should be ~1; ``compare_s_by_seeds``: its wall
      time (~linear in the seeds).
    """
    code = ("import resource, sys; from auv_mj.loop.scenario import load_scenario; "
            "from auv_mj.loop.simulation import simulate;"
            "n, d = int(sys.argv[1]), float(sys.argv[2]);"
            "simulate([load_scenario('paper-ellipse', [f'duration={d}', f'seed={k}']) for k in range(n)],"
            " record=False, nthread=0);"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)")
    out: dict = {"runs": runs}
    for d in durations:
        out[f"peak_rss_mb_{d:g}s"] = float(_fresh_python(code, str(runs), str(d)).split()[-1])
    _fresh_python(_COMPARE_CODE, "2", "1")   # compiles the kernels on a cold cache: not in the measured ones
    study = {n: _fresh_python(_COMPARE_CODE, str(n), str(seed_duration)).split()[-2:] for n in seeds}
    out["peak_rss_mb_by_seeds"] = {str(n): float(v[1]) for n, v in study.items()}
    out["compare_s_by_seeds"] = {str(n): float(v[0]) for n, v in study.items()}
    mb = list(out["peak_rss_mb_by_seeds"].values())
    out["rss_ratio_most_to_fewest_seeds"] = mb[-1] / mb[0]
    return out


#: import and first closed-loop run in a fresh process (MuJoCo plant, `robust` with the navigation
#: filter, logged: the kernels a study and the HIL processes use); prints import [s], first run [s]
#: and, from Numba's cache debug output (NUMBA_DEBUG_CACHE=1), the kernels compiled and saved
_FIRST_RUN_CODE = """
import contextlib, io, sys, time
t0 = time.perf_counter()
debug = io.StringIO()
with contextlib.redirect_stdout(debug):
    from auv_mj.loop.scenario import load_scenario
    from auv_mj.loop.simulation import simulate
    t1 = time.perf_counter()
    simulate([load_scenario('paper-ellipse', ['duration=2', 'disturbance.preset=robust'])], plant='mujoco', record=True)
    t2 = time.perf_counter()
print(t1 - t0, t2 - t1, debug.getvalue().count('data saved'))
"""


def startup_benchmark(cold: bool = True) -> dict:
    """The Numba cache across processes: two fresh processes in turn import the loop and make a first
    run (`_FIRST_RUN_CODE`), sharing one cache folder -- with `cold`, a new empty one, so the first
    compiles every kernel and the second must load them all (``kernels_compiled`` 0); else the user's.

    ``first_process`` / ``second_process``: {import_s, first_run_s, kernels_compiled}; the compile
    time is the difference of the first runs (``compile_s``), apart from the run itself.
    """
    import tempfile

    with tempfile.TemporaryDirectory() as cache:
        env = {"NUMBA_DEBUG_CACHE": "1", **({"NUMBA_CACHE_DIR": cache} if cold else {})}
        procs = []
        for _ in range(2):
            imp, run, compiled = _fresh_python(_FIRST_RUN_CODE, env=env).split()[-3:]
            procs.append({"import_s": float(imp), "first_run_s": float(run), "kernels_compiled": int(compiled)})
    return {"cache": "empty (a new folder)" if cold else "the user's", "first_process": procs[0],
            "second_process": procs[1], "compile_s": procs[0]["first_run_s"] - procs[1]["first_run_s"]}


#: the HIL processes from their start until ready, measured from outside (`rounds` times each): the
#: controller (``auv-mj hil --role controller``) until it answers a first state with a command, the
#: plant (``--role plant``) until its first state arrives; prints per round: controller listening
#: (its ``listening on UDP`` line), controller ready, plant ready [s]
_HIL_CODE = """
import os, select, socket, subprocess, sys, tempfile, time
from auv_mj.experiments import hil_protocol as proto
WAIT = 600.0   # a cold cache compiles the kernels first

def udp():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(('127.0.0.1', 0))
    s.settimeout(WAIT)
    return s

def hil(*args):
    return [sys.executable, '-m', 'auv_mj.cli', 'hil', 'circle', '--host', '127.0.0.1', '--bind', '127.0.0.1',
            '--timeout', '60', *args]

def controller_ready():
    me = udp()
    t0 = time.perf_counter()
    child = subprocess.Popen(hil('--role', 'controller', '--plant-port', str(me.getsockname()[1]),
                                 '--controller-port', '0'), stdout=subprocess.PIPE, text=True)
    try:
        select.select([child.stdout], [], [], WAIT)
        line = child.stdout.readline()
        listening = time.perf_counter() - t0
        port, session = int(line.split()[-1]), proto.new_session()
        me.sendto(proto.encode(proto.STATE, session, 0, (0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0), proto.HANDSHAKE),
                  ('127.0.0.1', port))
        data, _ = me.recvfrom(512)
        ready = time.perf_counter() - t0
        if proto.decode(data, session).layout is not proto.COMMAND:
            sys.exit('the controller did not answer with a command')
        me.sendto(proto.encode(proto.STOP, session, 1), ('127.0.0.1', port))
        child.wait(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        me.close()
    return listening, ready

def plant_ready():
    me = udp()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        child = subprocess.Popen(hil('--role', 'plant', '--controller-port', str(me.getsockname()[1]),
                                     '--plant-port', '0', '--out', os.path.join(tmp, 'plant')),
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            data, _ = me.recvfrom(512)
            ready = time.perf_counter() - t0
            if proto.decode(data).layout is not proto.STATE:
                sys.exit('the plant did not send a state')
        finally:
            child.kill()
            child.wait()
            me.close()
    return ready

for _ in range(int(sys.argv[1])):
    print(*controller_ready(), plant_ready(), flush=True)
"""


def hil_benchmark(rounds: int = 2) -> dict:
    """Seconds from process start until the HIL controller and plant are ready (`_HIL_CODE`: the
    first packet exchanged; the best of `rounds` fresh processes each, so a warm Numba cache, which
    the first round makes if it was cold): ``controller_ready_s`` (and ``controller_listening_s``,
    its announcement), ``plant_ready_s``; the target is <= 5 s. Every round is listed as well."""
    rows = [[float(v) for v in line.split()] for line in _fresh_python(_HIL_CODE, str(rounds)).splitlines()
            if line.strip()]
    return {"controller_listening_s": min(r[0] for r in rows), "controller_ready_s": min(r[1] for r in rows),
            "plant_ready_s": min(r[2] for r in rows), "controller_ready_s_by_round": [r[1] for r in rows],
            "plant_ready_s_by_round": [r[2] for r in rows]}


def _tuning_iterations(problem, population: int, iterations: int) -> tuple[list[float], list[float]]:
    """Wall time and parent resident memory of `iterations` salp-swarm iterations of `problem`."""
    from auv_mj.batch.executors import parse_executor
    from auv_mj.tuning.optimizers import make_optimizer

    opt = make_optimizer("ssa", problem.bounds, population=population, iterations=max(iterations, 2), seed=0)
    walls, rss = [], []
    with parse_executor("local") as pool:  # one pool for all iterations, as `auv-mj tune` does
        for _ in range(iterations):
            t0 = time.perf_counter()
            opt.tell(problem.evaluate(opt.ask(), executor=pool))
            walls.append(time.perf_counter() - t0)
            rss.append(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
    return walls, rss


def tuning_benchmark(population: int = 30, iterations: int = 2, duration: float = 630.0) -> dict:
    """Iterations of `auv-mj tune paper-ellipse --controller sta-sosmc --population 30` at dt = 0.01 s,
    on the MuJoCo plant and on the analytic fast path (``--plant analytic``): wall per iteration
    and its projection to 50 iterations (``projected_50_iterations_s = {"mujoco": s, "analytic":
    s}``), closed-loop throughput vs bare batched stepping, the speed-up over evaluating the
    population one run at a time, and the resident memory after each iteration."""
    import numpy as np_

    from auv_mj.loop.scenario import load_scenario
    from auv_mj.loop.simulation import simulate
    from auv_mj.tuning.problem import TuningProblem

    walls, rss = {}, []
    for plant in ("mujoco", "analytic"):
        problem = TuningProblem(("paper-ellipse",), "sta-sosmc", plant=plant, overrides=(f"duration={duration}",))
        w, r = _tuning_iterations(problem, population, iterations)
        walls[plant] = float(np_.median(w))
        rss += r
    # MuJoCo at the physics step of the control period (RK4, dt 0.05 s): the 630 s closed loop differs
    # from dt 0.005 s by < 1e-7 m and its cost J by < 1e-6 relative (docs/architecture.md §4)
    coarse = TuningProblem(("paper-ellipse",), "sta-sosmc", plant="mujoco",
                           overrides=(f"duration={duration}", "dt=0.05"))
    w, _ = _tuning_iterations(coarse, population, iterations)
    s = load_scenario("paper-ellipse", [f"duration={duration}", "controller.name=sta-sosmc"])
    steps_iter = population * s.updates * s.substeps
    t0 = time.perf_counter()
    simulate([s], record=False, nthread=1)
    one = time.perf_counter() - t0
    model = mjmodel.build_model(s.vehicle_params())
    _, bare_b = _bare_rates(model, 1000, population, 1000)
    it = walls["mujoco"]
    return {
        "command": (f"auv-mj tune paper-ellipse --controller sta-sosmc --population {population} "
                    f"(dt 0.01 s, {duration:g} s missions)"),
        "wall_per_iteration_s": dict(walls),
        "projected_50_iterations_s": {plant: 50 * w for plant, w in walls.items()},
        "projected_50_iterations_mujoco_dt_0.05_s": 50 * float(np_.median(w)),
        "closed_loop_steps_per_s": {plant: steps_iter / w for plant, w in walls.items()},
        "bare_batch_steps_per_s": bare_b,
        "ratio_to_bare_batch": steps_iter / it / bare_b,
        "one_run_at_a_time_s_per_iteration": population * one,
        "speedup_over_one_at_a_time": population * one / it,
        "parent_peak_rss_mb_per_iteration": rss,
    }


def rl_benchmark(num_envs: int = 1000, steps: int = 200, single_steps: int = 1000) -> dict:
    """Steps per second of the compiled vector environment (N = `num_envs`) and of the single
    MuJoCo Gymnasium environment, random actions in [-1, 1].

    ``ratio_to_compiled_loop`` compares like with like: the vector env on one thread against the
    compiled closed loop on one thread, per CPU second, timed in turn (`_paired`). The env's
    default threads (all cores) give ``vector_env_steps_per_s``; ``thread_scaling`` is that wall
    rate over the one-thread env's (on this VM's two vCPUs 1.0-1.3: two threads run each other
    slower, so their CPU seconds per step are not one thread's)."""
    from auv_mj.envs.gymnasium_env import PathFollowingEnv
    from auv_mj.envs.vector import PathFollowingVectorEnv

    rng = np.random.default_rng(0)
    venv = PathFollowingVectorEnv(num_envs, path="paper-ellipse")
    venv.reset(seed=0)
    actions = rng.uniform(-1.0, 1.0, size=(16, num_envs, 2))
    venv.step(actions[0])          # compiled kernels loaded

    def vector_run():
        for k in range(steps):
            venv.step(actions[k % 16])
    t_vec = _timed(vector_run)
    # the compiled closed loop on the same plant and step, per CPU second of one thread, timed in
    # turn with the one-thread vector env's CPU seconds: `_paired`
    from auv_mj.loop.scenario import load_scenario
    from auv_mj.loop.simulation import simulate

    cfg = venv.task.config
    runs = [load_scenario("paper-ellipse", ["duration=20", f"dt={cfg.control_period / cfg.substeps}", f"seed={k}"])
            for k in range(16)]
    simulate(runs[:2], plant="analytic", record=False, nthread=1)
    loop_steps = 16 * runs[0].updates * runs[0].substeps
    vec_steps = num_envs * steps * cfg.substeps
    one = PathFollowingVectorEnv(num_envs, path="paper-ellipse", threads=1)
    one.reset(seed=0)
    one.step(actions[0])

    def one_thread_run():
        for k in range(steps):
            one.step(actions[k % 16])
    ratio_t, loop_cpu_t, vec_cpu_t = _paired(lambda: simulate(runs, plant="analytic", record=False, nthread=1),
                                             one_thread_run, time.process_time)
    loop_cpu = loop_steps / loop_cpu_t
    t_one = _timed(one_thread_run)
    one.close()
    venv.close()
    env = PathFollowingEnv(path="paper-ellipse")
    env.reset(seed=0)
    single_actions = rng.uniform(-1.0, 1.0, size=(single_steps, 2))

    def single_run():
        env.reset(seed=0)
        for a in single_actions:
            env.step(a)
    t_single = _timed(single_run)
    vec = num_envs * steps / t_vec
    single = single_steps / t_single
    return {
        "num_envs": num_envs,
        "control_period_s": cfg.control_period,
        "physics_substeps": cfg.substeps,
        "threads": venv.threads,
        "load_average_1min": os.getloadavg()[0],
        "vector_env_steps_per_s": vec,
        "vector_env_physics_steps_per_s": vec * cfg.substeps,
        "vector_env_one_thread_steps_per_cpu_s": num_envs * steps / vec_cpu_t,
        "thread_scaling": t_one / t_vec,
        "single_mujoco_env_steps_per_s": single,
        "speedup_vector_over_single": vec / single,
        "compiled_loop_physics_steps_per_cpu_s": loop_cpu,
        # physics steps per CPU second of the one-thread vector env over the one-thread compiled
        # closed loop's (median over rounds of the two timed in turn)
        "ratio_to_compiled_loop": vec_steps / loop_steps / ratio_t,
    }


def compiled_benchmark(duration: float = 630.0, batch: int = 64, batch_duration: float = 100.0,
                       runs_per_core: int = 16, core_duration: float = 100.0) -> dict:
    """The compiled closed loop (`auv_mj.loop.compiled`), PD on paper-ellipse, dt 0.01 s.

    - ``analytic_steps_per_s_per_core``: physics steps per second of the whole closed loop on the
      analytic plant, one thread, a batch of `runs_per_core` runs (metrics only);
    - ``mission_630s_ms``: one 630 s mission on the analytic plant, wall time of `simulate` [ms];
    - ``mujoco_closed_loop_ratio_to_bare_batch``: the closed loop on MuJoCo (a batch of `batch`
      runs, all cores) over bare ``mujoco.batch.Batch.step`` of the same model -- the same MjModel
      with its hydrodynamics callback, no controller -- on as many simulations and cores;
      ``..._ratio_to_rigid_batch`` is the same over Batch stepping with the callback switched off
      (rigid body + MuJoCo's fluid model only), the reference of the ``closed_loop`` section;
    - the Python-per-update reference loop (``engine="reference"``) on the same work, for scale.
    """
    from auv_mj.loop.scenario import load_scenario
    from auv_mj.loop.simulation import simulate

    warm = load_scenario("paper-ellipse", ["duration=1"])
    for plant in ("analytic", "mujoco"):
        simulate([warm, warm], plant=plant, record=False)   # load the compiled kernels first
    s = load_scenario("paper-ellipse", [f"duration={duration}"])
    mission = _timed(lambda: simulate([s], plant="analytic", record=False))
    mission_ref = _timed(lambda: simulate([s], plant="analytic", record=False, engine="reference"))
    core_runs = [load_scenario("paper-ellipse", [f"duration={core_duration}", f"seed={k}"])
                 for k in range(runs_per_core)]
    steps_core = runs_per_core * core_runs[0].updates * core_runs[0].substeps
    # the closed loop and the plant-only RK4 on the same vehicles and steps, timed alternately
    # (the plant-only RK4 on runs_per_core vehicles: the closed loop's work without guidance, law,
    # disturbances, metrics or Python)
    run_plant = plant_only_stepper(core_runs[0].vehicle_params(), runs_per_core, core_runs[0].dt,
                                   core_runs[0].updates * core_runs[0].substeps)
    run_plant()   # warm
    run_core = lambda: simulate(core_runs, plant="analytic", record=False, nthread=1)  # noqa: E731
    ratio, plant_t, core = _paired(run_plant, run_core, time.perf_counter)
    ratio_cpu, plant_cpu, core_cpu = _paired(run_plant, run_core, time.process_time)
    plant_only, plant_only_cpu = steps_core / plant_t, steps_core / plant_cpu
    mission_cpu = _cpu_timed(lambda: simulate([s], plant="analytic", record=False))
    mj_core_runs = core_runs[: max(2, runs_per_core // 4)]
    steps_mj_core = len(mj_core_runs) * core_runs[0].updates * core_runs[0].substeps
    mj_core_cpu = _cpu_timed(lambda: simulate(mj_core_runs, plant="mujoco", record=False, nthread=1))
    seeds = [load_scenario("paper-ellipse", [f"duration={batch_duration}", f"seed={k}"]) for k in range(batch)]
    steps_b = batch * seeds[0].updates * seeds[0].substeps
    mj = _timed(lambda: simulate(seeds, plant="mujoco", record=False, nthread=0))
    mj_ref = _timed(lambda: simulate(seeds, plant="mujoco", record=False, nthread=0, engine="reference"))
    model = mjmodel.build_model(s.vehicle_params())
    b = mj_batch.Batch(model, nsim=batch, nthread=0)

    def bare(nstep=1000):
        b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        b.step(nstep=nstep)

    hydro.install()
    bare_b = batch * 1000 / _timed(bare)
    _, rigid_b = _bare_rates(model, 1000, batch, 1000)
    return {
        "mission": f"paper-ellipse, PD, dt {s.dt:g} s, control period {s.control_period:g} s",
        "analytic_steps_per_s_per_core": steps_core / core,
        "plant_only_steps_per_s_per_core": plant_only,
        # median over rounds of the two timed alternately (`_paired`)
        "ratio_closed_loop_to_plant_only": 1.0 / ratio,
        "ratio_closed_loop_to_plant_only_cpu": 1.0 / ratio_cpu,
        "mission_630s_ms": 1e3 * mission * 630.0 / duration,
        "reference_mission_630s_ms": 1e3 * mission_ref * 630.0 / duration,
        "mujoco_batch_runs": batch,
        "mujoco_closed_loop_steps_per_s": steps_b / mj,
        "mujoco_bare_batch_steps_per_s": bare_b,
        "mujoco_closed_loop_ratio_to_bare_batch": steps_b / mj / bare_b,
        "mujoco_rigid_batch_steps_per_s": rigid_b,
        "mujoco_closed_loop_ratio_to_rigid_batch": steps_b / mj / rigid_b,
        "mujoco_reference_loop_ratio_to_bare_batch": steps_b / mj_ref / bare_b,
        # the same work timed by this process's CPU time (one thread): steps per CPU second
        "analytic_steps_per_cpu_s": steps_core / core_cpu,
        "plant_only_steps_per_cpu_s": plant_only_cpu,
        "mission_630s_cpu_ms": 1e3 * mission_cpu * 630.0 / duration,
        "mujoco_closed_loop_steps_per_cpu_s": steps_mj_core / mj_core_cpu,
        "mujoco_bare_mj_step_steps_per_cpu_s": _bare_cpu_rate(model, 20_000),
    }


def _bare_cpu_rate(model, steps: int) -> float:
    """``mujoco.mj_step`` of `model` (with its callback) per CPU second, in a Python loop."""
    data = mujoco.MjData(model)

    def loop():
        mujoco.mj_resetData(model, data)
        for _ in range(steps):
            mujoco.mj_step(model, data)

    hydro.install()
    return steps / _cpu_timed(loop)


def navigation_benchmark(duration: float = 630.0, runs: int = 16, updates: int = 20_000) -> dict:
    """The navigation filter's cost (docs/model.md §8):

    - ``filter_us_per_update``: one control update of the sensors + EKF (`nav_step` and
      `nav_command`, default sensors, the fix delayed), one run, best of 3 [us];
    - ``mission_ms_with_filter`` / ``mission_ms_without_filter``: `runs` robust 630 s missions on the
      analytic plant, one thread, metrics only, per mission [ms], with ``navigation.filter`` ekf
      and none, and their ratio ``ratio_with_to_without`` (same run, same machine).
    """
    from auv_mj.loop.scenario import load_scenario
    from auv_mj.loop.simulation import simulate
    from auv_mj.navigation.runtime import filter_cost_us

    out = {"filter_us_per_update": filter_cost_us(updates)}
    for f in ("ekf", "none"):
        scen = [load_scenario("paper-ellipse", ["disturbance.preset=robust", f"navigation.filter={f}",
                                                f"duration={duration}", f"seed={k}"]) for k in range(runs)]
        simulate(scen[:1], plant="analytic", record=False)   # load the kernels first
        key = "with" if f == "ekf" else "without"
        out[f"mission_ms_{key}_filter"] = 1e3 * _timed(lambda s=scen: simulate(s, plant="analytic", record=False,
                                                                                 nthread=1)) / runs
    out["ratio_with_to_without"] = out["mission_ms_with_filter"] / out["mission_ms_without_filter"]
    return out


SECTIONS = ("plant", "closed_loop", "compiled", "memory", "startup", "hil", "tuning", "rl", "navigation")


def run_benchmarks(quick: bool = False, sections: tuple[str, ...] = SECTIONS) -> dict:
    """The benchmark sections; `quick` shortens them (for smoke tests)."""
    scale = 0.1 if quick else 1.0
    report = {
        "machine": {"python": platform.python_version(), "mujoco": mujoco.__version__,
                    "cpus": __import__("os").cpu_count(), "platform": platform.platform()},
    }
    if "plant" in sections:
        report["plant"] = plant_benchmark(steps=int(20_000 * scale), batch_steps=int(2_000 * scale))
    if "closed_loop" in sections:
        report["closed_loop"] = closed_loop_benchmark(duration=630.0 * scale, batch=64 if not quick else 8,
                                                      batch_duration=100.0 * scale)
    if "compiled" in sections:
        report["compiled"] = compiled_benchmark(duration=630.0 * scale, batch=64 if not quick else 8,
                                                batch_duration=100.0 * scale, runs_per_core=16 if not quick else 2,
                                                core_duration=100.0 * scale)
    if "memory" in sections:
        report["memory"] = memory_benchmark(runs=1000 if not quick else 50, durations=(30.0 * scale, 60.0 * scale),
                                            seeds=(1_000, 10_000) if not quick else (100, 1_000),
                                            seed_duration=5.0 if not quick else 1.0)
    if "startup" in sections:
        report["startup"] = startup_benchmark(cold=not quick)
    if "hil" in sections:
        report["hil"] = hil_benchmark(rounds=2)
    if "tuning" in sections:
        report["tuning"] = tuning_benchmark(population=30 if not quick else 4, iterations=2,
                                            duration=630.0 * scale)
    if "rl" in sections:
        report["rl"] = rl_benchmark(steps=200 if not quick else 20, single_steps=1000 if not quick else 100)
    if "navigation" in sections:
        report["navigation"] = navigation_benchmark(duration=630.0 * scale, runs=16 if not quick else 2,
                                                    updates=20_000 if not quick else 2_000)
    report["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # pyright: ignore[reportArgumentType]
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
            elif isinstance(value, list):
                text = ", ".join(f"{v:.4g}" for v in value)
            elif isinstance(value, dict):
                text = ", ".join(f"{k} {v:,.0f}" if "per_s" in key else f"{k} {v:.4g}" for k, v in value.items())
            else:
                text = str(value)
            lines.append(f"  {key:<44s} {text}")
    lines.append(f"\npeak resident memory: {report['peak_rss_mb']:.0f} MB")
    return "\n".join(lines)
