"""Execution engines for independent evaluations: process pool, in-process, Dask.

:func:`parse_executor` turns a spec string into a context manager yielding a
:class:`concurrent.futures.Executor`; :func:`map_ordered` evaluates items
through any Executor, in input order, resubmitting work whose *worker* died and
reporting exceptions raised by the *function* as :class:`EvaluationError`.

Specs
-----
``"local"`` / ``"local:N"``
    A :class:`~concurrent.futures.ProcessPoolExecutor` with the usable cores
    (or ``N`` workers), wrapped in a :class:`RestartableExecutor` so that
    :func:`map_ordered` can replace a pool broken by a dying worker. It uses the
    platform's default start method (fork on Linux before Python 3.14).
``"serial"``
    :class:`SerialExecutor`: runs each submission immediately in the calling
    thread (no pool, no pickling).
``"dask-local"`` / ``"dask-local:N"``
    A ``distributed.LocalCluster`` with one single-threaded worker process per
    core (or ``N``), on 127.0.0.1, without dashboard, and
    ``client.get_executor(pure=False)``. Workers are *spawned*, so a script using
    it needs an ``if __name__ == "__main__":`` guard; functions are sent with
    cloudpickle (closures work; module-level functions are sent by reference, and
    the workers inherit the parent's ``sys.path``).
``"dask://HOST:PORT"``
    A client of an existing scheduler at ``tcp://HOST:PORT`` (left running on exit).

Dask is optional: ``pip install "auv-mj[dask]"``.
"""

from __future__ import annotations

import functools
import importlib.util
import os
import pickle
import re
import threading
import traceback
from collections import deque
from queue import Empty, SimpleQueue
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from concurrent.futures import BrokenExecutor, CancelledError
from typing import Any, Callable, Iterable

from ..errors import ConfigError
from ._core import check_int

__all__ = [
    "EvaluationError",
    "ExecutorContext",
    "RestartableExecutor",
    "SerialExecutor",
    "WorkerError",
    "available_cores",
    "map_ordered",
    "parse_executor",
]

#: The spec forms accepted by :func:`parse_executor`, for error messages.
EXECUTOR_FORMS = '"local", "local:N", "serial", "dask-local", "dask-local:N", "dask://HOST:PORT"'
#: How to get the optional Dask dependency.
DASK_INSTALL_HINT = 'pip install "auv-mj[dask]"'
#: Seconds to wait for an existing Dask scheduler to answer.
DASK_CONNECT_TIMEOUT_S = 10.0
#: Retries of a task whose worker died, by default.
DEFAULT_RETRIES = 2
#: Exception class names (anywhere in the MRO) that mean "the infrastructure failed",
#: besides BrokenExecutor and OSError; matched by name so Dask needs not be imported.
_TRANSIENT_NAMES = frozenset({"KilledWorker", "CommClosedError", "StreamClosedError"})

_SPEC_RE = re.compile(r"^(?P<kind>local|serial|dask-local)(?::(?P<n>\d+))?$")
_DASK_RE = re.compile(r"^dask://(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.\-]+):(?P<port>\d{1,5})$")


# --------------------------------------------------------------------------- errors
class EvaluationError(RuntimeError):
    """The evaluated function itself raised for one item (never retried).

    Attributes
    ----------
    index : int
        Position of the item in the input.
    original : BaseException
        The exception raised by the function (also ``__cause__``; for a process or
        Dask worker it is an unpickled copy whose ``__cause__`` carries the remote
        traceback).
    remote_traceback : str
        The traceback text formatted where the function ran.
    """

    def __init__(self, index: int, original: BaseException, remote_traceback: str = ""):
        self.index = index
        self.original = original
        self.remote_traceback = remote_traceback
        super().__init__(f"evaluation of item {index} failed: {_one_line(original)}")

    def __reduce__(self):
        return (type(self), (self.index, self.original, self.remote_traceback))


class WorkerError(RuntimeError):
    """An item could not be evaluated because of the execution infrastructure.

    Raised when a worker kept dying (more than ``retries`` resubmissions), when a
    broken executor cannot be rebuilt, or for a non-transient submission failure
    (e.g. the function cannot be pickled).

    Attributes
    ----------
    index : int
        Position of the item in the input.
    attempts : int
        Submissions that failed for this item.
    """

    def __init__(self, index: int, attempts: int, message: str):
        self.index = index
        self.attempts = attempts
        super().__init__(message)

    def __reduce__(self):
        return (type(self), (self.index, self.attempts, self.args[0]))


class RemoteTraceback(Exception):
    """Carries the traceback text of an exception raised in another process."""

    def __init__(self, tb: str):
        self.tb = tb
        super().__init__(tb)

    def __str__(self):
        return self.tb


