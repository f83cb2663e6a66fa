"""A closed-loop run's files: ``trajectory.csv``, ``metrics.json`` and ``run.rrd`` (contracts.md).

Every file is written atomically (temp name, then rename), so a folder never holds half a file. A run
of a study also gets its own ``manifest.json`` with the run's `run_key`, written last; `load_run`
reads such a run back (for a resumed study) only when that manifest is complete and the key matches.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from auv_mj.io import outputs
from auv_mj.io import recording
from auv_mj.loop.simulation import LOG_COLUMNS, RunResult

__all__ = ["write_run", "load_run", "run_key", "run_recording", "TRAJECTORY_COLUMNS"]

#: trajectory.csv columns: the contract's base and closed-loop columns first, then extras
TRAJECTORY_COLUMNS = LOG_COLUMNS


def run_recording(result: RunResult, recording_id: str, decimate: int = 1) -> recording.RunRecording:
    """The Rerun recording of a logged run (every `decimate`-th control update)."""
    log = result.log
    if log is None:
        raise ValueError("the run was simulated without a log (record=False)")
    s = result.scenario
    sl = slice(None, None, max(int(decimate), 1))
    c = {k: v[sl] for k, v in log.items()}
    t = c["t"]
    rec = recording.RunRecording(recording_id)
    rec.reference_path(s.make_path().sample(ds=1.0))
    rec.vehicle(t, c["x"], c["y"], c["psi"], s.vehicle_params().semi_axes)
    rec.target(t, c["x_t"], c["y_t"])
    rec.series("path_errors", t, {"x_e": c["x_e"], "y_e": c["y_e"]})
    rec.series("heading", t, {"psi": c["psi"], "psi_d": c["psi_d"]})
    rec.series("speed", t, {"u": c["u"], "u_d": c["u_d"], "v": c["v"]})
    rec.series("thrust", t, {"thrust_port": c["thrust_port"], "thrust_stbd": c["thrust_stbd"]})
    rec.series("yaw_moment", t, {"N": c["N"], "N_applied": c["N_applied"]})
    if np.isfinite(c["sigma"]).any():
        rec.series("sigma", t, {"sigma": c["sigma"]})
    return rec


#: metrics.json keys that identify the run rather than measure it (see RunResult.metrics_document)
_IDENTITY = ("scenario", "controller", "plant", "seed", "status", "diverged_at", "reason", "duration", "dt",
             "control_period", "config")


def run_key(scenario, plant: str, record: bool, decimate: int = 1) -> str:
    """The identity of a run's results: resolved configuration, plant, what is logged, auv-mj version."""
    return outputs.content_key({"config": scenario.to_dict(), "plant": plant, "record": bool(record),
                                "decimate": int(decimate), "auv_mj": outputs.versions()["auv-mj"]})


def load_run(folder: Path, scenario, plant: str, key: str) -> RunResult | None:
    """The `RunResult` stored in `folder` if its manifest is complete for `key`, else None."""
    import json

    folder = Path(folder)
    if outputs.complete_manifest(folder, key) is None:
        return None
    try:
        doc = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
        log = outputs.read_csv(folder / "trajectory.csv") if (folder / "trajectory.csv").is_file() else None
    except (OSError, ValueError):
        return None
    metrics = {k: v for k, v in doc.items() if k not in _IDENTITY}
    return RunResult(scenario, plant, doc["status"], metrics, log, doc.get("diverged_at"), doc.get("reason", ""))


def write_run(result: RunResult, out: Path, *, recording_id: str | None = None, rrd: bool = True,
              decimate: int = 1, key: str | None = None) -> Path:
    """Write the run's ``trajectory.csv``, ``metrics.json`` and (if `rrd`) ``run.rrd`` into `out`;
    with `key` (a run of a study), then the folder's ``manifest.json`` that marks it complete."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if key is not None:
        (out / outputs.MANIFEST).unlink(missing_ok=True)
    if result.log is not None:
        outputs.write_csv(out / "trajectory.csv", {k: result.log[k] for k in TRAJECTORY_COLUMNS})
    outputs.write_json(out / "metrics.json", result.metrics_document())
    if rrd and result.log is not None:
        s = result.scenario
        rid = recording_id or f"{s.name}-{s.controller.name}-{result.plant}-seed{s.seed}"
        run_recording(result, rid, decimate).save(out / "run.rrd")
    if key is not None:
        s = result.scenario
        outputs.write_manifest(out, key=key, scenario=s.name, controller=s.controller.name, seed=s.seed,
                               plant=result.plant)
    return out
