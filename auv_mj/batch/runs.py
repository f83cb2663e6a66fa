"""Many runs: fan-out over batches and executors.

`run_many` groups scenarios into batches that can be stepped together (same `batch_key`), splits
them into jobs (`make_jobs`), and evaluates the jobs through an executor (``local`` processes by
default, ``serial``, or Dask; `auv_mj.batch.executors`); each job steps its runs in one MuJoCo
Batch. Results come back in input order. A command that calls it repeatedly (tuning, a study of
several parts) opens one pool and passes it. `run_into_folders` writes each run into its own
folder as it finishes and reads complete ones back on resume; `stream_into_folders` does so
without keeping the results (a study of many seeds reduces each as it arrives).

The tables over many runs are `auv_mj.experiments.tables`, the statistics
`auv_mj.experiments.statistics`, the figures `auv_mj.experiments.figures`.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from itertools import islice
from pathlib import Path

import numpy as np

from auv_mj.batch.executors import Pool, available_cores, map_ordered, running
from auv_mj.loop.scenario import Scenario, batch_key
from auv_mj.loop.simulation import RunResult, simulate

__all__ = ["Job", "run_job", "make_jobs", "run_many", "run_stream", "run_into_folders", "stream_into_folders"]

@dataclass(frozen=True)
class Job:
    """A batch of compatible runs for one worker (picklable, for process pools and Dask)."""

    scenarios: tuple[Scenario, ...]
    plant: str = "mujoco"
    record: tuple[bool, ...] = ()
    nthread: int | None = 1
    decimate: int = 1
    #: per run, the log columns it keeps (None: all); empty: every run keeps all
    columns: tuple[tuple[str, ...] | None, ...] = ()


def run_job(job: Job) -> list[RunResult]:
    """Simulate one job (top-level so that executors can send it by reference); logs are cut to
    each run's `Job.columns` and thinned to every `decimate`-th update before they travel back."""
    results = simulate(list(job.scenarios), plant=job.plant, record=list(job.record) if job.record else False,
                       nthread=job.nthread)
    for i, r in enumerate(results):
        if r.log is None:
            continue
        names = job.columns[i] if job.columns else None
        if names is not None:
            missing = [k for k in names if k not in r.log]
            if missing:
                raise KeyError(f"no log column(s) {', '.join(map(repr, missing))} (auv_mj.loop.simulation.LOG_COLUMNS)")
            r.log = {k: r.log[k] for k in names}
        if job.decimate > 1:
            r.log = {k: v[:: job.decimate] for k, v in r.log.items()}
    return results


def _run_job_home(job: Job) -> list[RunResult]:
    """`run_job` whose results come back without their scenarios, which the caller holds
    (`run_many` puts them back): a scenario is most of a metrics-only result's pickle (~70 us a run
    to unpickle in the parent)."""
    results = run_job(job)
    for r in results:
        r.scenario = None  # pyright: ignore[reportAttributeAccessIssue]  (put back by run_many)
    return results


def make_jobs(scenarios: Sequence[Scenario], plant: str, record: Sequence[bool], workers: int,
              nthread: int | None, max_batch: int = 256, decimate: int | Sequence[int] = 1,
              columns: Sequence[tuple[str, ...] | None] | None = None) -> tuple[list[Job], list[list[int]]]:
    """Group scenarios by batch key (and log thinning) and split each group into about `workers` jobs.

    `decimate`: the log thinning of all runs, or per run. `columns`: per run, the log columns it
    keeps (None: all; `Job.columns`). Returns the jobs, longest first (by physics steps: a pool that
    takes them in this order ends with short jobs, so no worker waits long on another), and, for
    each job, the input indices of its runs.
    """
    dec = _per_run(decimate, len(scenarios))
    groups: dict[tuple, list[int]] = defaultdict(list)
    for i, s in enumerate(scenarios):
        groups[batch_key(s), dec[i]].append(i)
    jobs, index = [], []
    for (_, thin), idx in groups.items():
        parts = max(1, min(len(idx), workers if len(groups) < workers else 1))
        parts = max(parts, math.ceil(len(idx) / max_batch))
        for chunk in np.array_split(np.array(idx), parts):
            if chunk.size:
                ids = chunk.tolist()
                keep = () if columns is None or all(columns[i] is None for i in ids) else tuple(
                    None if columns[i] is None else tuple(columns[i]) for i in ids)
                jobs.append(Job(tuple(scenarios[i] for i in ids), plant, tuple(bool(record[i]) for i in ids),
                                nthread, thin, keep))
                index.append(ids)
    order = sorted(range(len(jobs)), key=lambda j: -job_steps(jobs[j]))   # stable: ties keep their order
    return [jobs[j] for j in order], [index[j] for j in order]


def _per_run(decimate: int | Sequence[int], n: int) -> list[int]:
    """The log thinning of each of `n` runs: one value for all, or one per run."""
    if isinstance(decimate, (int, np.integer)):
        return [int(decimate)] * n
    return [int(d) for d in decimate]


