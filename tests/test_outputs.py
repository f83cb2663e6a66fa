"""Output folders: manifest, verify, --overwrite, the writer's lock, kill and resume."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from auv_mj import cli
from auv_mj.io import atomic_files, manifests
from auv_mj.io.folder_lock import LOCK
from auv_mj.io.manifests import INCOMPLETE, MANIFEST
from auv_mj.io.outputs import OutputFolder

FAST = ["--duration", "5", "--plant", "analytic"]


def _spawn(*args):
    return subprocess.Popen([sys.executable, "-m", "auv_mj.cli", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


def _wait_for(pred, timeout=120.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if pred():
            return True
        time.sleep(0.02)
    return False


def test_manifest_lists_every_file_and_verify_detects_changes(tmp_path, capsys):
    out = tmp_path / "r"
    assert cli.main(["run", "circle", *FAST, "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["trajectory.csv", "metrics.json", "trajectory.csv.schema.json", "metrics.json.schema.json",
                            "run.rrd", MANIFEST])   # no marker, no lock left
    doc = json.loads((out / MANIFEST).read_text())
    assert doc["status"] == "complete" and doc["argv"][1:3] == ["run", "circle"]
    assert doc["command"].startswith("auv-mj run circle") and doc["wall_s"] > 0
    assert set(doc["versions"]) >= {"auv-mj", "python", "mujoco", "numpy"}
    import hashlib

    for f in doc["files"]:
        data = (out / f["path"]).read_bytes()
        assert f["size"] == len(data) and f["sha256"] == hashlib.sha256(data).hexdigest()
    assert {f["path"] for f in doc["files"]} == {"trajectory.csv", "metrics.json", "run.rrd",
                                                 "trajectory.csv.schema.json", "metrics.json.schema.json"}
    capsys.readouterr()
    assert cli.main(["verify", str(out)]) == 0
    assert "complete (5 files" in capsys.readouterr().out
    # one changed byte, same size: only the hash can tell
    raw = bytearray((out / "metrics.json").read_bytes())
    raw[-3] = ord("7") if raw[-3] != ord("7") else ord("8")
    (out / "metrics.json").write_bytes(bytes(raw))
    assert cli.main(["verify", "--quick", str(out)]) == 0
    assert cli.main(["verify", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "metrics.json was modified" in err[0]
    (out / "run.rrd").unlink()
    (out / "extra.txt").write_text("x")
    assert cli.main(["verify", str(out)]) == 1
    err = capsys.readouterr().err
    assert "run.rrd is missing" in err and "not in the manifest, e.g. extra.txt" in err


def test_the_manifest_written_file_by_file_is_write_json_of_the_sorted_listing(tmp_path):
    """`write_manifest` streams its entries; the file is still `write_json`'s text of the document
    with every file in ``sorted(rglob)`` order (bookkeeping, temporary files and links to folders
    left out), and of an empty folder."""
    import hashlib

    (tmp_path / "e").mkdir()
    d = tmp_path / "d"
    for rel in ("b.txt", "a/z.json", "a/b/c.csv", "a.txt", "a b/x", ".x.json.123.tmp", INCOMPLETE, "runs/.keep"):
        (d / rel).parent.mkdir(parents=True, exist_ok=True)
        (d / rel).write_text(rel * 3)
    (d / "link").symlink_to(d / "a", target_is_directory=True)
    for folder, fields in ((d, {"command": "auv-mj x", "wall_s": float("inf"), "where": d}), (tmp_path / "e", {})):
        manifests.write_manifest(folder, **fields)
        listed = [p for p in sorted(folder.rglob("*")) if p.is_file() and p.name not in (MANIFEST, INCOMPLETE)
                  and not p.name.endswith(".tmp")]
        doc = {"manifest_version": manifests.MANIFEST_VERSION, "status": "complete", **fields,
               "files": [{"path": p.relative_to(folder).as_posix(), "size": p.stat().st_size,
                          "sha256": hashlib.sha256(p.read_bytes()).hexdigest()} for p in listed]}
        text = json.dumps(atomic_files.to_jsonable(doc), indent=2, allow_nan=True) + "\n"
        assert (folder / MANIFEST).read_text() == text
    assert [f["path"] for f in json.loads((d / MANIFEST).read_text())["files"]] == [   # component-wise order
        "a/b/c.csv", "a/z.json", "a b/x", "a.txt", "b.txt", "runs/.keep"]
    (d / INCOMPLETE).unlink()
    assert manifests.verify(d) == []


def test_existing_folder_is_refused_and_overwrite_replaces_it(tmp_path, capsys):
    out = tmp_path / "r"
    assert cli.main(["run", "circle", *FAST, "--seed", "1", "--out", str(out)]) == 0
    first = (out / "metrics.json").read_bytes()
    (out / "stale.txt").write_text("from an older run")
    assert cli.main(["run", "circle", *FAST, "--seed", "2", "--out", str(out)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert (out / "metrics.json").read_bytes() == first          # untouched
    assert cli.main(["run", "circle", *FAST, "--seed", "2", "--overwrite", "--out", str(out)]) == 0
    assert not (out / "stale.txt").exists()                      # nothing of the old run is mixed in
    assert json.loads((out / "metrics.json").read_text())["seed"] == 2
    assert manifests.verify(out) == []


def test_default_folders_are_unique_and_rejected_commands_create_none(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "circle", *FAST]) == 0
    assert cli.main(["run", "circle", *FAST]) == 0
    folders = sorted((tmp_path / "runs").iterdir())
    assert len(folders) == 2 and all(manifests.verify(f) == [] for f in folders)
    assert cli.main(["run", "circle", *FAST, "--controller", "nope"]) == 2
    assert cli.main(["run", "circle", "--duration", "0.01", "--out", str(tmp_path / "a" / "b")]) == 2
    assert sorted((tmp_path / "runs").iterdir()) == folders and not (tmp_path / "a").exists()


def test_a_failure_inside_the_folder_leaves_it_marked_incomplete(tmp_path):
    out = tmp_path / "deep" / "r"
    folder = OutputFolder(out, command=["auv-mj", "test"])
    with pytest.raises(RuntimeError):
        with folder.open() as path:
            atomic_files.write_json(path / "part.json", {"a": 1})
            raise RuntimeError("crash half-way")
    marker = json.loads((out / INCOMPLETE).read_text())
    assert marker["status"] == "failed (RuntimeError)" and marker["pid"] == os.getpid()
    assert not (out / MANIFEST).exists() and not (out / LOCK).exists()
    assert manifests.verify(out)[0].startswith("incomplete")
    # nothing written: the folders it made are removed again
    empty = tmp_path / "x" / "y"
    with pytest.raises(KeyboardInterrupt):
        with OutputFolder(empty).open():
            raise KeyboardInterrupt
    assert not (tmp_path / "x").exists()


def test_a_second_writer_is_refused_and_a_killed_writer_leaves_an_incomplete_folder(tmp_path, capsys):
    out = tmp_path / "busy"
    proc = _spawn("run", "paper-ellipse", "--duration", "20000", "--out", str(out))
    try:
        assert _wait_for(lambda: (out / INCOMPLETE).exists()), proc.stderr.read() if proc.poll() and proc.stderr else ""
        for argv in (["run", "circle", *FAST, "--out", str(out)],
                     ["run", "circle", *FAST, "--overwrite", "--out", str(out)],
                     ["tune", "circle", "--controller", "pd", "--resume", "--out", str(out)]):
            assert cli.main(argv) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1 and f"another auv-mj command (pid {proc.pid}) is writing" in err[0], err
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert (out / INCOMPLETE).exists() and not (out / MANIFEST).exists()
    assert cli.main(["verify", str(out)]) == 1
    assert "incomplete: left unfinished by 'auv-mj run paper-ellipse" in capsys.readouterr().err
    # the dead writer's lock is gone with it: the folder can be replaced
    assert cli.main(["run", "circle", *FAST, "--overwrite", "--out", str(out)]) == 0
    assert manifests.verify(out) == []


def test_a_killed_study_resumes_skipping_complete_runs(tmp_path, capsys):
    args = ["compare", "circle", "--controllers", "pd,smc", "--seeds", "2", "--duration", "30", "--executor", "serial"]
    ref = tmp_path / "ref"
    assert cli.main([*args, "--out", str(ref)]) == 0
    out = tmp_path / "killed"
    proc = _spawn(*args, "--out", str(out))
    done = lambda: list((out / "runs").rglob(MANIFEST)) if (out / "runs").exists() else []  # noqa: E731
    try:
        assert _wait_for(lambda: len(done()) >= 1)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    kept = {p.parent: p.stat().st_mtime_ns for p in done()}
    assert (out / INCOMPLETE).exists() and not (out / "table.csv").exists()
    capsys.readouterr()
    assert cli.main([*args, "--out", str(out)]) == 2                # not without --resume
    assert "pass --resume" in capsys.readouterr().err
    assert cli.main([*args, "--resume", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"resumed: {len(kept)} of 4 runs were complete and kept" in printed
    for folder, mtime in kept.items():                              # read back, not rewritten
        assert (folder / MANIFEST).stat().st_mtime_ns == mtime
    assert (out / "table.csv").read_bytes() == (ref / "table.csv").read_bytes()
    for f in ("metrics.json", "trajectory.csv"):
        for run in (ref / "runs").rglob(f):
            assert (out / run.relative_to(ref)).read_bytes() == run.read_bytes()
    assert manifests.verify(out) == []
    # another configuration is refused (it would leave a mixture of both that verify calls complete)
    assert cli.main([*args[:-4], "--duration", "20", "--executor", "serial", "--resume", "--out", str(out)]) == 2
    assert "other options (--duration 30.0 there, 20.0 here)" in capsys.readouterr().err
    assert manifests.verify(out) == []


def test_out_under_proc_and_files_are_refused_before_any_simulation(tmp_path):
    (tmp_path / "f").write_text("x")
    for out in ("/proc/auv-mj", str(tmp_path / "f"), str(tmp_path / "f" / "x")):
        t0 = time.perf_counter()
        with pytest.raises(Exception) as info:
            OutputFolder(out)
        assert type(info.value).__name__ == "ConfigError" and out in str(info.value)
        assert time.perf_counter() - t0 < 1.0


def test_view_warns_about_a_recording_in_an_incomplete_folder(tmp_path, monkeypatch, capsys):
    rrd = tmp_path / "study" / "runs" / "a" / "run.rrd"
    rrd.parent.mkdir(parents=True)
    rrd.write_bytes(b"")
    (tmp_path / "study" / INCOMPLETE).write_text("{}")
    calls = []
    class Viewer:   # stands in for the rerun process (cli._wait_viewer waits for it)
        pid = 2**31 - 1

        def __init__(self, cmd, **_):
            calls.append(cmd)

        def wait(self, timeout=None):
            return 0

        def poll(self):
            return 0

    monkeypatch.setattr(subprocess, "Popen", Viewer)
    monkeypatch.setenv("DISPLAY", ":0")
    assert cli.main(["view", str(rrd)]) == 0 and calls and calls[0][-1] == str(rrd)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("auv-mj: warning:") and "is incomplete" in err[0]


@pytest.mark.slow
def test_a_killed_reproduce_quick_resumes_to_the_uninterrupted_tables(tmp_path, capsys):
    ref = tmp_path / "ref"
    assert cli.main(["reproduce", "--quick", "--out", str(ref)]) == 0
    out = tmp_path / "killed"
    proc = _spawn("reproduce", "--quick", "--out", str(out))
    try:
        assert _wait_for(lambda: (out / "runs").exists() and len(list((out / "runs").rglob(MANIFEST))) >= 4, 300)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    # kept: every finished run but the robust study's band-only ones (seeds 1.. of --quick's logged seeds),
    # whose logs are in memory only, so a resumed study simulates them again
    kept = sum(not (p.relative_to(out / "runs").parts[0] == "robust" and p.parent.name != "seed0")
               for p in (out / "runs").rglob(MANIFEST))
    assert (out / INCOMPLETE).exists() and cli.main(["verify", str(out)]) == 1
    capsys.readouterr()
    assert cli.main(["reproduce", "--quick", "--resume", "--out", str(out)]) == 0
    assert f"resumed: {kept} of " in capsys.readouterr().out
    for f in ("table.csv", "stats.csv", "comparisons.csv", "ranking.json"):
        assert (out / f).read_bytes() == (ref / f).read_bytes(), f
    assert manifests.verify(out) == []


def test_forked_workers_do_not_keep_a_killed_commands_lock(tmp_path):
    out = tmp_path / "o"
    script = ("import os, signal, sys, time\n"
              "from auv_mj.io.outputs import OutputFolder\n"
              f"with OutputFolder({str(out)!r}).open():\n"
              "    pid = os.fork()\n"
              "    if pid == 0:\n"
              "        time.sleep(30); os._exit(0)\n"          # a worker that outlives its parent
              "    print(pid, flush=True)\n"
              "    os.kill(os.getpid(), signal.SIGKILL)\n")
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    worker = int(proc.stdout.readline())
    proc.wait()
    try:
        assert (out / LOCK).exists() and (out / INCOMPLETE).exists()
        folder = OutputFolder(out, overwrite=True)            # not "another auv-mj command is writing"
        with folder.open() as path:
            atomic_files.write_json(path / "x.json", {})
        assert manifests.verify(out) == []
    finally:
        os.kill(worker, signal.SIGKILL)