# --------------------------------------------------------------------------- executors
def available_cores() -> int:
    """Number of CPU cores this process may use (affinity-aware)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


class SerialExecutor(Executor):
    """An Executor that runs each submission at once in the calling thread.

    ``submit`` returns an already-finished Future holding the result or the
    exception (an ``Exception`` raised by the function is stored, not raised;
    ``KeyboardInterrupt`` and other ``BaseException`` propagate). After
    ``shutdown`` it refuses new work like the standard executors.
    """

    def __init__(self):
        self._shutdown = False
        self._lock = threading.Lock()

    def submit(self, fn, /, *args, **kwargs) -> Future:
        with self._lock:
            if self._shutdown:
                raise RuntimeError("cannot schedule new futures after shutdown")
        future: Future = Future()
        future.set_running_or_notify_cancel()
        try:
            result = fn(*args, **kwargs)
        except Exception as exc:
            future.set_exception(exc)
        else:
            future.set_result(result)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._shutdown = True


class RestartableExecutor(Executor):
    """An Executor built by a factory, which :meth:`restart` can rebuild.

    A :class:`~concurrent.futures.ProcessPoolExecutor` whose worker dies is
    *broken* for good (every pending and future submission fails with
    ``BrokenProcessPool``); :func:`map_ordered` then calls :meth:`restart` once per
    breakage and resubmits the lost items.

    Parameters
    ----------
    factory : callable
        ``factory() -> Executor``.

    Attributes
    ----------
    generation : int
        Incremented by each restart (lets callers restart only once per breakage).
    """

    def __init__(self, factory: Callable[[], Executor]):
        self._factory = factory
        self._lock = threading.Lock()
        self._inner = factory()
        self.generation = 0
        self._shutdown = False

    @property
    def inner(self) -> Executor:
        """The current underlying executor."""
        return self._inner

    def submit(self, fn, /, *args, **kwargs) -> Future:
        if self._shutdown:
            raise RuntimeError("cannot schedule new futures after shutdown")
        return self._inner.submit(fn, *args, **kwargs)

    def restart(self) -> None:
        """Abandon the current executor (without waiting) and build a fresh one."""
        with self._lock:
            if self._shutdown:
                raise RuntimeError("cannot restart an executor after shutdown")
            old, self._inner = self._inner, self._factory()
            self.generation += 1
        old.shutdown(wait=False, cancel_futures=True)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._shutdown = True
        self._inner.shutdown(wait=wait, cancel_futures=cancel_futures)


class ExecutorContext:
    """What :func:`parse_executor` returns: starts the engine on ``__enter__``.

    ``with parse_executor("local") as ex:`` yields a
    :class:`concurrent.futures.Executor`; ``__exit__`` shuts the pool down, or
    closes the Dask client (and the LocalCluster if this object started it).

    Attributes
    ----------
    spec : str
        The spec string.
    kind : {"local", "serial", "dask-local", "dask"}
    workers : int or None
        Worker processes started here (None for "serial" and "dask").
    address : str or None
        ``tcp://HOST:PORT`` for "dask".
    client : distributed.Client or None
        While entered, for the Dask kinds.
    """

    def __init__(self, spec: str, kind: str, workers: int | None, address: str | None,
                 connect_timeout: float = DASK_CONNECT_TIMEOUT_S):
        self.spec, self.kind, self.workers, self.address = spec, kind, workers, address
        self.connect_timeout = connect_timeout
        self.client = None
        self._cluster = None
        self._executor: Executor | None = None

    @property
    def executor(self) -> Executor | None:
        """The Executor while entered, else None."""
        return self._executor

    @property
    def scheduler_address(self) -> str | None:
        """The Dask scheduler's address while entered (Dask kinds), else None."""
        return None if self.client is None else self.client.scheduler.address

    def __enter__(self) -> Executor:
        if self._executor is not None:
            raise RuntimeError(f"executor {self.spec!r} is already running")
        if self.kind == "serial":
            self._executor = SerialExecutor()
        elif self.kind == "local":
            self._executor = RestartableExecutor(
                functools.partial(ProcessPoolExecutor, max_workers=self.workers))
        else:
            self._enter_dask()
        return self._executor

    def _enter_dask(self):
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ConfigError(
                f"{self.spec!r} needs Dask: {DASK_INSTALL_HINT} ({exc})", key="executor") from None
        if self.kind == "dask-local":
            try:
                self._cluster = LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, host="127.0.0.1",
                    processes=True, dashboard_address=None)
            except RuntimeError as exc:  # typically "Nanny failed to start."
                raise RuntimeError(
                    f"could not start a Dask LocalCluster ({exc}); Dask spawns its workers, which "
                    f"re-import the main module: a script needs an `if __name__ == \"__main__\":` "
                    f"guard, and a script read from stdin cannot use 'dask-local'") from exc
            try:
                self.client = Client(self._cluster)
            except BaseException:
                self._cluster.close()
                self._cluster = None
                raise
        else:
            try:
                self.client = Client(self.address, timeout=self.connect_timeout)
            except (OSError, TimeoutError) as exc:
                raise ConfigError(
                    f"cannot connect to the Dask scheduler at {self.address} within "
                    f"{self.connect_timeout:g} s ({type(exc).__name__}: {exc})", key="executor") from None
        self._executor = self.client.get_executor(pure=False)

    def __exit__(self, exc_type, exc, tb) -> None:
        ex, self._executor = self._executor, None
        client, self.client = self.client, None
        cluster, self._cluster = self._cluster, None
        try:
            if _is_dask_executor(ex):  # ClientExecutor.shutdown has no cancel_futures
                ex.shutdown(wait=exc_type is None)
            elif ex is not None:
                ex.shutdown(wait=True, cancel_futures=exc_type is not None)
        finally:
            try:
                if client is not None:
                    client.close()
            finally:
                if cluster is not None:
                    cluster.close()

    def __repr__(self):
        return f"ExecutorContext({self.spec!r})"


