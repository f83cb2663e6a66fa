"""The gain-tuning problem: decision variables, bounds, the cost J, and batched evaluation.

Cost of one run (the paper's eq. 28 made concrete, docs/model.md §4.3), from the run's
online metrics (`auv_mj.loop.metrics`), control period T, over the whole mission:

    J = W1 int sigma^2 dt + W2 int (x_e^2 + y_e^2) dt + W3 int N_dot^2 dt
      = W1 sigma_ise + W2 (ISE x_e + ISE y_e) + W3 sum (N_{k+1} - N_k)^2 / T

Default weights: W1 = 0, W2 = 10, W3 = 1e-4. The paper weights the controller's own sliding
variable sigma (W1 = 1 in docs/model.md §4.3); sigma means something different in each
controller (PD has none), so a cost that compares controllers fairly leaves it out by default; set
``--weights 1,10,1e-4`` for the paper's form. W3 is the chattering penalty.

A run that diverges, or whose thrusters saturate during more than `SATURATED_THROUGHOUT` of the
updates, gets a finite penalty larger than any feasible cost (`penalty`). With a saturation
constraint ``max_saturation`` below that (robust tuning: 0.05, docs/model.md §4.4), a run saturated
for a fraction f > max_saturation of its updates costs penalty x (1/2 + 1/2 (f - max_saturation) /
(1 - max_saturation)): above every feasible cost, below divergence, and still sloped towards less
saturation. The penalty: the position term is
bounded by W2 * 2 * D^2 * T_mission with D the divergence distance, the chattering term by
W3 * (2 N_max)^2 / T * K. Earlier divergence costs more, so the optimiser still sees a slope.

The cost of a candidate is the mean of J over the problem's scenarios and seeds: the expected
cost over that training set (robust tuning; `TuningProblem.run_costs` gives the per-run values).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import numpy as np

import auv_mj.controllers as controllers
from auv_mj.batch.executors import Pool
from auv_mj.batch.runs import run_many
from auv_mj.controllers.base import SURGE_SEARCH
from auv_mj.errors import ConfigError
from auv_mj.loop.scenario import Scenario, load_scenario

__all__ = ["search_space", "default_params", "CostWeights", "TuningProblem", "run_cost", "SATURATED_THROUGHOUT"]


def search_space(controller: str) -> dict[str, tuple[float, float]]:
    """The tunable gains of `controller` and their search bounds, as its law declares them
    (`auv_mj.controllers.base.Gain.search`; docs/model.md §4.3 for STA-SOSMC); the surge gains are
    ``surge.<name>`` (`SURGE_SEARCH`)."""
    law = controllers.get_law(controller)
    return {**law.search_space(), **{f"surge.{k}": v for k, v in SURGE_SEARCH.items()}}


def default_params(controller: str) -> tuple[str, ...]:
    """The decision variables by default, as the law declares them (``Gain.tuned``; the paper tunes
    the hitting gain and the surface slope, K and Lambda)."""
    return controllers.get_law(controller).default_params()


SATURATED_THROUGHOUT = 0.95
PENALTY_SCALE = 10.0


@dataclass(frozen=True)
class CostWeights:
    W1: float = 0.0     # sigma^2
    W2: float = 10.0    # x_e^2 + y_e^2
    W3: float = 1e-4    # N_dot^2 (chattering)

    def __post_init__(self):
        for k in ("W1", "W2", "W3"):
            v = getattr(self, k)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"--weights: {k} must be a finite number >= 0 (got {v})")
        if self.W1 == self.W2 == self.W3 == 0:
            raise ConfigError("--weights: at least one weight must be > 0")


def penalty(s: Scenario, w: CostWeights, diverged_at: float | None) -> float:
    """A cost above every feasible one (see the module docstring); larger for earlier divergence."""
    p = s.vehicle_params()
    K = s.updates
    T = s.control_period
    n_max = p.lever_arm * (p.thrust_max - p.thrust_min)
    bound = (w.W2 * 2 * s.metrics.divergence_distance**2 * K * T + w.W3 * (2 * n_max) ** 2 / T * K
             + w.W1 * 1e6 * K * T + 1.0)
    early = 1.0 if diverged_at is None else 2.0 - diverged_at / s.duration
    return PENALTY_SCALE * bound * early


def run_cost(result, w: CostWeights, max_saturation: float = SATURATED_THROUGHOUT) -> float:
    """J of one `RunResult` (penalised when diverged or saturated beyond `max_saturation`)."""
    m = result.metrics
    if result.status != "ok":
        return penalty(result.scenario, w, result.diverged_at)
    sat = m["saturation_fraction"]
    if sat > max(max_saturation, SATURATED_THROUGHOUT):
        return penalty(result.scenario, w, None)
    if sat > max_saturation:   # the saturation constraint (docs/model.md §4.4)
        return penalty(result.scenario, w, None) * (0.5 + 0.5 * (sat - max_saturation) / (1.0 - max_saturation))
    return (w.W1 * m["sigma_ise"] + w.W2 * (m["ise"]["x_e"] + m["ise"]["y_e"])
            + w.W3 * m["control_rate_ise"])


@functools.lru_cache(maxsize=256)
def _base_scenario(name: str, controller: str, overrides: tuple[str, ...], seed: int) -> Scenario:
    return load_scenario(name, [f"controller.name={controller}", *overrides, f"seed={seed}"])


@dataclass(frozen=True)
class TuningProblem:
    """What is tuned, on what, and how it is scored.

    Attributes
    ----------
    scenarios : tuple of str
        Scenario names or files (the cost is averaged over them).
    controller : str
    params : tuple of str
        Decision variables: gains of the controller, or ``surge.k_p`` / ``surge.k_i``.
    seeds : int
        Disturbance seeds per scenario (0 .. seeds-1, fixed: J is deterministic).
    weights : CostWeights
    plant : str
    overrides : tuple of str
        ``--set`` options applied to every scenario (e.g. the disturbance preset).
    bounds : tuple of (lo, hi), optional
        Defaults from `search_space`.
    max_saturation : float
        Saturation constraint: runs saturated for more than this fraction of their updates are
        penalised (`run_cost`; default `SATURATED_THROUGHOUT`, i.e. only saturated throughout).
    """

    scenarios: tuple[str, ...]
    controller: str
    params: tuple[str, ...] = ()
    seeds: int = 1
    weights: CostWeights = field(default_factory=CostWeights)
    plant: str = "mujoco"
    overrides: tuple[str, ...] = ()
    bounds: tuple[tuple[float, float], ...] = ()
    max_saturation: float = SATURATED_THROUGHOUT

    def __post_init__(self):
        if not (isinstance(self.max_saturation, (int, float)) and 0.0 <= self.max_saturation < 1.0):
            raise ConfigError(f"--max-saturation must be in [0, 1) (got {self.max_saturation})")
        params = self.params or default_params(self.controller)
        if not params:
            raise ConfigError(f"--params: controller {self.controller} declares no default decision variables; "
                              "name them")
        object.__setattr__(self, "params", tuple(params))
        space = search_space(self.controller)
        bounds = []
        for p in self.params:
            if p not in space:
                raise ConfigError(f"--params: cannot tune '{p}' for {self.controller} (allowed: {', '.join(space)})")
            bounds.append(space[p])
        if len(set(self.params)) != len(self.params):
            raise ConfigError("--params: a parameter is listed twice")
        if not self.bounds:
            object.__setattr__(self, "bounds", tuple(bounds))
        if not 1 <= self.seeds <= 1000:
            raise ConfigError(f"--seeds must be in [1, 1000] (got {self.seeds})")
        # load once now, so that bad scenarios or overrides fail before any work
        for s in self.base_scenarios():
            s.make_path()

    def base_scenarios(self) -> list[Scenario]:
        return [load_scenario(name, [f"controller.name={self.controller}", *self.overrides])
                for name in self.scenarios]

    def _setting(self, name: str, value: float) -> str:
        group, _, key = name.rpartition(".")
        return f"controller.surge.{key}={value!r}" if group == "surge" else f"controller.gains.{key}={value!r}"

    def candidate_scenarios(self, X: np.ndarray) -> list[Scenario]:
        """The runs of a population X (N, d): N x scenarios x seeds, candidate-major.

        Each is the scenario loaded with the problem's overrides and seed (once per problem), with
        the candidate's gains set: the same Scenario as loading it with ``--set`` options for
        them (`_setting`), without re-reading and re-checking the files per candidate."""
        out = []
        for x in np.atleast_2d(X):
            gains, surge = {}, {}
            for p, v in zip(self.params, x, strict=False):
                group, _, key = p.rpartition(".")
                (surge if group == "surge" else gains)[key] = float(v)
            for name in self.scenarios:
                for seed in range(self.seeds):
                    base = _base_scenario(name, self.controller, self.overrides, seed)
                    c = base.controller
                    controller = dataclasses.replace(
                        c, gains={**c.gains, **gains},
                        surge=dataclasses.replace(c.surge, **surge) if surge else c.surge)
                    out.append(dataclasses.replace(base, controller=controller))
        return out

    def run_costs(self, results, n: int) -> np.ndarray:
        """J of every run, (n candidates, scenarios x seeds), scenario-major within a candidate."""
        per = len(self.scenarios) * self.seeds
        return np.array([run_cost(r, self.weights, self.max_saturation) for r in results]).reshape(n, per)

    def costs(self, results, n: int) -> np.ndarray:
        """Mean J over the scenarios and seeds of each of the n candidates (the expected cost over
        the training set)."""
        return self.run_costs(results, n).mean(axis=1)

    def evaluate(self, X: np.ndarray, executor: str | Pool = "local") -> np.ndarray:
        """Costs (N,) of the population X (N, d): one batched evaluation of all its runs.

        `executor` is a spec or, to keep the workers across iterations, a running
        `auv_mj.batch.executors.Pool`."""
        X = np.atleast_2d(X)
        results = run_many(self.candidate_scenarios(X), plant=self.plant, record=False, executor=executor)
        return self.costs(results, len(X))

    def gains(self, x) -> dict[str, dict[str, float]]:
        """The full gain set of the controller with decision vector x applied."""
        base = dict(load_scenario(self.scenarios[0], [f"controller.name={self.controller}", *self.overrides])
                    .controller.gains)
        surge = {}
        for p, v in zip(self.params, x, strict=False):
            group, _, key = p.rpartition(".")
            (surge if group == "surge" else base)[key] = float(v)
        controllers.get_law(self.controller).validate_gains(base)
        return {"gains": base, "surge": surge}

    def describe(self) -> dict:
        """A JSON-able identity of the problem (a resumed run must match it)."""
        d = {"scenarios": list(self.scenarios), "controller": self.controller, "params": list(self.params),
             "seeds": self.seeds, "weights": [self.weights.W1, self.weights.W2, self.weights.W3],
             "plant": self.plant, "overrides": list(self.overrides), "bounds": [list(b) for b in self.bounds]}
        if self.max_saturation != SATURATED_THROUGHOUT:   # absent by default: older checkpoints stay resumable
            d["max_saturation"] = self.max_saturation
        return d
