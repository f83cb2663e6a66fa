"""Held-out evaluation of tuned gains (``reproduce`` part (c), and (d) side by side).

Gains tuned for the expected cost over a training set (`auv_mj.tuning.problem`, docs/model.md
§4.4) are scored with the same cost J on four sets, all under the tuning's preset, duration and
step (from the gains file's ``[provenance]``), in path following from each path's start:

=========  ===========================================================  ==================
set        runs                                                         seeds
=========  ===========================================================  ==================
train      the training scenarios                                       the training seeds
seeds      the training scenarios                                       1000, 1001, ...
random     ``random`` paths (`auv_mj.guidance.random_path`), one per    2000, 2001, ...
           seed
survey     the survey missions ``lawnmower`` and ``racetrack``           3000, 3001, ...
=========  ===========================================================  ==================

Held-out seeds are disjoint from the training seeds (which are below 1000), so ``seeds`` measures
generalisation to new plants, currents, faults and noise on the training paths, ``random`` and
``survey`` to new paths as well. Per controller and set: J per run (median [95 % bootstrap CI],
and the mean, which is the tuning objective), and the failure rate (diverged, or saturated more
than `statistics.SATURATION_FAILURE` of the run). The **generalisation gap** is the median J on
held-out paths (random and survey pooled) over the median J on the training set, and the same
for held-out seeds (x 1 = no gap).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from auv_mj.config import read_toml
from auv_mj.data import tuned
from auv_mj.experiments import statistics as stx
from auv_mj.loop.scenario import load_scenario

__all__ = ["SETS", "SEED0", "SURVEY", "provenance", "heldout_scenarios", "samples", "heldout_markdown",
           "summarize_sets", "DEFAULT_PROVENANCE"]

SETS = ("train", "seeds", "random", "survey")
SEED0 = {"seeds": 1000, "random": 2000, "survey": 3000}
SURVEY = ("lawnmower", "racetrack")
#: the training set when a gains file has no provenance (e.g. the paper-tuned gains)
DEFAULT_PROVENANCE = {"training_scenarios": ["paper-ellipse", "sinusoid", "bulb-turn"], "training_seeds": [0, 1, 2, 3],
                      "duration_s": 150.0, "dt_s": 0.05, "max_saturation": 0.05}


def provenance(gains_file: str | None) -> dict:
    """The ``[provenance]`` of a gains file (training scenarios and seeds, duration, constraint),
    completed from `DEFAULT_PROVENANCE`; with the preset at the top level (default robust)."""
    prov = dict(DEFAULT_PROVENANCE)
    prov["preset"] = "robust"
    if gains_file not in (None, "defaults"):
        data = read_toml(tuned.named_gains_file(gains_file))
        prov.update({k: v for k, v in data.get("provenance", {}).items() if not isinstance(v, dict)})
        prov["preset"] = data.get("preset", prov["preset"])
    if any(s >= min(SEED0.values()) for s in prov["training_seeds"]):
        raise ValueError(f"training seeds must be below {min(SEED0.values())} to keep the held-out seeds disjoint")
    return prov


def heldout_scenarios(prov: dict, gains: dict, controllers: Sequence[str], n: int, horizon: float | None = None,
                      dt: float | None = None, extra: Sequence[str] = ()) -> list[tuple[str, str, object]]:
    """[(set, label, scenario)] of the four sets for `controllers` with `gains` (n held-out seeds per
    scenario; the training seeds as they were). `horizon` caps the provenance's duration (tests)."""
    duration = float(prov["duration_s"]) if horizon is None else min(float(prov["duration_s"]), horizon)
    step = float(prov["dt_s"]) if dt is None else dt
    plan = [("train", name, list(prov["training_seeds"])) for name in prov["training_scenarios"]]
    plan += [("seeds", name, [SEED0["seeds"] + k for k in range(n)]) for name in prov["training_scenarios"]]
    plan += [("random", "random", [SEED0["random"] + k for k in range(n)])]
    plan += [("survey", name, [SEED0["survey"] + k for k in range(n)]) for name in SURVEY]
    out = []
    for set_name, name, seeds in plan:
        for ctrl in controllers:
            over = [f"controller.name={ctrl}", *tuned.gain_overrides(ctrl, gains),
                    f"disturbance.preset={prov['preset']}", "guidance.mode=path-following",
                    f"duration={duration}", f"dt={step}", f"metrics.transient={duration / 4}", *extra]
            base = load_scenario(name, over)
            out += [(set_name, f"{set_name}/{name}", replace(base, seed=int(k))) for k in seeds]
    return out


