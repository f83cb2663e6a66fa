"""Where independent evaluations run: in-process, a local process pool, or Dask.

``with parse_executor(spec) as pool:`` starts the workers once; `map_ordered` then evaluates
through them as often as needed (every tuning iteration, every batch of a study) and returns the
results in input order. The workers are shut down when the ``with`` block ends: one pool per
command, never one per call.

Specs
-----
``"serial"``
    In the calling thread (no pickling).
``"local"`` / ``"local:N"``
    A `concurrent.futures.ProcessPoolExecutor` with N workers (default: the usable cores), all
    started on entry. Workers exit when the process that started them dies, even by ``kill -9``:
    on Linux through ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, elsewhere (and as a fallback) through a
    watchdog thread that polls ``os.getppid()``. A worker death breaks a process pool for good; the
    pool is then rebuilt and the lost items resubmitted, at most `retries` times.
``"dask-local"`` / ``"dask-local:N"``
    A ``distributed.LocalCluster`` with N single-threaded worker processes on 127.0.0.1, no
    dashboard. Dask's own machinery does the retrying: its nannies restart dead workers, the
    scheduler reruns their tasks (``distributed.scheduler.allowed-failures``), and `retries` is
    passed to ``client.submit`` (so Dask also reruns a task whose function raised, `retries` times,
    before the error is reported). Dask workers exit with their parent by themselves. Workers are
    spawned, so a script using it needs an ``if __name__ == "__main__":`` guard.
``"dask://HOST:PORT"``
    A client of an existing scheduler (left running on exit).

Errors: `EvaluationError` when the evaluated function raised (its index, the exception and the
traceback text from where it ran); `WorkerError` when the infrastructure failed beyond the retries.
Dask is optional: ``pip install "auv-mj[dask]"``.
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib.util
import os
import pickle
import re
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable
from concurrent.futures import BrokenExecutor, Executor, ProcessPoolExecutor, as_completed
from typing import Any

from ..config import check_int
from ..errors import ConfigError

__all__ = ["EvaluationError", "WorkerError", "Pool", "available_cores", "map_ordered", "parse_executor", "running"]

EXECUTOR_FORMS = '"local", "local:N", "serial", "dask-local", "dask-local:N", "dask://HOST:PORT"'
DASK_INSTALL_HINT = 'pip install "auv-mj[dask]"'
DASK_CONNECT_TIMEOUT_S = 10.0   # seconds to wait for an existing scheduler
DEFAULT_RETRIES = 2             # resubmissions of work lost to the infrastructure
WATCH_PERIOD_S = 0.5            # how often a local worker's watchdog checks its parent
_PR_SET_PDEATHSIG = 1           # <linux/prctl.h>
_SPEC_RE = re.compile(r"^(?P<kind>local|serial|dask-local)(?::(?P<n>\d+))?$")
_DASK_RE = re.compile(r"^dask://(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.\-]+):(?P<port>\d{1,5})$")


class EvaluationError(RuntimeError):
    """The evaluated function raised for item `index` (`original`, also the ``__cause__``)."""

    def __init__(self, index: int, original: BaseException, remote_traceback: str = ""):
        self.index, self.original, self.remote_traceback = index, original, remote_traceback
        super().__init__(f"evaluation of item {index} failed: {_one_line(original)}")


class WorkerError(RuntimeError):
    """Item `index` could not be evaluated because the infrastructure failed `attempts` times."""

    def __init__(self, index: int, attempts: int, message: str):
        self.index, self.attempts = index, attempts
        super().__init__(message)


def available_cores() -> int:
    """Number of CPU cores this process may use (affinity-aware)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _exit_with_parent() -> None:
    """Initializer of the local workers: make the worker die with the process that started it."""
    parent = os.getppid()
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL))
    if parent == 1:  # the parent died before prctl took effect
        os._exit(1)

    def watch():
        while os.getppid() == parent:
            time.sleep(WATCH_PERIOD_S)
        os._exit(1)

    threading.Thread(target=watch, name="auv-mj-parent-watch", daemon=True).start()


