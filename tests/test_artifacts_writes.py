"""The fast paths of a study's per-run files give the bytes of the plain ones: JSON text, CSV, the
cached schemas, the manifest hashed from memory, and the atomic write (permissions, no leftovers)."""

from __future__ import annotations

import io
import json
import os
import random
import stat
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from auv_mj.io import artifacts, atomic_files, manifests, schema
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import simulate


def _plain_json(obj) -> str:
    return json.dumps(atomic_files.to_jsonable(obj), indent=2, allow_nan=True)


def _random_doc(rng: random.Random, depth: int = 0):
    c = rng.randrange(16 if depth < 4 else 10)
    if c == 0:
        return rng.choice([None, True, False])
    if c == 1:
        return rng.randrange(-10**20, 10**20)
    if c == 2:
        return rng.choice([float("nan"), float("inf"), -float("inf"), 0.0, -0.0, 1e-300, 1e300, 0.1, rng.random()])
    if c == 3:
        return rng.choice(["", "a", "é", "\u2028", "\x00", "😀", 'q"\\\n\t', "ψ [rad]"])
    if c == 4:
        return np.float64(rng.random()) if rng.random() < 0.5 else np.float32(rng.random())
    if c == 5:
        return rng.choice([np.int64(3), np.bool_(True), np.str_("ns"), np.int8(-4), np.float64("nan")])
    if c == 6:
        return np.arange(rng.randrange(4)) * 0.5
    if c == 7:
        return Path("/a/b")
    if c == 8:
        return rng.choice([True, 1, 1.0])
    if c == 9:
        return (rng.random(), "t")
    if c < 13:
        keys = ["k", 1, 2.5, True, None, np.str_("z"), "é"]
        return {(rng.choice(keys) if rng.random() < 0.3 else f"k{i}"): _random_doc(rng, depth + 1)
                for i in range(rng.randrange(4))}
    return [_random_doc(rng, depth + 1) for _ in range(rng.randrange(4))]


def test_json_text_is_the_json_modules_indented_text():
    rng = random.Random(0)
    for _ in range(3000):
        doc = _random_doc(rng)
        assert atomic_files.json_text(doc) == _plain_json(doc), doc
    for doc in ({}, [], (), {"a": {}}, {"a": []}, [[]], {"x": np.zeros((2, 2))}, {"f": np.float32(0.1)}):
        assert atomic_files.json_text(doc) == _plain_json(doc)
    nested = {"a": [1, {"b": 2.5}], "c": "d"}
    assert atomic_files.json_text(nested, "    ") == _plain_json(nested).replace("\n", "\n    ")
    with pytest.raises(TypeError, match="not JSON serializable"):
        atomic_files.json_text({"a": object()})


@pytest.mark.parametrize("shape", [(0, 3), (1, 1), (7, 4), (300, 53)])
def test_csv_bytes_are_savetxts(shape):
    rng = np.random.default_rng(shape[0])
    data = rng.normal(size=shape) * 10.0 ** rng.integers(-12, 12, size=shape)
    if data.size:
        data.flat[:: 7] = np.nan
        data.flat[1:: 11] = -0.0
        data.flat[2:: 13] = np.inf
        data.flat[3:: 17] = -np.inf
        data.flat[4:: 19] = 0.1
        data.flat[5:: 23] = 1e-300   # (outside the compiled range: Python's text)
    cols = {f"c{i}": data[:, i] for i in range(shape[1])}
    buf = io.BytesIO()
    np.savetxt(buf, data.reshape(shape), fmt="%.10g", delimiter=",", header=",".join(cols), comments="")
    assert atomic_files.csv_bytes(cols) == buf.getvalue()
    buf = io.BytesIO()   # a format of its own (one specifier per column): savetxt's path
    np.savetxt(buf, data.reshape(shape), fmt=",".join(["%.3e"] * shape[1]), delimiter=",", header=",".join(cols),
               comments="")
    assert atomic_files.csv_bytes(cols, ",".join(["%.3e"] * shape[1])) == buf.getvalue()


@pytest.fixture(scope="module")
def result():
    s = load_scenario("circle", ["duration=4", "disturbance.preset=robust", "controller.name=pd"])
    return simulate([s], plant="analytic", record=True)[0]


