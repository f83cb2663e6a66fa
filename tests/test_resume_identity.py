"""--resume refuses a folder another command or configuration wrote (exit 2, one line, nothing written)."""

from __future__ import annotations

import json

from auv_mj.cli import main
from auv_mj.io import manifests as outputs

FAST = ["--duration", "2", "--set", "dt=0.05"]


def _files(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


def test_compare_resume_into_a_run_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["run", "circle", "--controller", "pd", *FAST, "--out", str(out)]) == 0
    before = _files(out)
    capsys.readouterr()
    code = main(["compare", "circle", "--controllers", "pd", "--seeds", "1", *FAST, "--resume", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "--resume refused: the folder holds the output of 'auv-mj run', not of 'auv-mj compare'" in err[0]
    assert _files(out) == before and outputs.verify(out) == []      # untouched, still complete


def test_compare_resume_with_other_options_is_refused_and_with_the_same_is_accepted(tmp_path, capsys):
    out = tmp_path / "c"
    base = ["compare", "circle", "--controllers", "pd", *FAST, "--out", str(out)]
    assert main([*base, "--seeds", "1"]) == 0
    doc = json.loads((out / outputs.MANIFEST).read_text())
    assert doc["identity"]["command"] == "compare" and doc["identity"]["options"]["seeds"] == 1
    capsys.readouterr()
    assert main([*base, "--seeds", "2", "--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "other options (--seeds 1 there, 2 here)" in err[0]
    # the executor does not change the results: resuming elsewhere is the same computation
    assert main([*base, "--seeds", "1", "--resume", "--executor", "serial"]) == 0
    assert "resumed: 1 of 1 runs were complete" in capsys.readouterr().out
    assert outputs.verify(out) == []


def test_a_marker_left_by_another_command_is_refused(tmp_path, capsys):
    # an interrupted `run` (marker only, no manifest; a marker of an older version without identity)
    out = tmp_path / "m"
    out.mkdir()
    (out / outputs.INCOMPLETE).write_text(json.dumps({"status": "interrupted", "command": "auv-mj run circle"}))
    (out / "trajectory.csv").write_text("t\n0\n")
    code = main(["reproduce", "--smoke", "--resume", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "'auv-mj run', not of 'auv-mj reproduce'" in err[0]