class Pool:
    """An execution engine (see the module docstring); its workers live while it is entered.

    Attributes
    ----------
    spec : str
    kind : {"serial", "local", "dask-local", "dask"}
    workers : int or None
        Worker processes (None for "serial"; for "dask", the scheduler's workers once entered).
    address : str or None
        ``tcp://HOST:PORT`` for "dask".
    client : distributed.Client or None
        While entered, for the Dask kinds.
    worker_pids : tuple of int
        The local pool's worker processes (empty for the other kinds).
    restarts : int
        How many times the local pool was rebuilt after a worker died.
    """

    def __init__(self, spec: str, kind: str, workers: int | None, address: str | None = None,
                 connect_timeout: float = DASK_CONNECT_TIMEOUT_S):
        self.spec, self.kind, self.workers, self.address = spec, kind, workers, address
        self.connect_timeout = connect_timeout
        self.client = None
        self.worker_pids: tuple[int, ...] = ()
        self.restarts = 0
        self.entered = False
        self._procs: ProcessPoolExecutor | None = None
        self._stack = contextlib.ExitStack()

    def __repr__(self):
        return f"Pool({self.spec!r})"

    def __enter__(self) -> Pool:
        if self.entered:
            raise RuntimeError(f"executor {self.spec!r} is already running")
        self._stack = contextlib.ExitStack()
        self._stack.callback(setattr, self, "client", None)
        try:
            if self.kind == "local":
                self._start_processes()
                self._stack.callback(lambda: self._procs.shutdown(wait=self._clean_exit, cancel_futures=True))  # pyright: ignore[reportOptionalMemberAccess]
            elif self.kind != "serial":
                self._start_dask()
        except BaseException:
            self._stack.close()
            raise
        self.entered = True
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.entered, self._clean_exit = False, exc_type is None
        self._stack.close()  # shut the workers down (LIFO: pool, client, cluster)

    def _start_processes(self) -> None:
        """A process pool whose workers are all started now, from this thread."""
        self._procs = ProcessPoolExecutor(max_workers=self.workers, initializer=_exit_with_parent)
        for f in [self._procs.submit(time.sleep, 0.05) for _ in range(self.workers)]:  # pyright: ignore[reportArgumentType]
            f.result()
        self.worker_pids = tuple(self._procs._processes)

    def _start_dask(self) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ConfigError(f"{self.spec!r} needs Dask: {DASK_INSTALL_HINT} ({exc})", key="executor") from None
        if self.kind == "dask-local":
            try:
                cluster = self._stack.enter_context(LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, host="127.0.0.1", processes=True,
                    dashboard_address=None))  # pyright: ignore[reportArgumentType]
            except RuntimeError as exc:  # typically "Nanny failed to start."
                raise RuntimeError(f"could not start a Dask LocalCluster ({exc}); its workers are spawned and "
                                   "re-import the main module, so a script needs an `if __name__ == "
                                   "\"__main__\":` guard") from exc
            self.client = self._stack.enter_context(Client(cluster))
            return
        try:
            self.client = self._stack.enter_context(Client(self.address, timeout=self.connect_timeout))
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"cannot connect to the Dask scheduler at {self.address} within "
                              f"{self.connect_timeout:g} s ({type(exc).__name__}: {exc})", key="executor") from None
        self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))

    @property
    def scheduler_address(self) -> str | None:
        """The Dask scheduler's address while entered (Dask kinds), else None."""
        return None if self.client is None else self.client.scheduler.address  # pyright: ignore[reportOptionalMemberAccess]

    def map(self, fn: Callable, items: list, retries: int, bar: _Progress | None = None) -> list:
        """``[fn(item) for item in items]`` on this engine (see `map_ordered`)."""
        bar = bar or _Progress(None, None)
        if not self.entered:
            raise RuntimeError(f"executor {self.spec!r} is not running: use `with parse_executor(...) as pool`")
        if self.kind == "serial":
            return _map_serial(fn, items, bar)
        if self.kind == "local":
            return self._map_processes(fn, items, retries, bar)
        return self._map_dask(fn, items, retries, bar)

    def _map_processes(self, fn, items, retries, bar) -> list:
        try:
            pickle.dumps(fn)
        except Exception as exc:
            raise WorkerError(0, 1, f"the function could not be run in a worker process ({_one_line(exc)})") from exc
        results: list = [_MISSING] * len(items)
        for _attempt in range(retries + 1):
            todo = [i for i, r in enumerate(results) if r is _MISSING]
            try:
                _collect({self._procs.submit(fn, items[i]): i for i in todo}, results, bar)  # pyright: ignore[reportOptionalMemberAccess]
                return results
            except BrokenExecutor as exc:  # a worker died: rebuild the pool, resubmit what was lost
                lost = exc
                self._procs.shutdown(wait=False, cancel_futures=True)  # pyright: ignore[reportOptionalMemberAccess]
                self._start_processes()
                self.restarts += 1
        todo = [i for i, r in enumerate(results) if r is _MISSING]
        raise WorkerError(todo[0], retries + 1, f"item {todo[0]}: a worker died {retries + 1} time(s), giving up "
                          f"with retries={retries} (last: {_one_line(lost)})") from lost  # pyright: ignore[reportGeneralTypeIssues]

    def _map_dask(self, fn, items, retries, bar) -> list:
        from distributed import as_completed as dask_completed

        futures = [self.client.submit(fn, item, pure=False, retries=retries) for item in items]  # pyright: ignore[reportOptionalMemberAccess]
        index = {f.key: i for i, f in enumerate(futures)}
        results: list = [None] * len(items)
        for f in dask_completed(futures):
            i = index[f.key]
            try:
                results[i] = f.result()
            except Exception as exc:
                self.client.cancel(futures)  # pyright: ignore[reportOptionalMemberAccess]
                if _is_infrastructure(exc):
                    raise WorkerError(i, retries + 1, f"item {i}: the Dask workers failed ({_one_line(exc)})") from exc
                raise EvaluationError(i, exc, traceback.format_exc()) from exc
            bar.done(i, results[i])
        return results


