"""Gain tuning: Salp Swarm Algorithm and equal-budget baseline optimisers.

* :class:`SalpSwarm` (faithful to Mirjalili's ``SSA.m``), :class:`DifferentialEvolution`
  and :class:`RandomSearch`: ask/tell optimisers whose ``state_dict()`` lets a run
  be checkpointed after any iteration and resumed bit-exactly;
* :func:`minimize`: a scipy-like driver (serial, any Executor, or vectorised);
* :mod:`~auv_mj.tuning.benchmarks`: standard test functions.

The worker pools they evaluate through are `auv_mj.batch.executors`.
"""

from .ask_tell import AskTellOptimizer
from .optimizers import (
    OPTIMIZERS,
    DifferentialEvolution,
    RandomSearch,
    load_optimizer,
    make_optimizer,
    minimize,
    run_optimizer,
)
from .ssa import SalpSwarm, ssa_c1

__all__ = [
    "AskTellOptimizer",
    "DifferentialEvolution",
    "OPTIMIZERS",
    "RandomSearch",
    "SalpSwarm",
    "load_optimizer",
    "make_optimizer",
    "minimize",
    "run_optimizer",
    "ssa_c1",
]
