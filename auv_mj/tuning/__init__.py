"""Gain tuning: Salp Swarm Algorithm, equal-budget baselines and execution engines.

* :class:`SalpSwarm` (faithful to Mirjalili's ``SSA.m``), :class:`DifferentialEvolution`
  and :class:`RandomSearch`: ask/tell optimisers whose ``state_dict()`` lets a run
  be checkpointed after any iteration and resumed bit-exactly;
* :func:`minimize`: a scipy-like driver (serial, any Executor, or vectorised);
* :func:`parse_executor` / :func:`map_ordered`: one pool per command (in-process, local
  processes that die with their parent, or Dask with its own retries);
* :mod:`~auv_mj.tuning.benchmarks`: standard test functions.

Dask is imported only when a Dask executor is entered.
"""

from ._core import AskTellOptimizer
from .baselines import (
    OPTIMIZERS,
    DifferentialEvolution,
    RandomSearch,
    load_optimizer,
    make_optimizer,
    minimize,
    run_optimizer,
)
from .executors import EvaluationError, Pool, WorkerError, map_ordered, parse_executor
from .ssa import SalpSwarm, ssa_c1

__all__ = [
    "AskTellOptimizer",
    "DifferentialEvolution",
    "EvaluationError",
    "OPTIMIZERS",
    "Pool",
    "RandomSearch",
    "SalpSwarm",
    "WorkerError",
    "load_optimizer",
    "make_optimizer",
    "map_ordered",
    "minimize",
    "parse_executor",
    "run_optimizer",
    "ssa_c1",
]
