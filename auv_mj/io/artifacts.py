"""A closed-loop run's files: ``trajectory.csv``, ``metrics.json`` and ``run.rrd`` (columns and keys: README.md),
and the combined recording of a study (``combined.rrd``: every controller on one map and in each plot).

Every file is written atomically (temp name, then rename), so a folder never holds half a file. A run
of a study also gets its own ``manifest.json`` with the run's `run_key`, written last; `load_run`
reads such a run back (for a resumed study) only when that manifest is complete and the key matches.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from auv_mj.io import atomic_files, manifests, recording, schema
from auv_mj.loop.simulation import LOG_COLUMNS, RunResult

__all__ = ["write_run", "write_trajectory", "write_metrics", "write_metrics_schema",
           "load_run", "run_key", "run_recording", "run_recording_id", "write_combined",
           "combined_recording", "TRAJECTORY_COLUMNS", "LOG_UNITS"]

#: trajectory.csv columns: the contract's base and closed-loop columns first, then extras
TRAJECTORY_COLUMNS = LOG_COLUMNS

#: unit of each logged quantity (declared once, with its meaning, in `auv_mj.io.schema.COLUMNS`); every
#: recorded series name carries it
LOG_UNITS = schema.UNITS


def write_trajectory(out: Path, columns, *, dt: float | None = None, source: str = "auv-mj run") -> Path:
    """``trajectory.csv`` (the given columns, in order, then ``psi_wrapped``: the heading in (-pi, pi],
    appended so that every other column keeps its place; ``psi`` itself stays continuous) and
    ``trajectory.csv.schema.json`` beside it (units, meanings, the sample period read off the time
    column, the physics step `dt`)."""
    return _write_files(Path(out), _trajectory_files(columns, dt, source), {})[0]


def _trajectory_files(columns, dt: float | None, source: str) -> dict[str, bytes]:
    """`write_trajectory`'s files: name -> contents."""
    cols = dict(columns)
    if "psi" in cols and "psi_wrapped" not in cols:
        cols["psi_wrapped"] = _wrap(cols["psi"])
    t = np.asarray(cols.get("t", ()), float)
    period = round(float(np.median(np.diff(t))), 9) if t.size > 1 else None
    return {"trajectory.csv": atomic_files.csv_bytes(cols),
            "trajectory.csv" + schema.SCHEMA_SUFFIX: _trajectory_schema_bytes(tuple(cols), period, dt, source)}


def _write_files(out: Path, files: dict[str, bytes], written: dict[str, bytes]) -> list[Path]:
    """Write `files` (name -> contents) into `out`, each atomically, noting them in `written`."""
    written.update(files)
    return [atomic_files.atomic_write_bytes(out / name, data) for name, data in files.items()]


def write_metrics_schema(out: Path, doc: dict, source: str = "auv-mj run") -> Path:
    """``metrics.json.schema.json`` for the metrics document `doc` (every key with its unit)."""
    return atomic_files.atomic_write_bytes(Path(out) / ("metrics.json" + schema.SCHEMA_SUFFIX),
                                           metrics_schema_bytes(doc, source))


# The schemas of a study's runs are the same document run after run (the same keys, the same
# columns): their bytes are made once per structure and reused (the same bytes as writing
# ``schema.metrics_schema(doc)`` / ``schema.trajectory_schema(...)`` with `write_json`, tested).
_SCHEMA_BYTES: dict[tuple, bytes] = {}


def _cached(key: tuple, make) -> bytes:
    hit = _SCHEMA_BYTES.get(key)
    if hit is None:
        if len(_SCHEMA_BYTES) >= 256:
            _SCHEMA_BYTES.clear()
        hit = _SCHEMA_BYTES[key] = (atomic_files.json_text(make()) + "\n").encode()
    return hit


def _shape(doc: Mapping, decl: Mapping) -> tuple:
    """What `schema.metrics_schema` reads of `doc`: its keys in order, with the nested shape of each
    value that is a mapping where the declaration is one too (the other values do not enter)."""
    return tuple((k, _shape(v, d)) if isinstance(d := decl.get(k), Mapping) and isinstance(v, Mapping) else k
                 for k, v in doc.items())


def metrics_schema_bytes(doc: Mapping, source: str = "auv-mj run") -> bytes:
    """``metrics.json.schema.json`` of the metrics document `doc`, as bytes (cached by `_shape`)."""
    return _cached(("metrics", source, _shape(doc, schema.METRICS)), lambda: schema.metrics_schema(doc, source))


def _trajectory_schema_bytes(columns: tuple, period: float | None, dt: float | None, source: str) -> bytes:
    return _cached(("trajectory", columns, period, dt, source),
                   lambda: schema.trajectory_schema(list(columns), sample_period=period, dt=dt, source=source))