def job_steps(job: Job) -> int:
    """Physics steps of a job (its runs share the timing: updates x substeps of each)."""
    s = job.scenarios[0]
    return len(job.scenarios) * s.updates * s.substeps


def _interleave(jobs: list[Job], probe, count: int) -> tuple[list, list[int]]:
    """`jobs` with `count` probes spread over their physics steps (one after each 1/count of them,
    the first after half of that); `probe`: one callable, or a sequence of them taken in turn.
    Returns the items and, per item, its job index (-1: a probe)."""
    cycle = list(probe) if isinstance(probe, (list, tuple)) else [probe]
    total = sum(job_steps(j) for j in jobs) or 1
    marks = [(k + 0.5) / count * total for k in range(count)]
    items, which, done, m = [], [], 0, 0
    for j, job in enumerate(jobs):
        while m < count and done >= marks[m]:
            items.append(cycle[m % len(cycle)])
            which.append(-1)
            m += 1
        items.append(job)
        which.append(j)
        done += job_steps(job)
    for k in range(m, count):
        items.append(cycle[k % len(cycle)])
        which.append(-1)
    return items, which


def _run_item(item):
    """A study job (`_run_job_home`) or a probe (any picklable callable without arguments, e.g.
    `auv_mj.experiments.throughput.Probe`), as `run_many` interleaves them."""
    return _run_job_home(item) if isinstance(item, Job) else item()


def run_many(scenarios: Sequence[Scenario], plant: str = "mujoco", record: bool | Sequence[bool] = False,
             executor: str | Pool = "local", desc: str | None = None, on_result=None,
             decimate: int | Sequence[int] = 1, columns: Sequence[tuple[str, ...] | None] | None = None,
             probe=None, probes: int = 0, on_probe=None) -> list[RunResult]:
    """Simulate all `scenarios` through `executor`: a spec (a pool is started for this call) or a
    running `auv_mj.batch.executors.Pool`, which a command opens once and reuses for every call.

    `on_result(i, result)`, if given, is called as each run's job finishes (``i``: input index).
    Logs of recorded runs keep every `decimate`-th control update (one value, or one per run) and,
    with `columns` (per run: a tuple of `LOG_COLUMNS` names, or None for all), only the named
    columns: both done in the worker, so that only what is kept travels back.

    `probe`: a picklable callable without arguments (or a sequence of them, taken in turn),
    evaluated `probes` times by the workers between the jobs (spread over the jobs' physics steps),
    each result going to ``on_probe(result)``: how a study samples the machine's speed while it
    runs (`auv_mj.experiments.throughput.Probe`).
    """
    scenarios = list(scenarios)
    rec = list(np.broadcast_to(np.asarray(record, dtype=bool), (len(scenarios),)))

    def item_done(t, results):
        j = which[t]
        if j < 0:
            if on_probe is not None:
                on_probe(results)
            return
        for i, r in zip(index[j], results, strict=False):
            r.scenario = scenarios[i]   # (equal to the one simulated: the worker got a copy of it)
            if on_result is not None:
                on_result(i, r)

    with running(executor) as pool:
        serial = pool.kind == "serial"
        jobs, index = make_jobs(scenarios, plant, rec, 1 if serial else pool.workers or available_cores(),
                                nthread=0 if serial else 1, decimate=decimate, columns=columns)
        if probe is not None and probes > 0 and jobs:
            items, which = _interleave(jobs, probe, probes)
        else:
            items, which = list(jobs), list(range(len(jobs)))
        done = map_ordered(_run_item, items, pool, desc=desc, on_result=item_done)
    parts = [r for r, j in zip(done, which, strict=True) if j >= 0]
    out: list[RunResult | None] = [None] * len(scenarios)
    for ids, results in zip(index, parts, strict=False):
        for i, r in zip(ids, results, strict=False):
            r.scenario = scenarios[i]
            out[i] = r
    return out  # type: ignore[return-value]  (every index was filled)


def run_stream(scenarios: Iterable[Scenario], plant: str = "mujoco", executor: str | Pool = "local",
               on_result=None, chunk: int = 1024, record: bool = False, desc: str | None = None) -> int:
    """`run_many` over an iterable of scenarios, `chunk` runs at a time, keeping nothing: each run's
    result goes to ``on_result(i, result)`` (``i``: its position in the iterable) as its job returns,
    so memory is that of one chunk whatever the number of runs (the seeds of a cell still share
    batches: a chunk is split by `batch_key` as in `run_many`). Returns the number of runs."""
    done = 0
    with running(executor) as pool:
        it = iter(scenarios)
        while True:
            part = list(islice(it, max(int(chunk), 1)))
            if not part:
                return done

            def hand(i, r, base=done):
                if on_result is not None:
                    on_result(base + i, r)

            run_many(part, plant=plant, record=record, executor=pool, desc=desc, on_result=hand)
            done += len(part)