_MISSING = object()


def _map_serial(fn, items, bar) -> list:
    out = []
    for i, item in enumerate(items):
        try:
            out.append(fn(item))
        except Exception as exc:
            raise EvaluationError(i, exc, traceback.format_exc()) from exc
        bar.done(i, out[-1])
    return out


def _collect(futures: dict, results: list, bar) -> None:
    """Store the results of `futures` ({future: index}); a function error is an EvaluationError,
    an infrastructure error (BrokenExecutor, ...) propagates as it is."""
    try:
        for f in as_completed(futures):
            exc = f.exception()
            if exc is not None:
                if isinstance(exc, BrokenExecutor) or _is_infrastructure(exc):
                    raise exc
                cause = exc.__cause__
                tb = getattr(cause, "tb", None) or "".join(traceback.format_exception(exc))
                raise EvaluationError(futures[f], exc, tb) from exc
            results[futures[f]] = f.result()
            bar.done(futures[f], results[futures[f]])
    finally:
        for f in futures:
            f.cancel()


def _is_infrastructure(exc: BaseException) -> bool:
    names = {c.__name__ for c in type(exc).__mro__}
    return bool(names & {"BrokenExecutor", "KilledWorker", "CommClosedError", "StreamClosedError"})


def _one_line(exc: BaseException) -> str:
    return " ".join(f"{type(exc).__name__}: {exc}".split())