def write_metrics(out: Path, doc: dict, source: str = "auv-mj run") -> Path:
    """``metrics.json`` and ``metrics.json.schema.json`` beside it."""
    path = atomic_files.write_json(Path(out) / "metrics.json", doc)
    write_metrics_schema(out, doc, source)
    return path


def vehicle_config(params) -> dict:
    """The vehicle parameters that determine a run (without the file they were read from)."""
    d = dataclasses.asdict(params)
    d.pop("source", None)
    return d


def run_recording_id(result: RunResult, decimate: int = 1) -> str:
    """Recording id of a run: a hash of its resolved configuration (with the seed), the resolved vehicle
    parameters, the plant, the decimation and the auv-mj version (:func:`recording.recording_id`)."""
    s = result.scenario
    return recording.recording_id("run", {"scenario": s.to_dict(), "vehicle": vehicle_config(s.vehicle_params()),
                                          "plant": result.plant, "decimate": max(int(decimate), 1)})


def _name(result: RunResult) -> str:
    s = result.scenario
    return f"{s.name} / {s.controller.name} / {result.plant} / seed {s.seed}"


def _wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-pi, pi] (docs/conventions.md)."""
    return np.pi - np.mod(np.pi - np.asarray(a, float), 2.0 * np.pi)


def run_recording(result: RunResult, recording_id: str | None = None, decimate: int = 1) -> recording.RunRecording:
    """The Rerun recording of a logged run (every `decimate`-th control update)."""
    log = result.log
    if log is None:
        raise ValueError("the run was simulated without a log (record=False)")
    s = result.scenario
    sl = slice(None, None, max(int(decimate), 1))
    c = {k: v[sl] for k, v in log.items()}
    t = c["t"]
    params = s.vehicle_params()
    rec = recording.RunRecording(recording_id or run_recording_id(result, decimate), _name(result))
    path = s.make_path()
    rec.reference_path(path.sample(ds=1.0))
    if getattr(path, "turns", None) is not None:   # a survey path of legs: draw the plan too
        turns = [path.evaluate(np.linspace(a, b, max(int((b - a) / 0.5), 2) + 1)).position for a, b in path.turn_s]  # pyright: ignore[reportAttributeAccessIssue]
        rec.survey(path.points, turns, path.closed)  # pyright: ignore[reportAttributeAccessIssue]
    rec.vehicle(t, c["x"], c["y"], c["psi"], params.semi_axes)
    rec.thrusters(t, c["thrust_port"], c["thrust_stbd"], params.lever_arm, params.thruster_x, params.thrust_max)
    rec.target(t, c["x_t"], c["y_t"])
    u = LOG_UNITS
    tracking, control, internals, env = "tracking", "control", "controller internals", "environment"
    rec.series("path_errors", t, {"x_e": c["x_e"], "y_e": c["y_e"]}, u, tracking)
    rec.series("heading", t, {"psi": c["psi"], "psi_d": c["psi_d"]}, u, tracking)
    rec.series("speed", t, {"u": c["u"], "u_d": c["u_d"], "v": c["v"]}, u, tracking)
    rec.series("yaw_rate", t, {"r": c["r"], "r_d": c["r_d"]}, u, tracking)
    rec.series("yaw_moment", t, {"N": c["N"], "N_applied": c["N_applied"]}, u, control)
    rec.series("thrust", t, {"thrust_port": c["thrust_port"], "thrust_stbd": c["thrust_stbd"]}, u, control)
    rec.series("saturation", t, {"saturated": c["saturated"]}, u, control)
    rec.series("surge_integral", t, {"int_e_u": c["int_e_u"]}, u, control)
    # controller internals (all in trajectory.csv too): the heading law's error and sliding variable, then
    # its states (the columns the running law fills; NaN ones, e.g. PD's, are left out)
    rec.series("heading_error", t, {"e_psi": c["e_psi"]}, u, internals)
    if np.isfinite(c["sigma"]).any():
        rec.series("sigma", t, {"sigma": c["sigma"]}, u, internals)
    for group, cols in _INTERNALS.items():
        shown = {k: c[k] for k in cols if k in c and np.isfinite(c[k]).any()}
        if shown:
            rec.series(group, t, shown, u, internals)
    rec.series("disturbance", t, {"tau_x": c["tau_x"], "tau_y": c["tau_y"], "tau_n": c["tau_n"]}, u, env)
    rec.series("current", t, {"current_x": c["current_x"], "current_y": c["current_y"]}, u, env)
    if np.isfinite(c.get("nees", np.array([np.nan]))).any():   # the navigation filter ran
        _estimate(rec, c, u)
    # run-level facts as recording properties: the gains, the metrics, the run's random draws
    rec.properties("gains", {"controller": s.controller.name, **dict(s.controller.gains)})
    rec.properties("metrics", {"status": result.status, **result.metrics})
    if result.draws:
        rec.properties("draws", result.draws)
    return rec


#: the heading law's states in the recording (auv_mj.controllers.base.LAW_LOG): plot group -> columns, one
#: unit per group
_INTERNALS = {"heading_integral": ("int_e_psi",),
              "uncertainty_estimates": ("sta_w", "tau_hat"), "adaptive_gain": ("adaptive_gain",)}


def _estimate(rec: recording.RunRecording, c: dict, u: dict) -> None:
    """The filter's estimate track with its covariance ellipse at each fix, the position error
    against its 1-sigma, and the fixes' innovations (NIS) (docs/model.md §8.6)."""
    t = c["t"]
    cov = np.empty((len(t), 2, 2))
    cov[:, 0, 0], cov[:, 1, 1] = c["x_hat_sd"] ** 2, c["y_hat_sd"] ** 2
    cov[:, 0, 1] = cov[:, 1, 0] = c["xy_hat_cov"]
    rec.estimate(t, c["x_hat"], c["y_hat"], cov, np.column_stack([c["fix_x"], c["fix_y"]]), c["fix_rejected"])
    err = np.hypot(c["x"] - c["x_hat"], c["y"] - c["y_hat"])
    rec.series("navigation_error", t, {"position_error": err, "x_hat_sd": c["x_hat_sd"], "y_hat_sd": c["y_hat_sd"]},
               u, "navigation")
    at = np.isfinite(c["fix_nis"])
    if at.any():
        rec.series("fix_innovation", t[at], {"fix_nis": c["fix_nis"][at]}, u, "navigation", points=True)


