"""Shared machinery of the ask/tell optimisers: validation, state encoding, base class.

Every optimiser in :mod:`auv_mj.tuning` follows one protocol:

* ``ask()`` returns the ``(N, d)`` candidates of the current iteration (calling it
  twice returns the same candidates: it draws nothing);
* ``tell(costs)`` consumes their ``(N,)`` costs, updates the best point and the
  history and draws the candidates of the next iteration;
* ``state_dict()`` / ``from_state_dict()`` capture and restore *everything*,
  random-generator state included, so that a run resumed from any iteration
  boundary is bit-identical to an uninterrupted one.

Iteration 1 is the evaluation of the initial population, so a run of ``L``
iterations with ``N`` candidates costs exactly ``N * L`` evaluations.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from ..config import check_int
from ..errors import ConfigError

__all__ = ["AskTellOptimizer", "STATE_VERSION", "validate_bounds"]

#: Version of the :meth:`AskTellOptimizer.state_dict` layout.
STATE_VERSION = 1
#: Bit generators a state dict may name (all of numpy's).
_BIT_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")
#: How non-finite floats are spelled in a state dict (strict JSON has no inf/nan).
_NONFINITE = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}
#: Float-valued keys of a history record.
_FLOAT_KEYS = frozenset({"best_cost", "min", "mean", "std", "max"})


# --------------------------------------------------------------------------- validation
def validate_bounds(bounds: Any, name: str = "bounds") -> tuple[np.ndarray, np.ndarray]:
    """Check box bounds and return them as two float arrays.

    Parameters
    ----------
    bounds : sequence of (float, float) or scipy.optimize.Bounds
        ``[(lb_0, ub_0), ..., (lb_{d-1}, ub_{d-1})]`` as in :mod:`scipy.optimize`,
        or any object with ``lb`` and ``ub`` attributes.
    name : str
        Parameter name used in error messages.

    Returns
    -------
    lb, ub : ndarray, shape (d,)

    Raises
    ------
    ConfigError
        If the shape is not ``(d, 2)`` with ``d >= 1``, or a pair is not finite
        with ``lb < ub``.
    """
    try:
        if hasattr(bounds, "lb") and hasattr(bounds, "ub"):
            lb = np.atleast_1d(np.asarray(bounds.lb, dtype=float))
            ub = np.atleast_1d(np.asarray(bounds.ub, dtype=float))
            lb, ub = np.broadcast_arrays(lb, ub)
            arr = np.stack([lb, ub], axis=-1)
        else:
            arr = np.asarray(bounds, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name} must be a sequence of (lb, ub) pairs of numbers ({exc})") from None
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 1:
        raise ConfigError(f"{name} must have shape (d, 2) with d >= 1 (got shape {arr.shape})")
    for j, (lo, hi) in enumerate(arr):
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise ConfigError(
                f"{name}[{j}] must be finite with lb < ub (got ({lo!r}, {hi!r}))"
            )
    return arr[:, 0].copy(), arr[:, 1].copy()




def make_rng(seed: Any) -> np.random.Generator:
    """Turn `seed` (None, int >= 0, SeedSequence or Generator) into a Generator.

    A Generator is used as is (it is shared with the caller, as in scipy).
    """
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, np.random.SeedSequence) or seed is None:
        return np.random.default_rng(seed)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ConfigError(
            f"seed must be None, an integer >= 0, a numpy SeedSequence or Generator (got {seed!r})"
        )
    return np.random.default_rng(int(seed))


# --------------------------------------------------------------------------- JSON encoding
def enc_float(x: float) -> float | str:
    """A float for strict JSON: finite values as floats, others as "inf"/"-inf"/"nan"."""
    x = float(x)
    if math.isfinite(x):
        return x
    return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")


def dec_float(x: float | str) -> float:
    """Inverse of :func:`enc_float`."""
    return _NONFINITE[x] if isinstance(x, str) else float(x)


def enc_array(a: np.ndarray) -> list:
    """A float array as nested lists for strict JSON (non-finite values as strings)."""
    flat = [enc_float(v) for v in np.asarray(a, dtype=float).ravel().tolist()]
    shape = np.shape(a)
    if len(shape) <= 1:
        return flat
    return np.array(flat, dtype=object).reshape(shape).tolist()


def dec_array(obj: list) -> np.ndarray:
    """Inverse of :func:`enc_array` (always a new C-contiguous float64 array)."""
    def conv(o):
        return [conv(v) for v in o] if isinstance(o, list) else dec_float(o)
    return np.array(conv(obj), dtype=np.float64)


def _jsonify(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonify(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonify(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def rng_state(rng: np.random.Generator) -> dict:
    """The JSON-serialisable state of `rng`'s bit generator."""
    return _jsonify(rng.bit_generator.state)


def rng_from_state(state: dict) -> np.random.Generator:
    """A Generator whose bit generator is restored from :func:`rng_state`."""
    name = state.get("bit_generator")
    if name not in _BIT_GENERATORS:
        raise ConfigError(f"rng.bit_generator must be one of {', '.join(_BIT_GENERATORS)} (got {name!r})")
    bg = getattr(np.random, name)()
    bg.state = state
    return np.random.Generator(bg)