def samples(study: str, pairs, results, max_saturation: float) -> list[stx.Sample]:
    """Statistics samples, each run's metrics with its tuning cost J under the key ``tuning_cost``."""
    from auv_mj.tuning.problem import CostWeights, run_cost

    w = CostWeights()
    out = []
    for (_, label, s), r in zip(pairs, results, strict=True):
        failed = r.status != "ok" or r.metrics["saturation_fraction"] > stx.SATURATION_FAILURE
        metrics = {**r.metrics, "tuning_cost": run_cost(r, w, max_saturation)}
        out.append(stx.Sample(study, label, s.controller.name, s.seed, metrics, failed))
    return out


def summarize_sets(samples_: Sequence[stx.Sample], seed: int = 0) -> dict:
    """{(controller, set): {"J": describe(...) of J over all runs, failed ones included at their
    penalised J; "mean": mean J; "failures": k; "runs": n}} plus the gaps per controller."""
    rng = np.random.default_rng(seed)
    by: dict[tuple[str, str], list[stx.Sample]] = defaultdict(list)
    for s in samples_:
        by[s.controller, s.scenario.split("/")[0]].append(s)
    out: dict = {}
    for (ctrl, set_name), runs in by.items():
        J = [s.metrics["tuning_cost"] for s in runs]
        fails = sum(s.failed for s in runs)
        out[ctrl, set_name] = {"J": stx.describe(J, fails, rng), "mean": float(np.mean(J)), "failures": fails,
                               "runs": len(runs)}
    for ctrl in {c for c, _ in by}:
        train = out.get((ctrl, "train"), {}).get("J", {}).get("median", math.nan)
        paths = [s.metrics["tuning_cost"] for s in samples_ if s.controller == ctrl
                 and s.scenario.split("/")[0] in ("random", "survey")]
        seeds = out.get((ctrl, "seeds"), {}).get("J", {}).get("median", math.nan)
        p_fail = [s.failed for s in samples_
                  if s.controller == ctrl and s.scenario.split("/")[0] in ("random", "survey")]
        out[ctrl, "gap"] = {"seeds": seeds / train if train else math.nan,
                            "paths": float(np.median(paths)) / train if paths and train else math.nan,
                            "paths_failure_rate": float(np.mean(p_fail)) if p_fail else math.nan,
                            "paths_runs": len(p_fail)}
    return out


def _j(d: dict) -> str:
    r = d["J"]
    return f"{r['median']:.3g} [{r['ci_low']:.3g}, {r['ci_high']:.3g}]"


def heldout_markdown(summaries: dict[str, dict], controllers: Sequence[str], prov: dict) -> str:
    """table.md's part (c) (one table per gains set in `summaries`: label -> `summarize_sets`)."""
    lines = []
    for label, summ in summaries.items():
        head = ["controller", "J train", "J held-out seeds", "J random paths", "J survey", "gap seeds",
                "gap paths", "failed train", "failed held-out seeds", "failed random", "failed survey"]
        lines += [f"#### Gains: {label}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for c in controllers:
            if (c, "train") not in summ:
                continue
            g = summ[c, "gap"]
            cells = [c] + [_j(summ[c, k]) for k in SETS] + [f"× {g['seeds']:.3g}", f"× {g['paths']:.3g}"]
            cells += [stx.fmt_failures(summ[c, k]["failures"], summ[c, k]["runs"]) for k in SETS]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    lines += [f"J = 10 (ISE x_e + ISE y_e) + 1e-4 ∫Ṅ² per run (the tuning cost, with its penalties: saturated more "
              f"than {100 * float(prov['max_saturation']):g} % of the run or diverged), median [95 % bootstrap CI] "
              "over the runs of the set (failed runs included at their penalised cost); gap = median J on the "
              "held-out set / median J on the training set. Failed = diverged or saturated more than "
              f"{100 * stx.SATURATION_FAILURE:g} % of the run. Training: {', '.join(prov['training_scenarios'])} x "
              f"seeds {', '.join(map(str, prov['training_seeds']))}; held-out seeds from {SEED0['seeds']}, random "
              f"paths from seed {SEED0['random']}, survey missions ({', '.join(SURVEY)}) from seed {SEED0['survey']}; "
              f"preset {prov['preset']}, path following from the path's start.", ""]
    return "\n".join(lines)