#: metrics.json keys that identify the run rather than measure it (see RunResult.metrics_document)
_IDENTITY = ("scenario", "controller", "plant", "seed", "status", "diverged_at", "reason", "duration", "dt",
             "control_period", "config")


def run_key(scenario, plant: str, record: bool, decimate: int = 1) -> str:
    """The identity of a run's results: resolved configuration, plant, what is logged, auv-mj version."""
    text = json.dumps({"config": _CONFIG, "plant": plant, "record": bool(record), "decimate": int(decimate),
                       "auv_mj": manifests.versions()["auv-mj"]}, sort_keys=True, separators=(",", ":"),
                      allow_nan=True)
    text = text.replace(_CONFIG_JSON, _config_texts(scenario)[1], 1)
    return hashlib.sha256(text.encode()).hexdigest()


# The configuration of a study's runs differs between the seeds of one cell only in `seed` (the
# scenarios are ``dataclasses.replace(base, seed=k)`` of one base, sharing its field objects), so its
# JSON is made once per cell with a placeholder for the seed and then only the seed is substituted:
# the text is the same, byte for byte, as dumping each run's ``Scenario.to_dict()`` (tested), at a
# fraction of the cost (a study writes thousands of runs).
_SEED, _CONFIG = "\x00seed\x00", "\x00config\x00"
_CONFIG_JSON, _SEED_JSON = json.dumps(_CONFIG), json.dumps(_SEED)
_LAST: list = [None, None]
_TEXTS: OrderedDict[tuple, tuple] = OrderedDict()


def _config_texts(scenario) -> tuple[str, str]:
    """(indented text as nested in metrics.json, canonical compact text with sorted keys) of the
    scenario's ``to_dict()`` (the last scenario's kept: a run asks for its key, then its metrics)."""
    if _LAST[0] is scenario:
        return _LAST[1]
    names = [f.name for f in dataclasses.fields(scenario) if f.name != "seed"]
    key = tuple(id(getattr(scenario, n)) for n in names)
    hit = _TEXTS.get(key)
    if hit is None or any(getattr(hit[0], n) is not getattr(scenario, n) for n in names):
        d = atomic_files.to_jsonable(scenario.to_dict())
        d["seed"] = _SEED
        pretty = json.dumps(d, indent=2, allow_nan=True).replace("\n", "\n  ")
        compact = json.dumps(d, sort_keys=True, separators=(",", ":"), allow_nan=True)
        hit = (scenario, pretty, compact)
        _TEXTS[key] = hit
        if len(_TEXTS) > 512:
            _TEXTS.popitem(last=False)
    seed = str(int(scenario.seed))   # (json.dumps of an int)
    texts = (hit[1].replace(_SEED_JSON, seed, 1), hit[2].replace(_SEED_JSON, seed, 1))
    _LAST[:] = [scenario, texts]   # (a frozen dataclass: the same object, the same texts)
    return texts


