"""A tuning session: optimiser + problem + checkpoint, as run by ``auv-mj tune``.

Every iteration evaluates the whole population in one batched call (`TuningProblem.evaluate`)
through one worker pool started once for the session, tells the optimiser, and writes
``checkpoint.json`` atomically: the optimiser's full state (its random generator included), the problem's identity and the iteration history. ``--resume`` reloads
it and continues; because the optimiser's state is exact and the cost is deterministic, the
resumed session ends with exactly the result of an uninterrupted one, whether it was stopped by
Ctrl-C or killed with SIGKILL (a checkpoint is either the previous one or the new one, never half).

Outputs: ``best.toml`` (the tuned gains in scenario-file form, plus the command), ``history.csv``
(per iteration: best cost, population statistics, evaluations, wall time) and ``convergence.png``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from auv_mj.io import outputs
from auv_mj.errors import ConfigError
from auv_mj.tuning.baselines import load_optimizer, make_optimizer
from auv_mj.tuning.executors import running
from auv_mj.tuning.problem import TuningProblem

__all__ = ["tune", "CHECKPOINT"]

CHECKPOINT = "checkpoint.json"
VERSION = 1


def _write_checkpoint(out: Path, problem: TuningProblem, opt, meta: dict, walls: list[float]) -> None:
    doc = {"version": VERSION, "problem": problem.describe(), "meta": meta, "optimizer": opt.state_dict(),
           "wall_s": walls}
    outputs.atomic_write_bytes(out / CHECKPOINT, json.dumps(doc, allow_nan=False).encode())


def _load_checkpoint(out: Path, problem: TuningProblem, meta: dict):
    path = out / CHECKPOINT
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError("--resume: no checkpoint to resume from", source=str(path)) from None
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError(f"--resume: unreadable checkpoint ({exc})", source=str(path)) from None
    if doc.get("version") != VERSION:
        raise ConfigError(f"--resume: checkpoint version {doc.get('version')} (expected {VERSION})", source=str(path))
    if doc["problem"] != problem.describe() or doc["meta"] != meta:
        raise ConfigError("--resume: the checkpoint was written by a different tuning (scenarios, controller, "
                          "params, weights, optimizer, population, iterations or seed differ)", source=str(path))
    return load_optimizer(doc["optimizer"]), list(doc.get("wall_s", []))


def tune(problem: TuningProblem, out: Path, method: str = "ssa", population: int = 30, iterations: int = 50,
         seed: int = 0, executor="local", resume: bool = False, command: str = "",
         progress=None) -> dict:
    """Run (or resume) a tuning session in `out`; returns the summary (best gains, cost, nfev)."""
    out = Path(out)
    meta = {"method": method, "population": population, "iterations": iterations, "seed": seed}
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
            _write_checkpoint(out, problem, opt, meta, walls)
            if progress is not None:
                progress(opt)
    return _finish(out, problem, opt, meta, walls, command)


def _finish(out: Path, problem: TuningProblem, opt, meta: dict, walls: list[float], command: str) -> dict:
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
    outputs.write_csv(out / "history.csv", cols)
    controller = {"name": problem.controller, "gains": best["gains"]}
    if best["surge"]:
        controller["surge"] = best["surge"]
    header = (f"tuned gains of {problem.controller} ({meta['method']}, population {meta['population']}, "
              f"{meta['iterations']} iterations, seed {meta['seed']})\n"
              f"cost J = {opt.best_cost:.6g} (mean over {', '.join(problem.scenarios)} x {problem.seeds} seed(s))\n"
              f"decision variables: {', '.join(problem.params)}\n"
              f"command: {command}\n"
              f"use: auv-mj run SCENARIO --gains best.toml, or paste the table into a scenario file")
    outputs.write_toml(out / "best.toml", {"controller": controller, "tuning": {
        "cost": opt.best_cost, "nfev": opt.nfev, "x": dict(zip(problem.params, map(float, opt.best_x))),
        "command": command, **meta}}, header=header)
    _plot(out / "convergence.png", history, problem, meta)
    return {"best_x": opt.best_x, "best_cost": opt.best_cost, "nfev": opt.nfev, "gains": best,
            "history": history, "wall_s": float(np.sum(walls))}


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
    outputs.atomic_write_bytes(path, buf.getvalue())