def test_the_cached_schemas_are_the_plain_ones(result, tmp_path):
    docs = [result.metrics_document(config=artifacts._CONFIG),
            replace(result, status="diverged", diverged_at=1.5, reason="x").metrics_document(),
            {**result.metrics_document(), "legs": [{"rmse_y": 1.0}], "unknown_key": {"a": 1}},
            {"scenario": "s", "hil": {"latency": 3.0}, "after_transient": 4.0},
            {"after_transient": {"from_s": 1.0, "ise": {"x_e": 1.0}}}, {"after_transient": {"from_s": 1.0}}]
    seen = set()
    for doc in docs + docs:   # twice: from the cache the second time
        for source in ("auv-mj run", "auv-mj hil"):
            plain = (json.dumps(schema.metrics_schema(doc, source), indent=2) + "\n").encode()
            assert artifacts.metrics_schema_bytes(doc, source) == plain
            seen.add(plain)
            artifacts.write_metrics_schema(tmp_path, doc, source)
            assert (tmp_path / "metrics.json.schema.json").read_bytes() == plain
    assert len(seen) == 2 * (len(docs) - 1)   # every structure its own (a diverged run's keys are an ok run's)
    cols = {k: v for k, v in (result.log or {}).items() if k in ("t", "x", "psi")}
    for dt in (0.05, 0.01):
        artifacts.write_trajectory(tmp_path, cols, dt=dt)
        c = {**cols, "psi_wrapped": artifacts._wrap(cols["psi"])}
        plain = schema.trajectory_schema(list(c), sample_period=round(float(np.median(np.diff(c["t"]))), 9), dt=dt,
                                         source="auv-mj run")
        assert (tmp_path / "trajectory.csv.schema.json").read_text() == json.dumps(plain, indent=2) + "\n"


def test_a_runs_folder_is_what_the_plain_writers_make(result, tmp_path):
    out = tmp_path / "run"
    (out / "stale.txt").parent.mkdir(parents=True)
    (out / "stale.txt").write_text("left by someone")   # listed too, read from disk
    artifacts.write_run(result, out, key="k" * 64, recording_id="00000000-0000-0000-0000-000000000000")
    assert (out / "metrics.json").read_text() == _plain_json(result.metrics_document()) + "\n"
    doc = result.metrics_document()
    assert (out / "metrics.json.schema.json").read_text() == json.dumps(schema.metrics_schema(doc), indent=2) + "\n"
    cols = {k: (result.log or {})[k] for k in artifacts.TRAJECTORY_COLUMNS}
    cols["psi_wrapped"] = artifacts._wrap(cols["psi"])
    buf = io.BytesIO()
    np.savetxt(buf, np.column_stack(list(cols.values())), fmt="%.10g", delimiter=",", header=",".join(cols),
               comments="")
    assert (out / "trajectory.csv").read_bytes() == buf.getvalue()
    # the manifest: every file (those hashed from memory and the stale one), as write_json would write it
    listed = sorted(p.name for p in out.iterdir() if p.name != manifests.MANIFEST)
    files = [{"path": n, "size": (out / n).stat().st_size,
              "sha256": manifests._sha256(out / n)} for n in listed]
    s = result.scenario
    expected = {"manifest_version": manifests.MANIFEST_VERSION, "status": "complete", "key": "k" * 64,
                "scenario": s.name, "controller": s.controller.name, "seed": s.seed, "plant": result.plant,
                "files": files}
    assert (out / manifests.MANIFEST).read_text() == json.dumps(expected, indent=2) + "\n"
    assert manifests.verify(out) == [] and "stale.txt" in listed and "run.rrd" in listed


def test_atomic_writes_make_the_folder_leave_no_temporary_files_and_keep_the_usual_permissions(tmp_path):
    target = tmp_path / "a" / "b" / "f.json"
    atomic_files.atomic_write_bytes(target, b"one")
    atomic_files.atomic_write_chunks(target, [b"t", b"", b"wo"])
    assert target.read_bytes() == b"two"
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask
    (target.parent / f".f.json.{os.getpid()}-999999.tmp").write_text("a killed writer's")   # not in the way

    def failing():
        yield b"half"
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError):
        atomic_files.atomic_write_chunks(target, failing())
    assert target.read_bytes() == b"two"
    assert sorted(p.name for p in target.parent.iterdir()) == [f".f.json.{os.getpid()}-999999.tmp", "f.json"]
