"""Salp Swarm Algorithm, faithful to Mirjalili's reference ``SSA.m``.

Mirjalili, Gandomi, Mirjalili, Saremi, Faris & Mirjalili (2017), "Salp Swarm
Algorithm: A bio-inspired optimizer for engineering design problems",
*Advances in Engineering Software* 114:163-191, eqs. 3.1-3.4, and the authors'
``SSA.m``:

.. code-block:: text

    init N salps uniformly in [lb, ub]; evaluate; F <- best (food)     (iteration 1)
    for l = 2 .. L:
        c1 = 2 exp(-(4 l / L)^2)                                        (eq. 3.2)
        for i = 1 .. N:                      (1-based, as in SSA.m)
            if i <= N/2:                     leaders
                for j = 1 .. d: c2, c3 ~ U(0, 1)
                    x_ij = F_j + c1 ((ub_j - lb_j) c2 + lb_j)   if c3 < 0.5
                    x_ij = F_j - c1 ((ub_j - lb_j) c2 + lb_j)   otherwise
            else:                            followers, in place (eq. 3.4)
                x_i = (x_i + x_{i-1}) / 2    (x_{i-1} is already updated)
        clip every x_i to [lb, ub]; evaluate all; if f(x_i) < f(F): F <- x_i

Points worth knowing:

* **Leaders.** ``i <= N/2`` (1-based) is ``i < N/2`` 0-based, i.e. the first
  ``N // 2`` salps lead; for odd ``N`` that rounds *down* (N = 5: two leaders,
  three followers). The paper's text describes a single leader; ``SSA.m`` is
  followed here.
* **Order of operations.** All positions are updated first (followers average
  with the *unclipped* updated predecessor) and clipped afterwards, as in
  ``SSA.m``. Random numbers are drawn leader by leader, dimension by dimension,
  ``c2`` before ``c3``: one ``rng.random((N // 2, d, 2))`` call per iteration.
* **Elitism.** Only the food source is elitist (replaced only by a strictly better
  cost); salps are overwritten every iteration, with no greedy per-agent selection.
* **Budget.** Iteration 1 is the evaluation of the initial population, so a run
  costs exactly ``N * L`` evaluations.
* **Non-finite costs** count as +inf. If all initial costs are non-finite the food
  position is salp 0 (what ``SSA.m``'s stable ``sort`` yields) with cost inf, and
  :attr:`SalpSwarm.best_x` stays None until some cost is finite.
* **normalize.** The leader step ``c1 ((ub - lb) c2 + lb)`` depends on where the box
  *lies*, not only on its width: it is not translation invariant. For a box
  ``[10, 11]`` the leaders land ``c1 * [10, 11]`` away from F although the box is 1
  wide (nearly always clipped to a face), while for ``[0, 1]`` the step is
  ``c1 * [0, 1]``; with ``lb < 0 < ub`` the step size ``|c1 U(lb, ub)|`` depends on
  how the box straddles 0. (The random sign keeps the step symmetric about F in
  distribution; what changes is its scale, per dimension.)
  ``normalize=True`` runs the search in ``[0, 1]^d`` and maps each candidate to
  ``lb + u (ub - lb)``, so the step is ``c1 (ub_j - lb_j) c2`` in every dimension.
  The default, False, is faithful to ``SSA.m``.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError
from .ask_tell import AskTellOptimizer, dec_array, enc_array

__all__ = ["SalpSwarm", "ssa_c1"]

#: c1 = C1_SCALE * exp(-(C1_RATE * l / L) ** 2)  (paper eq. 3.2).
C1_SCALE = 2.0
C1_RATE = 4.0
#: A leader moves in the + direction when c3 < C3_THRESHOLD (SSA.m).
C3_THRESHOLD = 0.5


def ssa_c1(iteration: int, iterations: int) -> float:
    """Exploration coefficient ``c1 = 2 exp(-(4 l / L)^2)`` (paper eq. 3.2).

    Parameters
    ----------
    iteration : int
        1-based iteration ``l`` whose candidates are being generated (2..L; SSA.m's
        loop starts at 2 because iteration 1 evaluates the initial population).
    iterations : int
        Total iterations ``L``.

    Returns
    -------
    float
    """
    return C1_SCALE * math.exp(-((C1_RATE * iteration / iterations) ** 2))


class SalpSwarm(AskTellOptimizer):
    """Salp Swarm Algorithm as an ask/tell optimiser (faithful to ``SSA.m``).

    See the module docstring for the exact algorithm and its conventions.

    Parameters
    ----------
    bounds : sequence of (float, float) or scipy.optimize.Bounds
        ``(lb, ub)`` per dimension; finite with ``lb < ub``.
    population : int, default 30
        Number of salps ``N`` (>= 2: at least one leader and one follower). The
        first ``N // 2`` lead.
    iterations : int, default 50
        Iterations ``L`` (>= 1), iteration 1 included; ``N * L`` evaluations.
    seed : None, int, numpy.random.SeedSequence or numpy.random.Generator
        Source of every random draw.
    normalize : bool, default False
        Search in ``[0, 1]^d`` and map to the bounds (removes the dependence of the
        leader step on ``lb``); False reproduces ``SSA.m``.

    Examples
    --------
    >>> from auv_mj.tuning.benchmarks import sphere
    >>> opt = SalpSwarm([(-5, 5)] * 3, population=20, iterations=100, seed=1)
    >>> while not opt.done:
    ...     opt.tell(sphere(opt.ask()))
    >>> opt.best_cost < 1e-3
    True
    """

    METHOD = "ssa"
    OPTIONS = ("normalize",)
    MIN_POPULATION = 2

    def __init__(self, bounds, population=30, iterations=50, seed=None, normalize=False):
        super().__init__(bounds, population, iterations, seed, normalize=normalize)

    def _set_options(self, normalize=False, **unknown):
        if unknown:
            raise ConfigError(
                f"unknown option {sorted(unknown)[0]!r} for method 'ssa' (allowed: normalize)"
            )
        if not isinstance(normalize, (bool, np.bool_)):
            raise ConfigError(f"normalize must be true or false (got {normalize!r})")
        self.normalize = bool(normalize)
        # search-space box: the unit cube when normalising, the bounds otherwise
        if self.normalize:
            self._lo, self._hi = np.zeros_like(self._lb), np.ones_like(self._ub)
        else:
            self._lo, self._hi = self._lb, self._ub
        self._c1 = None

    @property
    def leaders(self) -> int:
        """Number of leader salps, ``N // 2``."""
        return self._n // 2

    @property
    def c1(self) -> float | None:
        """c1 used to generate the current candidates (None for iteration 1)."""
        return self._c1

    @property
    def food(self) -> np.ndarray | None:
        """Food-source position in the caller's coordinates (None before iteration 1)."""
        return None if self._food is None else self._to_user(self._food)

    def _to_user(self, pos: np.ndarray) -> np.ndarray:
        if not self.normalize:
            return pos.copy()
        x = self._lb + pos * (self._ub - self._lb)
        return np.clip(x, self._lb, self._ub, out=x)

    def _initialize(self):
        pos = self._rng.random((self._n, self.dim)) * (self._hi - self._lo) + self._lo
        self._pos = np.clip(pos, self._lo, self._hi, out=pos)
        self._food = None

    def _candidates(self):
        return self._to_user(self._pos)

    def _update(self, costs, best_index):
        if best_index is not None:
            self._food = self._pos[best_index].copy()
        elif self._food is None:  # iteration 1 with no finite cost: SSA.m's sort keeps salp 0
            self._food = self._pos[0].copy()

    def _propose(self):
        l = self._iteration + 1  # 1-based number of the iteration being generated, 2..L
        c1 = ssa_c1(l, self._iterations)
        lo, hi, food, pos = self._lo, self._hi, self._food, self._pos
        nl = self._n // 2
        u = self._rng.random((nl, self.dim, 2))  # per leader, per dimension: c2 then c3
        c2, c3 = u[..., 0], u[..., 1]
        step = c1 * ((hi - lo) * c2 + lo)
        pos[:nl] = np.where(c3 < C3_THRESHOLD, food + step, food - step)  # pyright: ignore[reportOptionalOperand]
        for i in range(nl, self._n):  # in place: uses the already-updated predecessor
            pos[i] = (pos[i] + pos[i - 1]) / 2
        np.clip(pos, lo, hi, out=pos)
        self._c1 = c1

    def _extra_state(self):
        return {
            "positions": enc_array(self._pos),
            "food": None if self._food is None else enc_array(self._food),
            "c1": self._c1,
        }

    def _load_extra_state(self, extra):
        self._pos = dec_array(extra["positions"]).reshape(self._n, self.dim)
        self._food = None if extra["food"] is None else dec_array(extra["food"])
        self._c1 = None if extra["c1"] is None else float(extra["c1"])