def metrics_text(result: RunResult) -> str:
    """``metrics.json`` of a run (``RunResult.metrics_document`` as indented JSON)."""
    return _metrics_text(result, result.metrics_document(config=_CONFIG))


def _metrics_text(result: RunResult, doc: dict) -> str:
    """`metrics_text` from the run's ``metrics_document(config=_CONFIG)``."""
    return atomic_files.json_text(doc).replace(_CONFIG_JSON, _config_texts(result.scenario)[0], 1) + "\n"


def load_run(folder: Path, scenario, plant: str, key: str) -> RunResult | None:
    """The `RunResult` stored in `folder` if its manifest is complete for `key`, else None."""
    import json

    folder = Path(folder)
    if manifests.complete_manifest(folder, key) is None:
        return None
    try:
        doc = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
        log = atomic_files.read_csv(folder / "trajectory.csv") if (folder / "trajectory.csv").is_file() else None
    except (OSError, ValueError):
        return None
    metrics = {k: v for k, v in doc.items() if k not in _IDENTITY}
    metrics.pop("draws", None)
    return RunResult(scenario, plant, doc["status"], metrics, log, doc.get("diverged_at"), doc.get("reason", ""),
                     doc.get("draws"))


def write_run(result: RunResult, out: Path, *, recording_id: str | None = None, rrd: bool = True,
              decimate: int = 1, key: str | None = None) -> Path:
    """Write the run's ``trajectory.csv``, ``metrics.json`` and (if `rrd`) ``run.rrd`` into `out`;
    with `key` (a run of a study), then the folder's ``manifest.json`` that marks it complete."""
    out = Path(out)
    try:
        os.mkdir(out)   # a new folder (a study's run): no manifest to remove
    except FileExistsError:
        if key is not None:
            (out / manifests.MANIFEST).unlink(missing_ok=True)
    except FileNotFoundError:
        out.mkdir(parents=True, exist_ok=True)
    written: dict[str, bytes] = {}   # what the manifest lists, hashed from memory
    if result.log is not None:
        _write_files(out, _trajectory_files({k: result.log[k] for k in TRAJECTORY_COLUMNS}, result.scenario.dt,
                                            "auv-mj run"), written)
    doc = result.metrics_document(config=_CONFIG)
    _write_files(out, {"metrics.json": _metrics_text(result, doc).encode(),
                       "metrics.json" + schema.SCHEMA_SUFFIX: metrics_schema_bytes(doc)}, written)
    if rrd and result.log is not None:
        _write_files(out, {"run.rrd": run_recording(result, recording_id, decimate).to_bytes()}, written)
    if key is not None:
        s = result.scenario
        manifests.write_manifest(out, written, key=key, scenario=s.name, controller=s.controller.name, seed=s.seed,
                                 plant=result.plant)
    return out


def combined_recording(results: Sequence[RunResult], decimate: int = 1) -> recording.ComparisonRecording | None:
    """One recording of a study's logged runs: per scenario, every controller on one map and in each
    plot (cross-track, along-track and heading error, surge speed, yaw moment), one colour per controller.

    Of several logged seeds of one (scenario, controller) pair, the lowest seed is shown. Returns None
    when no run has a log.
    """
    first: dict[tuple[str, str], RunResult] = {}
    for r in results:
        if r.log is None:
            continue
        key = (r.scenario.name, r.scenario.controller.name)
        if key not in first or r.scenario.seed < first[key].scenario.seed:
            first[key] = r
    if not first:
        return None
    sl = slice(None, None, max(int(decimate), 1))
    runs, ids = [], []
    for r in first.values():
        c = {k: v[sl] for k, v in r.log.items()}  # pyright: ignore[reportOptionalMemberAccess]
        s = r.scenario
        runs.append(recording.ComparedRun(
            scenario=s.name, controller=s.controller.name, path_xy=s.make_path().sample(ds=1.0), t=c["t"],
            x=c["x"], y=c["y"], psi=c["psi"], semi_axes=tuple(s.vehicle_params().semi_axes),
            signals={"y_e": c["y_e"], "x_e": c["x_e"], "e_psi": _wrap(c["psi"] - c["psi_d"]), "u": c["u"],
                     "N": c["N"]}))
        ids.append(run_recording_id(r, decimate))
    rid = recording.recording_id("comparison", {"runs": ids})
    scen = sorted({r.scenario for r in runs})
    name = f"comparison: {', '.join(scen)} ({len(runs)} runs)"
    return recording.ComparisonRecording(runs, rid, name)


def write_combined(results: Sequence[RunResult], out: Path, decimate: int = 1) -> Path | None:
    """Write ``combined.rrd`` (see :func:`combined_recording`) into `out`; None when no run was logged."""
    rec = combined_recording(results, decimate)
    return None if rec is None else rec.save(Path(out) / "combined.rrd")
