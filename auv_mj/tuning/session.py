"""A tuning session: optimiser + problem + checkpoint, as run by ``auv-mj tune``.

Every iteration evaluates the whole population in one batched call (`TuningProblem.evaluate`)
through one worker pool started once for the session, tells the optimiser, and writes
``checkpoint.json`` atomically: the optimiser's full state (its random generator included), the
problem's identity and hash (`problem_hash`: description, optimiser settings, resolved scenarios),
the iteration history and a SHA-256 of the whole. ``--resume`` validates it against `SCHEMA`, the
version, the digest and the problem (exit 2 naming ``checkpoint.json`` and what differs), reloads it
and continues; because the optimiser's state is exact and the cost is deterministic, the resumed
session ends with exactly the result of an uninterrupted one, whether it was stopped by Ctrl-C or
killed with SIGKILL (a checkpoint is either the previous one or the new one, never half).

Outputs: ``best.toml`` (the tuned gains in scenario-file form, plus the command), ``history.csv``
(per iteration: best cost, population statistics, evaluations, wall time) and ``convergence.png``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from auv_mj.batch.executors import running
from auv_mj.errors import ConfigError
from auv_mj.io import atomic_files, manifests
from auv_mj.tuning.optimizers import load_optimizer, make_optimizer
from auv_mj.tuning.problem import TuningProblem

__all__ = ["tune", "CHECKPOINT"]

CHECKPOINT = "checkpoint.json"
FORMAT = "auv-mj tune checkpoint"
VERSION = 2
#: the checkpoint's schema: top-level key -> JSON type(s)
SCHEMA = {"format": str, "version": int, "problem": dict, "problem_sha256": str, "meta": dict, "optimizer": dict,
          "wall_s": list, "sha256": str}


def _digest(doc: dict) -> str:
    """SHA-256 over everything in the checkpoint but the digest itself (detects damage and edits)."""
    return manifests.content_key({k: v for k, v in doc.items() if k != "sha256"})


def problem_hash(problem: TuningProblem, meta: dict) -> str:
    """The identity of a tuning: its description, the optimiser settings and the resolved scenarios
    (so an edited scenario file is a different problem even under the same name)."""
    return manifests.content_key({"problem": problem.describe(), "meta": meta,
                                "scenarios": [s.to_dict() for s in problem.base_scenarios()]})


def _write_checkpoint(out: Path, problem: TuningProblem, opt, meta: dict, walls: list[float],
                      phash: str) -> None:
    doc = {"format": FORMAT, "version": VERSION, "problem": problem.describe(), "problem_sha256": phash,
           "meta": meta, "optimizer": opt.state_dict(), "wall_s": walls}
    doc["sha256"] = _digest(doc)
    atomic_files.atomic_write_bytes(out / CHECKPOINT, json.dumps(doc, allow_nan=False).encode())


def _differences(theirs: dict, ours: dict) -> list[str]:
    out = []
    for k in [*ours, *(k for k in theirs if k not in ours)]:
        if theirs.get(k) != ours.get(k):
            out.append(f"{k} {json.dumps(theirs.get(k))} in the checkpoint, {json.dumps(ours.get(k))} here")
    return out


def _load_checkpoint(out: Path, problem: TuningProblem, meta: dict):
    """The optimiser and wall times of a valid checkpoint for this problem; else a ConfigError that
    names ``checkpoint.json`` and what is wrong or differs."""
    path = out / CHECKPOINT

    def bad(message: str):
        return ConfigError(f"--resume: {message}", source=str(path))

    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise bad("no checkpoint to resume from") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise bad(f"unreadable ({exc})") from None
    except json.JSONDecodeError as exc:
        raise bad(f"damaged: not valid JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise bad(f"damaged: expected a JSON object (got {type(doc).__name__})")
    if doc.get("version") != VERSION:
        raise bad(f"checkpoint version {doc.get('version')!r} (this auv-mj reads version {VERSION})")
    missing = [k for k in SCHEMA if k not in doc]
    unknown = [k for k in doc if k not in SCHEMA]
    if missing or unknown:
        raise bad(f"damaged: {'missing key(s) ' + ', '.join(missing) if missing else ''}"
                  f"{'; ' if missing and unknown else ''}{'unknown key(s) ' + ', '.join(unknown) if unknown else ''}")
    for k, tp in SCHEMA.items():
        if not isinstance(doc[k], tp) or isinstance(doc[k], bool):
            raise bad(f"damaged: '{k}' must be a JSON {tp.__name__.replace('dict', 'object').replace('list', 'array')}"
                      f" (got {type(doc[k]).__name__})")
    if doc["format"] != FORMAT:
        raise bad(f"not a tune checkpoint (format {doc['format']!r})")
    if doc["sha256"] != _digest(doc):
        raise bad("damaged: its content does not match its SHA-256 (edited or corrupted)")
    diff = _differences(doc["problem"], problem.describe()) + _differences(doc["meta"], meta)
    if diff:
        raise bad("written by a different tuning: " + "; ".join(diff))
    if doc["problem_sha256"] != problem_hash(problem, meta):
        raise bad("the scenarios changed since the checkpoint was written (problem hash differs)")
    try:
        opt = load_optimizer(doc["optimizer"])
    except ConfigError as exc:
        raise bad(f"damaged optimizer state ({exc})") from None
    except Exception as exc:
        raise bad(f"damaged optimizer state ({type(exc).__name__}: {exc})") from None
    if (opt.METHOD, opt.population, opt.iterations) != (meta["method"], meta["population"], meta["iterations"]):
        raise bad(f"damaged: optimizer state is {opt.METHOD}, population {opt.population}, iterations "
                  f"{opt.iterations}; the checkpoint says {meta['method']}, {meta['population']}, {meta['iterations']}")
    if np.asarray(opt.bounds, dtype=float).tolist() != np.asarray(problem.bounds, dtype=float).tolist():
        raise bad("damaged: the optimizer's bounds are not the problem's")
    walls = doc["wall_s"]
    if len(walls) != opt.iteration or not all(isinstance(w, (int, float)) and not isinstance(w, bool) and w >= 0
                                             for w in walls):
        raise bad(f"damaged: wall_s must hold {opt.iteration} non-negative numbers (one per iteration done)")
    return opt, list(walls)


def check_resumable(out: Path, problem: TuningProblem, method: str, population: int, iterations: int,
                    seed: int) -> None:
    """Raise the ConfigError of `tune(..., resume=True)` now, before any folder is touched."""
    _load_checkpoint(Path(out), problem, {"method": method, "population": population, "iterations": iterations,
                                          "seed": seed})


def tune(problem: TuningProblem, out: Path, method: str = "ssa", population: int = 30, iterations: int = 50,
         seed: int = 0, executor="local", resume: bool = False, command: str = "",
         progress=None) -> dict:
    """Run (or resume) a tuning session in `out`; returns the summary (best gains, cost, nfev)."""
    out = Path(out)
    meta = {"method": method, "population": population, "iterations": iterations, "seed": seed}
    phash = problem_hash(problem, meta)
    if resume:
        opt, walls = _load_checkpoint(out, problem, meta)
    else:
        if (out / CHECKPOINT).exists():
            raise ConfigError("a tuning checkpoint is already here; use --resume to continue it or another --out",
                              source=str(out / CHECKPOINT))
        opt = make_optimizer(method, problem.bounds, population=population, iterations=iterations, seed=seed)
        walls = []
    out.mkdir(parents=True, exist_ok=True)
    with running(executor) as pool:  # one pool for every iteration
        while not opt.done:
            t0 = time.perf_counter()
            X = opt.ask()
            costs = problem.evaluate(X, pool)
            opt.tell(costs)
            walls.append(time.perf_counter() - t0)
            _write_checkpoint(out, problem, opt, meta, walls, phash)
            if progress is not None:
                progress(opt)
        check = plant_check(problem, opt.best_x, opt.best_cost, pool) if problem.plant == "analytic" else None
    return _finish(out, problem, opt, meta, walls, command, check)


def plant_check(problem: TuningProblem, x, cost: float, pool) -> dict | None:
    """The fast path's check: the best gains found on the analytic plant, re-run on MuJoCo (the same
    scenarios and seeds): both costs and their relative difference."""
    if x is None:
        return None
    t0 = time.perf_counter()
    on_mujoco = float(dataclasses.replace(problem, plant="mujoco").evaluate(np.atleast_2d(x), pool)[0])
    return {"plant": "mujoco", "cost": on_mujoco, "cost_analytic": float(cost),
            "relative_difference": (on_mujoco - cost) / abs(cost) if cost else math.nan,
            "wall_s": time.perf_counter() - t0}


def _finish(out: Path, problem: TuningProblem, opt, meta: dict, walls: list[float], command: str,
            check: dict | None = None) -> dict:
    if opt.best_x is None:
        raise RuntimeError("no candidate had a finite cost")
    best = problem.gains(opt.best_x)
    history = opt.history
    cols = {"iteration": [h["iteration"] for h in history], "best_cost": [h["best_cost"] for h in history]}
    for k in ("min", "mean", "std", "max"):
        cols[k] = [np.nan if h[k] is None else h[k] for h in history]
    cols["n_finite"] = [h["n_finite"] for h in history]
    cols["nfev"] = [h["nfev"] for h in history]
    cols["wall_s"] = walls[: len(history)]
    atomic_files.write_csv(out / "history.csv", cols)  # pyright: ignore[reportArgumentType]
    controller = {"name": problem.controller, "gains": best["gains"]}
    if best["surge"]:
        controller["surge"] = best["surge"]
    header = (f"tuned gains of {problem.controller} ({meta['method']}, population {meta['population']}, "
              f"{meta['iterations']} iterations, seed {meta['seed']})\n"
              f"cost J = {opt.best_cost:.6g} (mean over {', '.join(problem.scenarios)} x {problem.seeds} seed(s))\n"
              f"decision variables: {', '.join(problem.params)}\n"
              f"command: {command}\n"
              f"use: auv-mj run SCENARIO --gains best.toml, or paste the table into a scenario file")
    if check is not None:
        header += (f"\nfound on the analytic plant; on MuJoCo the same gains cost J = {check['cost']:.6g} "
                   f"({100 * check['relative_difference']:+.3g} %)")
    tuning = {"cost": opt.best_cost, "nfev": opt.nfev,
              "x": dict(zip(problem.params, map(float, opt.best_x), strict=False)),
              "command": command, **meta}
    if check is not None:
        tuning["plant_check"] = check
    atomic_files.write_toml(out / "best.toml", {"controller": controller, "tuning": tuning}, header=header)
    _plot(out / "convergence.png", history, problem, meta)
    return {"best_x": opt.best_x, "best_cost": opt.best_cost, "nfev": opt.nfev, "gains": best,
            "history": history, "wall_s": float(np.sum(walls)), "plant_check": check}


def _plot(path: Path, history: list[dict], problem: TuningProblem, meta: dict) -> None:
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    it = [h["iteration"] for h in history]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogy(it, [h["best_cost"] for h in history], "k-", lw=2, label="best (food source)")
    mins = [h["min"] for h in history]
    means = [h["mean"] for h in history]
    ax.semilogy(it, [np.nan if v is None else v for v in mins], "b.", ms=4, label="population min")
    ax.semilogy(it, [np.nan if v is None else v for v in means], "c-", lw=0.8, label="population mean")
    ax.set(xlabel="iteration", ylabel="cost J",
           title=f"{meta['method']} tuning of {problem.controller} on {', '.join(problem.scenarios)}")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_files.atomic_write_bytes(path, buf.getvalue())
