"""Baseline optimisers at equal budget, the optimiser registry and the `minimize` driver.

All optimisers share the ask/tell + ``state_dict`` protocol of
:class:`~auv_mj.tuning.ssa.SalpSwarm` and spend ``N`` evaluations per
iteration, iteration 1 being the initial population, so ``N * L`` in all.

* :class:`DifferentialEvolution`: classic DE/rand/1/bin (Storn & Price 1997).
  Own implementation because :func:`scipy.optimize.differential_evolution`
  cannot checkpoint and resume bit-exactly.
* :class:`RandomSearch`: ``N`` uniform samples per iteration.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.optimize import OptimizeResult

from ..batch.executors import map_ordered
from ..config import check_real
from ..errors import ConfigError
from .ask_tell import AskTellOptimizer, dec_array, enc_array
from .ssa import SalpSwarm

__all__ = [
    "DifferentialEvolution",
    "OPTIMIZERS",
    "RandomSearch",
    "load_optimizer",
    "make_optimizer",
    "minimize",
    "run_optimizer",
]

#: Storn & Price's (1997) recommended settings. NOT scipy's defaults, which are
#: mutation=(0.5, 1) with dithering and recombination=0.7.
DE_F = 0.5
DE_CR = 0.9
#: Allowed range of the differential weight F (Storn & Price: F in (0, 2]).
DE_F_RANGE = (0.0, 2.0)
#: How DE brings trial components back inside the box.
DE_BOUNDARY_MODES = ("reinit", "clip")
DE_BOUNDARY = "reinit"

#: status codes of :func:`minimize` / :func:`run_optimizer`
STATUS_DONE, STATUS_NO_FINITE, STATUS_CALLBACK = 0, 1, 99


class DifferentialEvolution(AskTellOptimizer):
    """Classic DE/rand/1/bin (Storn & Price 1997) with generational greedy selection.

    Generation 1 evaluates ``N`` uniform points. Each later generation builds,
    for every target ``x_i``, the mutant ``v = x_r1 + F (x_r2 - x_r3)`` with
    ``r1, r2, r3`` distinct and different from ``i``; the binomial crossover takes
    ``v_j`` where ``rand < CR`` and always at one random index ``j_rand``, ``x_ij``
    elsewhere; the trial replaces the target when its cost is ``<=`` (Storn &
    Price's rule, which lets the population drift across plateaus). All ``N``
    trials are evaluated together (scipy's ``updating="deferred"``), which is what
    makes one batched evaluation per generation possible.

    Parameters
    ----------
    bounds : sequence of (float, float) or scipy.optimize.Bounds
        ``(lb, ub)`` per dimension; finite with ``lb < ub``.
    population : int, default 30
        ``N`` (>= 4, needed for three distinct partners).
    iterations : int, default 50
        Generations ``L`` (>= 1), the initial one included; ``N * L`` evaluations.
    seed : None, int, numpy.random.SeedSequence or numpy.random.Generator
        Source of every random draw.
    F : float, default 0.5
        Differential weight, in (0, 2].
    CR : float, default 0.9
        Crossover probability, in [0, 1]. (F = 0.5, CR = 0.9 are Storn & Price's
        recommendation, not scipy's defaults.)
    boundary : {"reinit", "clip"}, default "reinit"
        Trial components outside the box are redrawn uniformly inside it
        ("reinit", what scipy does) or clipped to it ("clip", which piles points
        on the faces).
    """

    METHOD = "de"
    OPTIONS = ("F", "CR", "boundary")
    MIN_POPULATION = 4

    def __init__(self, bounds, population=30, iterations=50, seed=None, F=DE_F, CR=DE_CR,
                 boundary=DE_BOUNDARY):
        super().__init__(bounds, population, iterations, seed, F=F, CR=CR, boundary=boundary)

    def _set_options(self, F=DE_F, CR=DE_CR, boundary=DE_BOUNDARY, **unknown):
        if unknown:
            raise ConfigError(
                f"unknown option {sorted(unknown)[0]!r} for method 'de' (allowed: F, CR, boundary)"
            )
        self.F = check_real(F, "F", *DE_F_RANGE, low_open=True)
        self.CR = check_real(CR, "CR", 0.0, 1.0)
        if boundary not in DE_BOUNDARY_MODES:
            raise ConfigError(f"boundary must be one of {', '.join(DE_BOUNDARY_MODES)} (got {boundary!r})")
        self.boundary = boundary

    def _initialize(self):
        self._pop = self._uniform(self._n)
        self._pop_costs = None
        self._trials = None

    def _candidates(self):
        return self._pop if self._trials is None else self._trials

    def _update(self, costs, best_index):
        if self._trials is None:  # generation 1: the initial population itself
            self._pop_costs = costs.copy()
            return
        better = costs <= self._pop_costs
        self._pop[better] = self._trials[better]
        self._pop_costs[better] = costs[better]  # pyright: ignore[reportOptionalSubscript]

    def _propose(self):
        n, d, rng, pop = self._n, self.dim, self._rng, self._pop
        partners = np.empty((n, 3), dtype=np.intp)
        for i in range(n):
            r = rng.choice(n - 1, size=3, replace=False)
            partners[i] = r + (r >= i)  # skip the target itself
        mutant = pop[partners[:, 0]] + self.F * (pop[partners[:, 1]] - pop[partners[:, 2]])
        cross = rng.random((n, d)) < self.CR
        cross[np.arange(n), rng.integers(d, size=n)] = True
        trial = np.where(cross, mutant, pop)
        if self.boundary == "clip":
            np.clip(trial, self._lb, self._ub, out=trial)
        else:
            out = (trial < self._lb) | (trial > self._ub)
            if out.any():
                rows, cols = np.nonzero(out)
                lb, ub = self._lb[cols], self._ub[cols]
                trial[rows, cols] = rng.random(rows.size) * (ub - lb) + lb
                np.clip(trial, self._lb, self._ub, out=trial)
        self._trials = trial

    def _extra_state(self):
        return {
            "population": enc_array(self._pop),
            "population_costs": None if self._pop_costs is None else enc_array(self._pop_costs),
            "trials": None if self._trials is None else enc_array(self._trials),
        }

    def _load_extra_state(self, extra):
        self._pop = dec_array(extra["population"]).reshape(self._n, self.dim)
        pc, tr = extra["population_costs"], extra["trials"]
        self._pop_costs = None if pc is None else dec_array(pc)
        self._trials = None if tr is None else dec_array(tr).reshape(self._n, self.dim)


class RandomSearch(AskTellOptimizer):
    """Uniform random sampling of the box, ``N`` points per iteration.

    Parameters
    ----------
    bounds : sequence of (float, float) or scipy.optimize.Bounds
        ``(lb, ub)`` per dimension; finite with ``lb < ub``.
    population : int, default 30
        Samples per iteration (>= 1).
    iterations : int, default 50
        Iterations ``L`` (>= 1); ``N * L`` evaluations.
    seed : None, int, numpy.random.SeedSequence or numpy.random.Generator
        Source of every random draw.
    """

    METHOD = "random"
    MIN_POPULATION = 1

    def __init__(self, bounds, population=30, iterations=50, seed=None):
        super().__init__(bounds, population, iterations, seed)

    def _initialize(self):
        self._x = self._uniform(self._n)

    def _candidates(self):
        return self._x

    def _update(self, costs, best_index):
        pass

    def _propose(self):
        self._x = self._uniform(self._n)

    def _extra_state(self):
        return {"candidates": enc_array(self._x)}

    def _load_extra_state(self, extra):
        self._x = dec_array(extra["candidates"]).reshape(self._n, self.dim)


#: method name -> optimiser class
OPTIMIZERS: dict[str, type[AskTellOptimizer]] = {
    "ssa": SalpSwarm,
    "de": DifferentialEvolution,
    "random": RandomSearch,
}


def make_optimizer(name: str, bounds, population: int = 30, iterations: int = 50, seed=None,
                   **options) -> AskTellOptimizer:
    """Create a registered optimiser by name.

    Parameters
    ----------
    name : {"ssa", "de", "random"}
        Key of :data:`OPTIMIZERS`.
    bounds, population, iterations, seed
        As for the optimiser classes.
    **options
        Method-specific options (``normalize`` for "ssa"; ``F``, ``CR``,
        ``boundary`` for "de"; none for "random").

    Returns
    -------
    AskTellOptimizer

    Raises
    ------
    ConfigError
        Unknown name or option, or a bad value (population below the method's
        minimum: 2 for ssa, 4 for de, 1 for random; iterations < 1; bounds not finite
        with lb < ub; ...).
    """
    cls = OPTIMIZERS.get(name) if isinstance(name, str) else None
    if cls is None:
        raise ConfigError(f"method must be one of {', '.join(OPTIMIZERS)} (got {name!r})")
    unknown = sorted(set(options) - set(cls.OPTIONS))
    if unknown:
        allowed = ", ".join(cls.OPTIONS) or "none"
        raise ConfigError(f"unknown option {unknown[0]!r} for method {name!r} (allowed: {allowed})")
    return cls(bounds, population, iterations, seed, **options)


def load_optimizer(state: dict) -> AskTellOptimizer:
    """Rebuild whichever registered optimiser produced `state` (see ``state_dict``).

    Raises
    ------
    ConfigError
        If ``state["method"]`` is not registered or the state is malformed.
    """
    method = state.get("method") if isinstance(state, dict) else None
    cls = OPTIMIZERS.get(method) if isinstance(method, str) else None
    if cls is None:
        raise ConfigError(f"state method must be one of {', '.join(OPTIMIZERS)} (got {method!r})")
    return cls.from_state_dict(state)


class _WithArgs:
    """``fun(x, *args)`` as a picklable one-argument callable."""

    def __init__(self, fun, args):
        self.fun, self.args = fun, tuple(args)

    def __call__(self, x):
        return self.fun(x, *self.args)


def run_optimizer(optimizer: AskTellOptimizer, fun: Callable, *, args=(), vectorized=False,
                  executor=None, callback=None, retries=2, progress=False) -> OptimizeResult:
    """Drive an ask/tell optimiser until it is done (also resumes a restored one).

    Parameters
    ----------
    optimizer : AskTellOptimizer
        Fresh, part-way (e.g. from :func:`load_optimizer`) or finished.
    fun, args, vectorized, executor, callback, retries
        As for :func:`minimize`.
    progress : bool
        Show a tqdm bar per iteration's evaluations (only on a TTY).

    Returns
    -------
    scipy.optimize.OptimizeResult
        See :func:`minimize`.
    """
    f = _WithArgs(fun, args) if args else fun
    status = STATUS_DONE
    while not optimizer.done:
        x = optimizer.ask()
        if vectorized:
            costs = np.asarray(f(x), dtype=float)
            if costs.shape != (len(x),):
                raise ValueError(
                    f"vectorized fun must return shape ({len(x)},) for an ({len(x)}, {x.shape[1]}) "
                    f"population (got {costs.shape})"
                )
        else:
            desc = f"{optimizer.METHOD} iteration {optimizer.iteration + 1}" if progress else None
            costs = [_as_cost(c) for c in map_ordered(f, list(x), executor, retries=retries, desc=desc)]
        optimizer.tell(costs)
        if callback is not None:
            try:
                stop = callback(optimizer)
            except StopIteration:
                stop = True
            if stop is True:
                status = STATUS_CALLBACK
                break
    if status == STATUS_DONE and not math.isfinite(optimizer.best_cost):
        status = STATUS_NO_FINITE
    message = {
        STATUS_DONE: f"Completed {optimizer.iteration} iterations ({optimizer.nfev} evaluations).",
        STATUS_NO_FINITE: "No finite cost was found.",
        STATUS_CALLBACK: f"Stopped by the callback after {optimizer.iteration} iterations.",
    }[status]
    return OptimizeResult(
        x=optimizer.best_x, fun=optimizer.best_cost, nfev=optimizer.nfev, nit=optimizer.iteration,
        success=status == STATUS_DONE, status=status, message=message,
        history=optimizer.history, method=optimizer.METHOD, optimizer=optimizer,
    )


def _as_cost(value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"fun must return a scalar cost (got {type(value).__name__}: {value!r})") from None


def minimize(fun: Callable, bounds, method: str = "ssa", population: int = 30, iterations: int = 50,
             seed=None, vectorized: bool = False, executor=None, callback=None, *, args=(),
             retries: int = 2, **options) -> OptimizeResult:
    """Minimise `fun` over a box with a population method at a budget of ``N * L`` evaluations.

    Parameters
    ----------
    fun : callable
        ``fun(x, *args) -> float`` for ``x`` of shape ``(d,)``; with
        ``vectorized=True``, ``fun(X, *args) -> (N,)`` for the whole ``(N, d)``
        population (one call per iteration, e.g. a batched simulator). Non-finite
        costs count as +inf.
    bounds : sequence of (float, float) or scipy.optimize.Bounds
        ``(lb, ub)`` per dimension; finite with ``lb < ub``.
    method : {"ssa", "de", "random"}, default "ssa"
        See :data:`OPTIMIZERS`.
    population, iterations : int
        ``N`` candidates per iteration, ``L`` iterations (the initial population is
        iteration 1).
    seed : None, int, numpy.random.SeedSequence or numpy.random.Generator
        Source of every random draw. The result does not depend on how the
        costs are computed (serial, executor, vectorized) as long as `fun` gives
        the same numbers.
    vectorized : bool, default False
        See `fun`.
    executor : concurrent.futures.Executor, optional
        Evaluate the rows through it (ignored when `vectorized`), via
        :func:`~auv_mj.batch.executors.map_ordered`: `fun` must then be picklable
        for process or Dask executors. None evaluates in-process.
    callback : callable, optional
        ``callback(optimizer)`` after each iteration; returning True (or raising
        StopIteration) stops the run. Use it to checkpoint
        ``optimizer.state_dict()``.
    args : tuple
        Extra positional arguments of `fun`.
    retries : int, default 2
        Resubmissions of an evaluation whose worker died (see ``map_ordered``).
    **options
        Method-specific options, see :func:`make_optimizer`.

    Returns
    -------
    scipy.optimize.OptimizeResult
        ``x`` (best point, None if no cost was finite), ``fun``, ``nfev``, ``nit``,
        ``success``, ``status`` (0 done, 1 no finite cost, 99 stopped by the
        callback), ``message``, ``history`` (one record per iteration),
        ``method`` and ``optimizer`` (for ``state_dict()``).

    Raises
    ------
    ConfigError
        Bad method, option or parameter value.
    auv_mj.batch.executors.EvaluationError
        `fun` raised for some row (non-vectorized path).
    auv_mj.batch.executors.WorkerError
        A worker kept dying.

    Examples
    --------
    >>> from auv_mj.tuning.benchmarks import sphere
    >>> res = minimize(sphere, [(-5, 5)] * 2, population=10, iterations=60, seed=0,
    ...                vectorized=True)
    >>> res.nfev, bool(res.fun < 1e-4)
    (600, True)
    """
    opt = make_optimizer(method, bounds, population, iterations, seed, **options)
    return run_optimizer(opt, fun, args=args, vectorized=vectorized, executor=executor,
                         callback=callback, retries=retries)
