"""Tests of auv_mj.batch.executors: specs, one pool per command, workers that die with their parent,
retries and errors, Dask."""

from __future__ import annotations

import contextlib
import importlib.util
import os
import subprocess
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest
from procs import alive

from auv_mj.batch import executors as exmod
from auv_mj.batch.executors import (
    EvaluationError,
    Pool,
    WorkerError,
    available_cores,
    map_ordered,
    parse_executor,
)
from auv_mj.errors import ConfigError
from auv_mj.tuning import minimize
from auv_mj.tuning.benchmarks import ackley, rastrigin

HAVE_DASK = importlib.util.find_spec("distributed") is not None


# Module-level helpers: picklable by reference for process pools (fork) and Dask
# (the spawned workers inherit sys.path, which pytest extends with tests/).
def double(x):
    return 2 * x


def slow_double(x):
    time.sleep(0.002 * (x % 5))
    return 2 * x


def fail_on_three(x):
    if x == 3:
        raise KeyError(f"no value for {x}")
    return x


def exit_once(arg):
    """Kill the worker process the first time item 3 runs (a marker file remembers)."""
    x, marker = arg
    if x == 3 and not os.path.exists(marker):
        with open(marker, "w"):
            pass
        os._exit(13)
    return 2 * x


def thread_name(_):
    return threading.current_thread().name


# ----------------------------------------------------------------------------- parse_executor
@pytest.mark.parametrize("spec, kind, workers, address", [
    ("local", "local", available_cores(), None),
    ("local:3", "local", 3, None),
    (" serial ", "serial", None, None),
    ("dask-local", "dask-local", available_cores(), None),
    ("dask-local:2", "dask-local", 2, None),
    ("dask://scheduler.example.org:8786", "dask", None, "tcp://scheduler.example.org:8786"),
    ("dask://10.0.0.5:1", "dask", None, "tcp://10.0.0.5:1"),
    ("dask://[::1]:8786", "dask", None, "tcp://[::1]:8786"),
])
def test_parse_executor_valid(spec, kind, workers, address):
    if kind.startswith("dask") and not HAVE_DASK:
        pytest.skip("distributed not installed")
    pool = parse_executor(spec)
    assert (pool.kind, pool.workers, pool.address) == (kind, workers, address)
    assert not pool.entered and pool.worker_pids == ()  # nothing started yet


@pytest.mark.parametrize("spec", [
    "", "threads", "LOCAL", "local:", "local:0", "local:x", "local:-1", "serial:2", "dask",
    "dask-local:0", "dask://", "dask://host", "dask://:8786", "dask://host:0", "dask://host:70000",
    "tcp://host:8786", "dask://host:80/path", 4, None,
])
def test_parse_executor_invalid(spec):
    with pytest.raises(ConfigError) as err:
        parse_executor(spec)
    msg = str(err.value)
    assert msg.startswith("executor: ") and "\n" not in msg
    if spec not in ("local:0", "dask-local:0", "dask://host:0", "dask://host:70000", "serial:2"):
        assert '"local", "local:N", "serial", "dask-local", "dask-local:N", "dask://HOST:PORT"' in msg