def _is_dask_executor(ex) -> bool:
    return ex is not None and type(ex).__module__.startswith("distributed")


def parse_executor(spec: str = "local", *, connect_timeout: float = DASK_CONNECT_TIMEOUT_S
                   ) -> ExecutorContext:
    """Parse an executor spec; nothing starts until the result is entered.

    Parameters
    ----------
    spec : str, default "local"
        One of ``"local"``, ``"local:N"``, ``"serial"``, ``"dask-local"``,
        ``"dask-local:N"``, ``"dask://HOST:PORT"`` (see the module docstring).
    connect_timeout : float
        Seconds to wait for a ``dask://`` scheduler.

    Returns
    -------
    ExecutorContext
        ``with parse_executor(spec) as executor: ...``

    Raises
    ------
    ConfigError
        Unknown form, ``N < 1``, port outside 1..65535, Dask not installed (with
        the install command), or (on enter) an unreachable scheduler.

    Examples
    --------
    >>> with parse_executor("serial") as ex:
    ...     ex.submit(pow, 2, 10).result()
    1024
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
        return ExecutorContext(text, kind, workers, None, connect_timeout)
    m = _DASK_RE.match(text)
    if m:
        port = int(m["port"])
        if not 1 <= port <= 65535:
            raise ConfigError(f"port must be in 1..65535 (got {spec!r})", key="executor")
        _require_dask(spec)
        return ExecutorContext(text, "dask", None, f"tcp://{m['host']}:{port}", connect_timeout)
    raise ConfigError(f"unknown executor {spec!r}; allowed: {EXECUTOR_FORMS}", key="executor")


def _require_dask(spec: str) -> None:
    if importlib.util.find_spec("distributed") is None:
        raise ConfigError(f"{spec!r} needs Dask, which is not installed: {DASK_INSTALL_HINT}",
                          key="executor")


# --------------------------------------------------------------------------- map_ordered
class _Failure:
    """What a guarded call returns when the function raised."""

    __slots__ = ("exc", "tb")

    def __init__(self, exc: BaseException, tb: str):
        self.exc, self.tb = exc, tb

    def __reduce__(self):
        return (_Failure, (self.exc, self.tb))


class _Guarded:
    """Runs ``fn(item)`` and returns a :class:`_Failure` instead of raising.

    This keeps exceptions of the function apart from those of the infrastructure:
    whatever ``future.result()`` raises did not come from the function.
    """

    def __init__(self, fn: Callable):
        self.fn = fn
        self.__name__ = getattr(fn, "__name__", type(fn).__name__)  # for Dask task keys

    def __call__(self, item):
        try:
            return self.fn(item)
        except Exception as exc:
            tb = traceback.format_exc()
            try:
                pickle.dumps(exc)
            except Exception:
                exc = RuntimeError(f"{type(exc).__name__}: {exc} (unpicklable exception)")
            return _Failure(exc, tb)


def _one_line(exc: BaseException) -> str:
    return " ".join(f"{type(exc).__name__}: {exc}".split())


def _is_transient(exc: BaseException) -> bool:
    if isinstance(exc, (BrokenExecutor, OSError, EOFError, CancelledError)):
        return True
    return any(c.__name__ in _TRANSIENT_NAMES for c in type(exc).__mro__)


def map_ordered(fn: Callable[[Any], Any], items: Iterable, executor: Executor | None = None,
                retries: int = DEFAULT_RETRIES, desc: str | None = None,
                progress: bool | None = None, on_result: Callable[[int, Any], None] | None = None) -> list:
    """Evaluate ``fn(item)`` for every item and return the results in input order.

    Parameters
    ----------
    fn : callable
        One positional argument. Must be picklable for process and Dask executors.
        It is submitted positionally only (``ClientExecutor.submit`` would take
        keyword arguments such as ``key`` or ``pure`` for itself).
    items : iterable
    executor : concurrent.futures.Executor, optional
        None runs in the calling thread. A :class:`RestartableExecutor` (what
        ``parse_executor("local")`` yields) is rebuilt when a worker death breaks
        it; a plain broken ``ProcessPoolExecutor`` cannot be, and raises
        :class:`WorkerError`.
    retries : int, default 2
        How many times an item whose evaluation was lost to the infrastructure
        (``BrokenProcessPool``, Dask ``KilledWorker`` or ``CommClosedError``, other
        ``OSError``) is resubmitted. When a process pool breaks, *every* item in
        flight in it fails and is charged one attempt, not only the one whose
        worker died (the pool cannot tell which it was). Dask itself already
        reschedules tasks of a dead worker up to
        ``distributed.scheduler.allowed-failures`` (3) times before
        ``KilledWorker``.
    desc : str, optional
        Label of a tqdm progress bar.
    progress : bool, optional
        Show the bar (default: when `desc` is given). The bar uses
        ``disable=None``: it stays off when stderr is not a TTY.
    on_result : callable, optional
        Called as ``on_result(i, result)`` in the calling thread as each item finishes (in
        completion order), e.g. to write results while the rest are still running.

    Returns
    -------
    list
        ``[fn(item) for item in items]``.

    Raises
    ------
    EvaluationError
        `fn` raised for an item (not retried; the first one noticed, remaining
        work is cancelled).
    WorkerError
        Infrastructure failures beyond `retries`, a broken executor that cannot be
        rebuilt, or a non-transient submission error (e.g. unpicklable `fn`).
    """
    retries = check_int(retries, "retries", 0)
    items = list(items)
    n = len(items)
    if n == 0:
        return []
    ex = SerialExecutor() if executor is None else executor
    guarded = _Guarded(fn)
    results: list = [None] * n
    attempts = [0] * n
    pending: dict[Future, tuple[int, int]] = {}
    queue = deque(range(n))
    bar = _progress_bar(n, desc, desc is not None if progress is None else progress)

    def abort(error: Exception, cause: BaseException | None = None):
        for f in pending:
            f.cancel()
        if bar is not None:
            bar.close()
        raise error from cause

    def failed(i: int, exc: BaseException, gen: int):
        attempts[i] += 1
        what = _one_line(exc)
        if not _is_transient(exc):
            abort(WorkerError(i, attempts[i], f"item {i} could not be run ({what})"), exc)
        if attempts[i] > retries:
            abort(WorkerError(
                i, attempts[i],
                f"item {i}: the worker failed {attempts[i]} time(s), giving up with retries={retries} "
                f"(last: {what}; with a process pool this may be another item's worker death)"), exc)
        if isinstance(exc, BrokenExecutor):
            restart = getattr(ex, "restart", None)
            if restart is None:
                abort(WorkerError(
                    i, attempts[i],
                    f"item {i}: the executor is broken ({what}) and cannot be rebuilt; use "
                    f"parse_executor('local') (a RestartableExecutor) to retry"), exc)
            if getattr(ex, "generation", 0) == gen:
                restart()
        queue.append(i)

    def finished(f: Future, i: int, gen: int):
        if f.cancelled():
            failed(i, CancelledError(), gen)
            return
        exc = f.exception()
        if exc is not None:
            failed(i, exc, gen)
            return
        r = f.result()
        if isinstance(r, _Failure):
            orig = r.exc
            if orig.__traceback__ is None and orig.__cause__ is None and r.tb:
                orig.__cause__ = RemoteTraceback(r.tb)  # came from another process
            abort(EvaluationError(i, orig, r.tb), orig)
        results[i] = r
        if on_result is not None:
            on_result(i, r)
        if bar is not None:
            bar.update(1)

    completed: SimpleQueue = SimpleQueue()  # futures, in completion order (O(1) per task)

    def collect(block: bool):
        while pending:
            try:
                f = completed.get(block=block)
            except Empty:
                return
            block = False
            if f in pending:
                i, gen = pending.pop(f)
                finished(f, i, gen)

    while queue or pending:
        while queue:
            i = queue.popleft()
            gen = getattr(ex, "generation", 0)
            try:
                f = ex.submit(guarded, items[i])
            except Exception as exc:  # e.g. BrokenProcessPool raised by submit itself
                failed(i, exc, gen)
                continue
            pending[f] = (i, gen)
            f.add_done_callback(completed.put)
            collect(block=False)  # handle what is already done (SerialExecutor: fail early)
        collect(block=True)
    if bar is not None:
        bar.close()
    return results


def _progress_bar(total: int, desc: str | None, show: bool):
    if not show:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    return tqdm(total=total, desc=desc, disable=None, leave=False)
