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