@pytest.mark.parametrize("spec", ["dask-local", "dask://localhost:8786"])
def test_missing_dask_says_how_to_install(spec, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(exmod.importlib.util, "find_spec",
                        lambda name, *a: None if name == "distributed" else real(name, *a))
    with pytest.raises(ConfigError, match=r'pip install "auv-mj\[dask\]"'):
        parse_executor(spec)


def test_serial_pool_runs_in_this_thread():
    with parse_executor("serial") as pool:
        assert isinstance(pool, Pool) and pool.kind == "serial" and pool.worker_pids == ()
        assert map_ordered(thread_name, [0, 1], pool) == [threading.current_thread().name] * 2
    with pytest.raises(RuntimeError, match="not running"):
        map_ordered(double, [1], pool)


def test_local_pool_keeps_its_workers_across_calls():
    """One pool per command: every call is served by the workers started on entry."""
    pool = parse_executor("local:2")
    with pool:
        pids = set(pool.worker_pids)
        assert len(pids) == 2 and os.getpid() not in pids
        seen = set()
        for _ in range(3):
            assert map_ordered(double, range(10), pool) == [2 * i for i in range(10)]
            seen |= set(map_ordered(worker_pid, range(8), pool))
        assert seen <= pids and set(pool.worker_pids) == pids and pool.restarts == 0
    assert not pool.entered
    with pytest.raises(RuntimeError, match="not running"):
        map_ordered(double, [1], pool)
    for pid in pids:  # shut down on exit
        _wait_dead(pid, 5.0)


def worker_pid(_):
    return os.getpid()


def _wait_dead(pid: int, timeout: float) -> float:
    t0 = time.monotonic()
    while alive(pid):
        if time.monotonic() - t0 > timeout:
            os.kill(pid, 9)
            pytest.fail(f"process {pid} still alive {timeout} s after its parent died")
        time.sleep(0.05)
    return time.monotonic() - t0


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_local_workers_die_with_a_killed_parent():
    """kill -9 of the process that owns a pool whose workers are busy: no worker survives."""
    code = ("import sys, time\n"
            "from auv_mj.batch.executors import parse_executor\n"
            "pool = parse_executor('local:2').__enter__()\n"
            "futures = [pool._procs.submit(time.sleep, 60) for _ in range(2)]\n"
            "print(*pool.worker_pids, flush=True)\n"
            "time.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        pids = [int(p) for p in parent.stdout.readline().split()]
        assert len(pids) == 2 and all(alive(p) for p in pids)
    finally:
        parent.kill()  # SIGKILL: no cleanup code runs in the parent
        parent.wait()
    assert max(_wait_dead(p, 5.0) for p in pids) < 5.0


# ----------------------------------------------------------------------------- map_ordered
def test_map_ordered_keeps_input_order():
    items = list(range(40))
    assert map_ordered(slow_double, items) == [2 * i for i in items]
    with ThreadPoolExecutor(4) as threads:
        assert map_ordered(slow_double, items, threads) == [2 * i for i in items]
    assert map_ordered(double, []) == []
    assert map_ordered(double, iter([1, 2]), desc="progress bar (off when not a TTY)") == [2, 4]
    with pytest.raises(ConfigError, match="retries must be an integer >= 0"):
        map_ordered(double, [1], retries=-1)


@pytest.mark.parametrize("which", ["none", "serial", "threads", "processes"])
def test_function_errors_are_evaluation_errors_with_index(which):
    with contextlib.ExitStack() as stack:
        ex = {
            "none": lambda: None,
            "serial": lambda: stack.enter_context(parse_executor("serial")),
            "threads": lambda: stack.enter_context(ThreadPoolExecutor(2)),
            "processes": lambda: stack.enter_context(parse_executor("local:2")),
        }[which]()
        with pytest.raises(EvaluationError) as err:
            map_ordered(fail_on_three, range(6), ex, retries=2)
    e = err.value
    assert e.index == 3 and isinstance(e.original, KeyError) and e.__cause__ is e.original
    assert "item 3" in str(e) and "KeyError" in str(e) and "no value for 3" in str(e)
    assert "fail_on_three" in e.remote_traceback


def test_serial_map_stops_at_first_error():
    calls = []

    def fn(x):
        calls.append(x)
        return fail_on_three(x)

    with pytest.raises(EvaluationError):
        map_ordered(fn, range(10))
    assert calls == [0, 1, 2, 3]


def test_minimize_reports_evaluation_error():
    def cost(x):
        if x[0] > 0.5:
            raise ValueError("simulation diverged")
        return float(x @ x)

    with pytest.raises(EvaluationError, match="simulation diverged") as err:
        minimize(cost, [(0, 1)] * 2, "random", 20, 3, seed=0)
    assert 0 <= err.value.index < 20


def test_dead_worker_is_retried_on_a_rebuilt_pool(tmp_path):
    marker = str(tmp_path / "died")
    items = [(i, marker) for i in range(8)]
    with parse_executor("local:2") as pool:
        first = set(pool.worker_pids)
        assert map_ordered(exit_once, items, pool, retries=2) == [2 * i for i in range(8)]
        assert os.path.exists(marker)  # it really died once
        assert pool.restarts == 1 and not set(pool.worker_pids) & first  # rebuilt exactly once
        assert map_ordered(double, range(4), pool) == [0, 2, 4, 6]  # still usable


def test_dead_worker_with_no_retries_is_a_clear_error(tmp_path):
    marker = str(tmp_path / "died")
    with parse_executor("local:2") as pool:
        with pytest.raises(WorkerError, match="retries=0") as err:
            map_ordered(exit_once, [(i, marker) for i in range(8)], pool, retries=0)
    assert "BrokenProcessPool" in str(err.value) and err.value.attempts == 1
    assert "\n" not in str(err.value)


def test_broken_plain_pool_cannot_be_rebuilt(tmp_path):
    marker = str(tmp_path / "died")
    with ProcessPoolExecutor(2) as pool:
        with pytest.raises(WorkerError, match="cannot be rebuilt"):
            map_ordered(exit_once, [(i, marker) for i in range(8)], pool, retries=2)


def test_unpicklable_function_is_not_retried():
    with parse_executor("local:2") as pool:
        with pytest.raises(WorkerError, match="could not be run") as err:
            map_ordered(lambda x: x, [1, 2], pool, retries=5)
    assert err.value.attempts == 1


# ----------------------------------------------------------------------------- Dask
@pytest.mark.skipif(not HAVE_DASK, reason="distributed not installed")
def test_dask_local_cluster_matches_serial(tmp_path):
    """One LocalCluster (2 workers) for all Dask checks: about 5 s, mostly start and stop."""
    args = dict(bounds=[(-5.12, 5.12)] * 3, method="ssa", population=8, iterations=6, seed=4)
    serial = minimize(rastrigin, **args)
    pool = parse_executor("dask-local:2")
    with pool:
        assert len(pool.client.scheduler_info()["workers"]) == 2
        res = minimize(rastrigin, executor=pool, **args)
        assert res.x.tobytes() == serial.x.tobytes() and res.fun == serial.fun
        assert res.history == serial.history
        # identical items are not deduplicated into one task (pure=False) and keep order
        assert map_ordered(double, [5, 5, 5, 1], pool) == [10, 10, 10, 2]
        with pytest.raises(EvaluationError) as err:
            map_ordered(fail_on_three, range(6), pool)
        assert err.value.index == 3 and isinstance(err.value.original, KeyError)
        assert "fail_on_three" in err.value.remote_traceback
        # a dying worker: the nanny restarts it and the scheduler reruns the task (Dask's retries)
        marker = str(tmp_path / "died")
        assert map_ordered(exit_once, [(i, marker) for i in range(6)], pool) == [0, 2, 4, 6, 8, 10]
        assert os.path.exists(marker)
        # "dask://HOST:PORT" reaches the same scheduler and leaves it running
        host_port = pool.scheduler_address.removeprefix("tcp://")
        with parse_executor(f"dask://{host_port}") as remote:
            assert remote.workers >= 1  # the scheduler's workers (one may still be restarting)
            again = minimize(ackley, executor=remote, **{**args, "bounds": [(-5, 5)] * 3})
        assert again.fun == minimize(ackley, **{**args, "bounds": [(-5, 5)] * 3}).fun
        assert pool.client.status == "running"
    assert pool.client is None and not pool.entered


@pytest.mark.skipif(not HAVE_DASK, reason="distributed not installed")
def test_dask_unreachable_scheduler_is_config_error():
    import socket

    with socket.socket() as s:  # a free port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(ConfigError, match="cannot connect to the Dask scheduler"):
        with parse_executor(f"dask://127.0.0.1:{port}", connect_timeout=1.0):
            pass


def test_vectorized_population_matches_map_ordered():
    x = np.random.default_rng(0).uniform(-5, 5, (16, 4))
    assert np.array_equal(np.array(map_ordered(rastrigin, list(x))), rastrigin(x))