class _Progress:
    """What happens as each item finishes: the progress bar advances and ``on_result(i, result)``
    is called (in the calling thread, in completion order)."""

    def __init__(self, bar, on_result: Callable[[int, Any], None] | None):
        self.bar, self.on_result = bar, on_result

    def done(self, i: int, result) -> None:
        if self.on_result is not None:
            self.on_result(i, result)
        if self.bar is not None:
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def map_ordered(fn: Callable[[Any], Any], items: Iterable, executor: Pool | Executor | None = None,
                retries: int = DEFAULT_RETRIES, desc: str | None = None, progress: bool | None = None,
                on_result: Callable[[int, Any], None] | None = None) -> list:
    """Evaluate ``fn(item)`` for every item; the results in input order.

    Parameters
    ----------
    fn : callable
        One positional argument; picklable for process and Dask engines.
    items : iterable
    executor : Pool, concurrent.futures.Executor or None
        An entered `Pool`, any Executor (a broken one is not rebuilt), or None for this thread.
    retries : int
        Resubmissions of work lost to the infrastructure (see the module docstring).
    desc : str, optional
        Label of a tqdm progress bar, shown when `progress` (default: when `desc` is given) and
        stderr is a terminal.
    on_result : callable, optional
        Called as ``on_result(i, result)`` in the calling thread as each item finishes (completion
        order), e.g. to write results while the rest are still running.

    Raises
    ------
    EvaluationError
        `fn` raised for an item (the first one noticed; the remaining work is cancelled).
    WorkerError
        The infrastructure failed beyond `retries`, or `fn` cannot be sent to the workers.
    """
    retries = check_int(retries, "retries", 0)
    items = list(items)
    if not items:
        return []
    bar = _Progress(_progress_bar(len(items), desc, desc is not None if progress is None else progress), on_result)
    try:
        if executor is None:
            return _map_serial(fn, items, bar)
        if isinstance(executor, Pool):
            return executor.map(fn, items, retries, bar)
        results: list = [None] * len(items)
        try:
            _collect({executor.submit(fn, item): i for i, item in enumerate(items)}, results, bar)
        except BrokenExecutor as exc:
            raise WorkerError(0, 1, f"the executor is broken ({_one_line(exc)}) and cannot be rebuilt; "
                              "use parse_executor('local') to retry lost work") from exc
        return results
    finally:
        bar.close()


def parse_executor(spec: str = "local", *, connect_timeout: float = DASK_CONNECT_TIMEOUT_S) -> Pool:
    """The `Pool` of an executor spec; nothing starts until it is entered.

    Raises
    ------
    ConfigError
        Unknown form, ``N < 1``, port outside 1..65535, Dask not installed (with the install
        command), or (on entry) an unreachable scheduler.

    Examples
    --------
    >>> with parse_executor("serial") as pool:
    ...     map_ordered(abs, [-1, 2], pool)
    [1, 2]
    """
    if not isinstance(spec, str):
        raise ConfigError(f"must be a string, one of {EXECUTOR_FORMS} (got {spec!r})", key="executor")
    text = spec.strip()
    m = _SPEC_RE.match(text)
    if m:
        kind, n = m["kind"], m["n"]
        if kind == "serial" and n is not None:
            raise ConfigError(f"'serial' takes no worker count (got {spec!r}); allowed: {EXECUTOR_FORMS}",
                              key="executor")
        workers = None if kind == "serial" else (available_cores() if n is None else int(n))
        if workers is not None and workers < 1:
            raise ConfigError(f"worker count N must be >= 1 (got {spec!r})", key="executor")
        if kind == "dask-local":
            _require_dask(spec)
        return Pool(text, kind, workers, None, connect_timeout)
    m = _DASK_RE.match(text)
    if m:
        port = int(m["port"])
        if not 1 <= port <= 65535:
            raise ConfigError(f"port must be in 1..65535 (got {spec!r})", key="executor")
        _require_dask(spec)
        return Pool(text, "dask", None, f"tcp://{m['host']}:{port}", connect_timeout)
    raise ConfigError(f"unknown executor {spec!r}; allowed: {EXECUTOR_FORMS}", key="executor")


@contextlib.contextmanager
def running(executor: str | Pool):
    """An entered Pool: `executor` itself if it is one already running, else a new one for the block."""
    if isinstance(executor, Pool) and executor.entered:
        yield executor
    else:
        with (executor if isinstance(executor, Pool) else parse_executor(executor)) as pool:
            yield pool


def _require_dask(spec: str) -> None:
    if importlib.util.find_spec("distributed") is None:
        raise ConfigError(f"{spec!r} needs Dask, which is not installed: {DASK_INSTALL_HINT}", key="executor")


def _progress_bar(total: int, desc: str | None, show: bool):
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, disable=None, leave=False)