def run_into_folders(scenarios: Sequence[Scenario], folders: Sequence[Path], plant: str = "mujoco",
                     record: bool | Sequence[bool] = False, executor: str | Pool = "local", desc: str | None = None,
                     resume: bool = False, decimate: int | Sequence[int] = 1, write_log: Sequence[bool] | None = None,
                     band_columns: Sequence[str] | None = None, probe=None, probes: int = 0,
                     on_probe=None) -> tuple[list[RunResult], int]:
    """`run_many` that writes each run into its folder as soon as it finishes (with the folder's own
    manifest), and with `resume` first reads back the runs whose folders are complete for the same
    configuration instead of simulating them again.

    Logs of recorded runs keep every `decimate`-th update (one value, or one per run); with
    `write_log`, only the flagged runs
    write theirs (``trajectory.csv``, ``run.rrd``), the others keep it in memory only (e.g. for the
    median/band figures of a study), and with `band_columns` only those columns of it (cut in the
    worker). Such a run's log is not on disk, so `resume` simulates it again (the same files).
    `probe`, `probes`, `on_probe`: timing samples between the jobs, as in `run_many`.

    Returns the results in input order and how many were read back (`stream_into_folders`, which
    keeps nothing, for a study too large to hold its results).
    """
    scenarios = list(scenarios)
    results: list[RunResult | None] = [None] * len(scenarios)
    reused = stream_into_folders(scenarios, folders, plant=plant, record=record, executor=executor, desc=desc,
                                 resume=resume, decimate=decimate, write_log=write_log, band_columns=band_columns,
                                 on_result=results.__setitem__, chunk=max(len(scenarios), 1), probe=probe,
                                 probes=probes, on_probe=on_probe)
    return results, reused  # type: ignore[return-value]  (read back or run)


def stream_into_folders(scenarios: Sequence[Scenario], folders: Sequence[Path], on_result, plant: str = "mujoco",
                        record: bool | Sequence[bool] | np.ndarray = False, executor: str | Pool = "local",
                        desc: str | None = None, resume: bool = False, decimate: int | Sequence[int] = 1,
                        write_log: Sequence[bool] | np.ndarray | None = None, chunk: int = 2048,
                        band_columns: Sequence[str] | None = None, probe=None, probes: int = 0,
                        on_probe=None) -> int:
    """`run_into_folders` keeping nothing: each run (read back on `resume`, or simulated and written
    into its folder) goes to ``on_result(i, result)`` (``i``: its input index; completion order),
    `chunk` runs at a time, so memory is that of one chunk whatever the number of runs. `scenarios`,
    `folders`, `record` and `write_log` may be lazy sequences (only a chunk of them is materialised).

    A recorded run that does not write its log (`write_log` False) keeps it in memory only, cut to
    `band_columns` if given (None: every column), and is never read back: its log is not on disk,
    so `resume` simulates it again (writing the same files). `decimate`: one value, or one per run.
    `probe`, `probes`, `on_probe`: timing samples between the jobs of each chunk (`run_many`).

    Returns how many runs were read back.
    """
    from dataclasses import replace

    from auv_mj.io import artifacts

    n = len(scenarios)

    def flags(value, i0, i1):
        if isinstance(value, (bool, np.bool_)):
            return [bool(value)] * (i1 - i0)
        return [bool(value[i]) for i in range(i0, i1)]

    thin = _per_run(decimate, n)
    reused = 0
    with running(executor) as pool:
        for i0 in range(0, n, max(int(chunk), 1)):
            i1 = min(i0 + max(int(chunk), 1), n)
            part = [scenarios[i] for i in range(i0, i1)]
            rec = flags(record, i0, i1)
            wlog = rec if write_log is None else [a and b for a, b in zip(rec, flags(write_log, i0, i1), strict=True)]
            dec = thin[i0:i1]
            keys = [artifacts.run_key(s, plant, w, d) for s, w, d in zip(part, wlog, dec, strict=True)]
            memory_only = [a and not b for a, b in zip(rec, wlog, strict=True)]   # a log that is not on disk
            todo = []
            for j, s in enumerate(part):
                r = artifacts.load_run(folders[i0 + j], s, plant, keys[j]) if resume and not memory_only[j] else None
                if r is None:
                    todo.append(j)
                else:
                    reused += 1
                    on_result(i0 + j, r)

            def write(t, r, todo=todo, wlog=wlog, keys=keys, dec=dec, i0=i0):
                j = todo[t]
                stored = r if wlog[j] or r.log is None else replace(r, log=None)
                artifacts.write_run(stored, folders[i0 + j], key=keys[j],
                                    recording_id=artifacts.run_recording_id(stored, dec[j])
                                    if stored.log is not None else None)
                on_result(i0 + j, r)

            if todo:   # a progress bar per chunk: say which
                label = desc if desc is None or (i0 == 0 and i1 == n) else f"{desc} (runs {i0 + 1}-{i1} of {n})"
                cols = None if band_columns is None else [tuple(band_columns) if memory_only[j] else None
                                                          for j in todo]
                run_many([part[j] for j in todo], plant=plant, record=[rec[j] for j in todo], executor=pool,
                         desc=label, on_result=write, decimate=[dec[j] for j in todo], columns=cols, probe=probe,
                         probes=probes, on_probe=on_probe)
    return reused
