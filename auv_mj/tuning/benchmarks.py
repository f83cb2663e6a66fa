"""Standard test functions, vectorised over leading batch axes.

Every function takes ``x`` of shape ``(..., d)`` and returns costs of shape
``(...)`` (a 0-d numpy float for a single point), so the same function serves
``fun(x)`` row by row and ``fun(X)`` on a whole ``(N, d)`` population.

Domains are the usual ones (Surjanovic & Bingham, *Virtual Library of
Simulation Experiments*, sfu.ca/~ssurjano; Mirjalili et al. 2017, table of
unimodal/multimodal functions for the sphere):

========== ============================ ============================= ==========
function   definition                   domain (per coordinate)       minimum
========== ============================ ============================= ==========
sphere     sum x_i^2                    [-100, 100] (SSA paper's F1)  0 at 0
rastrigin  10 d + sum(x_i^2 - 10 cos 2 pi x_i)  [-5.12, 5.12]          0 at 0
rosenbrock sum 100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2  [-5, 10], d >= 2  0 at 1
ackley     -20 exp(-0.2 sqrt(mean x_i^2)) - exp(mean cos 2 pi x_i) + 20 + e
                                        [-32.768, 32.768]             0 at 0
========== ============================ ============================= ==========

The Rosenbrock domain is deliberately not centred on its minimiser (and has
``lb != 0``, which exercises SSA's leader-step asymmetry).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["BENCHMARKS", "Benchmark", "ackley", "rastrigin", "rosenbrock", "sphere"]

RASTRIGIN_A = 10.0
ACKLEY_A, ACKLEY_B, ACKLEY_C = 20.0, 0.2, 2.0 * np.pi
ROSENBROCK_B = 100.0


def _points(x) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim < 1 or x.shape[-1] < 1:
        raise ValueError(f"x must have shape (..., d) with d >= 1 (got {x.shape})")
    return x


def sphere(x) -> np.ndarray:
    """Sphere ``f(x) = sum_i x_i^2``; minimum 0 at the origin."""
    x = _points(x)
    return np.sum(x * x, axis=-1)


def rastrigin(x) -> np.ndarray:
    """Rastrigin ``f(x) = 10 d + sum_i (x_i^2 - 10 cos(2 pi x_i))``; minimum 0 at the origin."""
    x = _points(x)
    return RASTRIGIN_A * x.shape[-1] + np.sum(x * x - RASTRIGIN_A * np.cos(2.0 * np.pi * x), axis=-1)


def rosenbrock(x) -> np.ndarray:
    """Rosenbrock ``f(x) = sum_{i<d} 100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2``; minimum 0 at ones (d >= 2)."""
    x = _points(x)
    if x.shape[-1] < 2:
        raise ValueError(f"rosenbrock needs d >= 2 (got shape {x.shape})")
    a, b = x[..., :-1], x[..., 1:]
    return np.sum(ROSENBROCK_B * (b - a * a) ** 2 + (1.0 - a) ** 2, axis=-1)


def ackley(x) -> np.ndarray:
    """Ackley ``-20 exp(-0.2 sqrt(mean x^2)) - exp(mean cos(2 pi x)) + 20 + e``; minimum 0 at the origin.

    In floating point the value at the origin is about 4.4e-16, not exactly 0.
    """
    x = _points(x)
    r = np.sqrt(np.mean(x * x, axis=-1))
    c = np.mean(np.cos(ACKLEY_C * x), axis=-1)
    return -ACKLEY_A * np.exp(-ACKLEY_B * r) - np.exp(c) + ACKLEY_A + np.e


@dataclass(frozen=True)
class Benchmark:
    """A test function with its standard domain and global minimum.

    Attributes
    ----------
    name : str
    function : callable
        ``function(x)`` for ``x`` of shape ``(..., d)``.
    lower, upper : float
        The domain ``[lower, upper]^d``.
    f_min : float
        The global minimum value.
    x_min_coord : float
        Every coordinate of the global minimiser.
    min_dim : int
        Smallest dimension for which the function is defined.
    """

    name: str
    function: Callable[[np.ndarray], np.ndarray]
    lower: float
    upper: float
    f_min: float
    x_min_coord: float
    min_dim: int = 1

    def __call__(self, x):
        return self.function(x)

    def bounds(self, dim: int) -> list[tuple[float, float]]:
        """``[(lower, upper)] * dim``, scipy-style."""
        self._check_dim(dim)
        return [(self.lower, self.upper)] * dim

    def x_min(self, dim: int) -> np.ndarray:
        """The global minimiser in `dim` dimensions."""
        self._check_dim(dim)
        return np.full(dim, self.x_min_coord)

    def _check_dim(self, dim):
        if int(dim) != dim or dim < self.min_dim:
            raise ValueError(f"{self.name} needs an integer dim >= {self.min_dim} (got {dim!r})")


#: name -> Benchmark
BENCHMARKS: dict[str, Benchmark] = {
    "sphere": Benchmark("sphere", sphere, -100.0, 100.0, 0.0, 0.0),
    "rastrigin": Benchmark("rastrigin", rastrigin, -5.12, 5.12, 0.0, 0.0),
    "rosenbrock": Benchmark("rosenbrock", rosenbrock, -5.0, 10.0, 0.0, 1.0, min_dim=2),
    "ackley": Benchmark("ackley", ackley, -32.768, 32.768, 0.0, 0.0),
}
