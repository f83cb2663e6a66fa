"""`batch.runs`: the log columns a run keeps (cut in the worker), and the run folders of a study whose
logged runs write their logs or keep them in memory only (band-only runs), with and without resume."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from auv_mj.batch import runs
from auv_mj.experiments import figures
from auv_mj.io import artifacts, manifests
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import LOG_COLUMNS


def _log(r) -> dict:
    assert r.log is not None
    return r.log


def _cell(n: int, duration: float = 8.0):
    base = load_scenario("circle", [f"duration={duration}", "disturbance.preset=robust", "controller.name=pd"])
    return [replace(base, seed=k) for k in range(n)]


def test_a_run_keeps_exactly_the_columns_asked_for_with_the_values_of_the_whole_log():
    cell = _cell(3)
    full = runs.run_many(cell, plant="analytic", executor="serial", record=True, decimate=3)
    cut = runs.run_many(cell, plant="analytic", executor="local:2", record=True, decimate=3,   # cut in the worker
                        columns=[figures.BAND, None, ("y_e", "t")])
    assert list(_log(cut[0])) == list(figures.BAND)
    assert list(_log(cut[1])) == list(_log(full[1])) == list(LOG_COLUMNS)
    assert list(_log(cut[2])) == ["y_e", "t"]
    for a, b in zip(cut, full, strict=True):
        assert a.metrics == b.metrics and a.status == b.status and a.draws == b.draws
        for k, v in _log(a).items():
            assert np.array_equal(v, _log(b)[k], equal_nan=True)
    with pytest.raises(Exception, match="no log column"):
        runs.run_many(cell[:1], plant="analytic", executor="serial", record=True, columns=[("t", "nonsense")])


def _files(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != "manifest.json" and not p.name.endswith(".rrd")}


def test_band_only_runs_keep_their_band_columns_in_memory_and_are_simulated_again_on_resume(tmp_path):
    cell = _cell(4)
    kw: dict = dict(plant="analytic", executor="serial", record=[True, True, True, False], decimate=2,
                    write_log=[True, False, False, False])
    ref_out, out = tmp_path / "ref", tmp_path / "band"
    ref, _ = runs.run_into_folders(cell, [ref_out / f"seed{s.seed}" for s in cell], **kw)
    folders = [out / f"seed{s.seed}" for s in cell]
    got, reused = runs.run_into_folders(cell, folders, band_columns=figures.BAND, **kw)
    assert reused == 0
    assert list(_log(got[0])) == list(LOG_COLUMNS) and got[3].log is None
    for i in (1, 2):   # band-only: exactly the band's columns, the values of the whole log
        assert list(_log(got[i])) == list(figures.BAND)
        for k, v in _log(got[i]).items():
            assert np.array_equal(v, _log(ref[i])[k], equal_nan=True)
    assert _files(out) == _files(ref_out)          # the same files, byte for byte (run.rrd: ids and timestamps)
    assert sorted(p.name for p in folders[1].iterdir()) == ["manifest.json", "metrics.json",
                                                           "metrics.json.schema.json"]
    # resume: the written runs are read back; the band-only ones, whose logs are not on disk, run again
    again, reused = runs.run_into_folders(cell, folders, band_columns=figures.BAND, resume=True, **kw)
    assert reused == 2
    for a, b in zip(again, got, strict=True):
        assert a.metrics == b.metrics and (a.log is None) == (b.log is None)
        if a.log is not None:   # (seed 0, read back from trajectory.csv, has psi_wrapped too)
            assert [k for k in a.log if k != "psi_wrapped"] == list(_log(b))
    for i in (1, 2):
        for k, v in _log(again[i]).items():
            assert np.array_equal(v, _log(got[i])[k], equal_nan=True)
    assert _files(out) == _files(ref_out)
    # the figures' inputs are those of the whole logs
    a, b = figures.FigureInput("t"), figures.FigureInput("t")
    for i, (r, s) in enumerate(zip(again, ref, strict=True)):
        a.add("circle", cell[i], r, i)
        b.add("circle", cell[i], s, i)
    ja, jb = a.by["circle"], b.by["circle"]
    assert ja["logged"] == jb["logged"] == {"pd": 3}
    for key, band in jb["logs"]["pd"].items():
        for k, v in band.items():
            assert np.allclose(ja["logs"]["pd"][key][k], v, rtol=1e-9, equal_nan=True)   # seed 0: read back (CSV)
    # a band-only run's folder is that of a run without a log, under the same key as before band columns
    assert (manifests.read_manifest(folders[1]) or {}).get("key") == artifacts.run_key(cell[1], "analytic", False, 2)


class _Count:
    """A probe: a picklable callable without arguments (returns its tag)."""

    def __init__(self, tag: str):
        self.tag = tag

    def __call__(self) -> dict:
        return {"tag": self.tag}


def test_jobs_come_longest_first_and_probes_spread_over_their_steps_leave_the_results_unchanged():
    short = [replace(s, duration=2.0) for s in _cell(2)]
    long = _cell(3, duration=8.0)
    mixed = [short[0], long[0], long[1], short[1], long[2]]
    jobs, index = runs.make_jobs(mixed, "analytic", [False] * 5, workers=1, nthread=1)
    steps = [runs.job_steps(j) for j in jobs]
    assert steps == sorted(steps, reverse=True) and sorted(i for ids in index for i in ids) == list(range(5))
    assert [mixed[i].duration for i in index[0]] == [8.0, 8.0, 8.0]
    # five probes, taken in turn from two, at the 10 %, 30 %, ... marks of the jobs' steps
    items, which = runs._interleave(jobs, [_Count("a"), _Count("b")], 5)
    assert [w for w in which if w >= 0] == list(range(len(jobs))) and which.count(-1) == 5
    assert [it.tag for it in items if isinstance(it, _Count)] == ["a", "b", "a", "b", "a"]
    assert which[0] == 0 and which[1] == -1 and which[2] == -1   # the long job holds 86 % of the steps
    seen: list = []
    ref = runs.run_many(mixed, plant="analytic", executor="serial")
    got = runs.run_many(mixed, plant="analytic", executor="local:2", probe=_Count("p"), probes=7, on_probe=seen.append)
    assert seen == [{"tag": "p"}] * 7
    for a, b in zip(got, ref, strict=True):
        assert a.scenario == b.scenario and a.metrics == b.metrics and a.draws == b.draws


def test_runs_of_one_call_may_thin_their_logs_differently():
    cell = _cell(4)
    mixed = runs.run_many(cell, plant="analytic", executor="serial", record=True, decimate=[1, 3, 1, 4])
    full = runs.run_many(cell, plant="analytic", executor="serial", record=True)
    for r, f, d in zip(mixed, full, (1, 3, 1, 4), strict=True):
        for k, v in _log(r).items():
            assert np.array_equal(v, _log(f)[k][::d], equal_nan=True)


def test_the_probes_rate_weighs_each_probe_by_its_time_and_counts_every_worker():
    from auv_mj.experiments import throughput

    log = throughput.ProbeLog(workers=2)
    with pytest.raises(RuntimeError, match="no probe"):
        log.bare_steps_per_s()
    log.add({"bare_steps": 1000, "bare_s": 0.01})                                  # 1e5 steps/s
    log.add({"bare_steps": 1000, "bare_s": 0.03, "kernel_steps": 500, "kernel_s": 0.01})   # 3.3e4 steps/s
    assert log.bare_steps_per_s() == pytest.approx(2 * 2000 / 0.04)   # not the mean of the two rates
    assert log.kernel_steps_per_s() == pytest.approx(2 * 500 / 0.01)
    assert log.spread() == pytest.approx((2 * 1000 / 0.03, 2 * 1000 / 0.01))
    kernel_run = _cell(1)[0]   # dt 0.01 s: 5 physics steps per control update
    probes = throughput.probes_for("analytic", 0.05, kernel_run)
    assert len(probes) == throughput.KERNEL_EVERY and probes[0].scenario is not None
    assert all(p.scenario is None for p in probes[1:])
    out = probes[0]()   # one of each, for real: positive times and the steps they took
    assert out["bare_steps"] == throughput.BATCH * (throughput.PROBE_STEPS["analytic"] // throughput.BATCH)
    assert out["kernel_steps"] == throughput.KERNEL_BATCH * throughput.KERNEL_UPDATES * kernel_run.substeps == 20_000
    assert out["bare_s"] > 0 and out["kernel_s"] > 0
    # a study whose runs were all read back (--resume) ran no probe: they run once it is done
    from auv_mj.batch.executors import running

    empty = throughput.ProbeLog(workers=1)
    with running("serial") as pool:
        empty.fill(pool, probes[1:], count=3)
        assert len(empty.items) == 3 and empty.bare_steps_per_s() > 0
        empty.fill(pool, probes[1:], count=3)   # not again once it has some
    assert len(empty.items) == 3