# --------------------------------------------------------------------------- base class
class AskTellOptimizer:
    """Base class of the population-based ask/tell optimisers.

    Subclasses set :attr:`METHOD` and :attr:`OPTIONS` and implement
    ``_initialize`` (draw the first candidates), ``_update(costs)`` (consume the
    costs of the current candidates), ``_propose`` (draw the next candidates),
    ``_candidates`` (the current candidates in the caller's coordinates), and
    ``_extra_state`` / ``_load_extra_state``.

    Parameters
    ----------
    bounds : sequence of (float, float) or scipy.optimize.Bounds
        Box constraints, one ``(lb, ub)`` pair per dimension; ``lb < ub``, finite.
    population : int
        Candidates per iteration, ``N``.
    iterations : int
        Iterations ``L`` (>= 1); iteration 1 evaluates the initial population.
    seed : None, int, numpy.random.SeedSequence or numpy.random.Generator
        Source of every random draw.
    """

    METHOD = ""
    OPTIONS: tuple[str, ...] = ()
    MIN_POPULATION = 1

    def __init__(self, bounds, population=30, iterations=50, seed=None, **options):
        self._setup(bounds, population, iterations, options)
        self._rng = make_rng(seed)
        self._initialize()

    # -- construction helpers ----------------------------------------------------------
    def _setup(self, bounds, population, iterations, options):
        self._lb, self._ub = validate_bounds(bounds)
        self._n = check_int(population, "population", self.MIN_POPULATION)
        self._iterations = check_int(iterations, "iterations", 1)
        self._set_options(**options)
        self._iteration = 0
        self._nfev = 0
        self._best_x: np.ndarray | None = None
        self._best_cost = math.inf
        self._history: list[dict] = []

    def _set_options(self, **options):  # overridden by subclasses with options
        if options:
            raise ConfigError(
                f"unknown option {sorted(options)[0]!r} for method {self.METHOD!r} (it takes none)"
            )

    def options(self) -> dict:
        """The method-specific options, e.g. ``{"normalize": False}``."""
        return {k: getattr(self, k) for k in self.OPTIONS}

    # -- public protocol --------------------------------------------------------------
    @property
    def bounds(self) -> np.ndarray:
        """The box, shape ``(d, 2)``."""
        return np.stack([self._lb, self._ub], axis=1)

    @property
    def dim(self) -> int:
        """Number of decision variables, ``d``."""
        return self._lb.size

    @property
    def population(self) -> int:
        """Candidates per iteration, ``N``."""
        return self._n

    @property
    def iterations(self) -> int:
        """Total iterations ``L`` of the run."""
        return self._iterations

    @property
    def iteration(self) -> int:
        """Iterations completed so far (0 before the first :meth:`tell`, ``L`` when done)."""
        return self._iteration

    @property
    def done(self) -> bool:
        """True once all ``L`` iterations have been told."""
        return self._iteration >= self._iterations

    @property
    def nfev(self) -> int:
        """Costs told so far (``N`` per iteration)."""
        return self._nfev

    @property
    def best_x(self) -> np.ndarray | None:
        """Best point evaluated so far (a copy), or None while no cost has been finite."""
        return None if self._best_x is None else self._best_x.copy()

    @property
    def best_cost(self) -> float:
        """Cost of :attr:`best_x` (``inf`` while no cost has been finite)."""
        return self._best_cost

    @property
    def history(self) -> list[dict]:
        """One record per completed iteration (copies).

        Keys: ``iteration``, ``best_cost``, ``min``, ``mean``, ``std``, ``max``
        (statistics of the *finite* costs of that iteration's population, None when
        none was finite), ``n_finite`` and ``nfev`` (cumulative).
        """
        return [dict(r) for r in self._history]

    def ask(self) -> np.ndarray:
        """Return the candidates of the current iteration.

        Returns
        -------
        ndarray, shape (N, d)
            A copy; each row lies inside the bounds. Repeated calls return the same
            candidates until :meth:`tell` is called.

        Raises
        ------
        RuntimeError
            If the run is already done.
        """
        if self.done:
            raise RuntimeError(f"{type(self).__name__}: all {self._iterations} iterations are done")
        return self._candidates().copy()

    def tell(self, costs) -> None:
        """Report the costs of the candidates returned by :meth:`ask`.

        Parameters
        ----------
        costs : array_like, shape (N,)
            Cost of each candidate, in the order of :meth:`ask`. Non-finite costs
            (nan, +inf, -inf) are treated as +inf: they never become the best point.

        Raises
        ------
        ValueError
            If `costs` does not have shape ``(N,)`` or is not numeric.
        RuntimeError
            If the run is already done.
        """
        if self.done:
            raise RuntimeError(f"{type(self).__name__}: all {self._iterations} iterations are done")
        try:
            c = np.array(costs, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"costs must be numeric ({exc})") from None
        if c.shape != (self._n,):
            raise ValueError(f"costs must have shape ({self._n},) (got {c.shape})")
        finite = np.isfinite(c)
        c[~finite] = math.inf
        x = self._candidates()
        i = int(np.argmin(c))  # first occurrence, like SSA.m's sort()
        improved = c[i] < self._best_cost
        if improved:
            self._best_cost = float(c[i])
            self._best_x = x[i].copy()
        self._update(c, i if improved else None)
        self._iteration += 1
        self._nfev += self._n
        fc = c[finite]
        with np.errstate(over="ignore", invalid="ignore"):  # huge finite costs: mean may be inf
            stats = (
                dict(min=float(fc.min()), mean=float(fc.mean()), std=float(fc.std()), max=float(fc.max()))
                if fc.size else dict(min=None, mean=None, std=None, max=None)
            )
        self._history.append(
            dict(iteration=self._iteration, best_cost=self._best_cost, **stats,
                 n_finite=int(fc.size), nfev=self._nfev)
        )
        if not self.done:
            self._propose()

    # -- checkpointing ----------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything needed to continue the run, as strict-JSON-serialisable data.

        Returns
        -------
        dict
            Only dicts, lists, str, int, float and None (non-finite floats are
            spelled ``"inf"``, ``"-inf"``, ``"nan"``), so
            ``json.dumps(state, allow_nan=False)`` works. Includes the bit
            generator's state.

        See Also
        --------
        from_state_dict
        """
        hist = [
            {k: (enc_float(v) if isinstance(v, float) else v) for k, v in r.items()}
            for r in self._history
        ]
        return {
            "method": self.METHOD,
            "version": STATE_VERSION,
            "bounds": enc_array(self.bounds),
            "population": self._n,
            "iterations": self._iterations,
            "options": dict(self.options()),
            "iteration": self._iteration,
            "nfev": self._nfev,
            "best_x": None if self._best_x is None else enc_array(self._best_x),
            "best_cost": enc_float(self._best_cost),
            "history": hist,
            "rng": rng_state(self._rng),
            "extra": self._extra_state(),
        }

    @classmethod
    def from_state_dict(cls, state: dict):
        """Rebuild an optimiser from :meth:`state_dict` (e.g. after a JSON round trip).

        Continuing the restored optimiser gives bit-identical results to continuing
        the original one.

        Raises
        ------
        ConfigError
            If the state belongs to another method or version, or is malformed.
        """
        try:
            if state.get("method") != cls.METHOD:
                raise ConfigError(f"state method must be {cls.METHOD!r} (got {state.get('method')!r})")
            if state.get("version") != STATE_VERSION:
                raise ConfigError(f"state version must be {STATE_VERSION} (got {state.get('version')!r})")
            obj = cls.__new__(cls)
            obj._setup(dec_array(state["bounds"]), state["population"], state["iterations"],
                       dict(state["options"]))
            it = check_int(state["iteration"], "state iteration", 0)
            if it > obj._iterations:
                raise ConfigError(f"state iteration must be <= iterations={obj._iterations} (got {it})")
            obj._iteration = it
            obj._nfev = check_int(state["nfev"], "state nfev", 0)
            obj._best_x = None if state["best_x"] is None else dec_array(state["best_x"])
            obj._best_cost = dec_float(state["best_cost"])
            obj._history = [
                {k: (dec_float(v) if k in _FLOAT_KEYS and v is not None else v) for k, v in r.items()}
                for r in state["history"]
            ]
            obj._rng = rng_from_state(state["rng"])
            obj._load_extra_state(state["extra"])
        except (KeyError, TypeError, AttributeError) as exc:
            raise ConfigError(f"malformed {cls.METHOD} optimizer state ({type(exc).__name__}: {exc})") from None
        return obj

    # -- subclass hooks ---------------------------------------------------------------
    def _initialize(self) -> None:
        raise NotImplementedError

    def _update(self, costs: np.ndarray, best_index: int | None) -> None:
        raise NotImplementedError

    def _propose(self) -> None:
        raise NotImplementedError

    def _candidates(self) -> np.ndarray:
        raise NotImplementedError

    def _extra_state(self) -> dict:
        return {}

    def _load_extra_state(self, extra: dict) -> None:
        pass

    def _uniform(self, n: int) -> np.ndarray:
        """``n`` points uniform in the box, drawn as ``rand(n, d) * (ub - lb) + lb``."""
        x = self._rng.random((n, self.dim)) * (self._ub - self._lb) + self._lb
        return np.clip(x, self._lb, self._ub, out=x)  # guards only against rounding

    def __repr__(self) -> str:
        opts = "".join(f", {k}={v!r}" for k, v in self.options().items())
        return (f"{type(self).__name__}(dim={self.dim}, population={self._n}, "
                f"iterations={self._iterations}{opts}; iteration={self._iteration}, "
                f"best_cost={self._best_cost!r})")
