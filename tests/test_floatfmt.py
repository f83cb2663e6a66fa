"""`auv_mj.io.floatfmt`: the compiled ``"%.10g"`` writes exactly Python's text, value for value."""

from __future__ import annotations

import numpy as np
import pytest

from auv_mj.io import floatfmt


def _python(data: np.ndarray) -> bytes:
    return "".join(",".join("%.10g" % v for v in row) + "\n" for row in data.tolist()).encode()  # noqa: UP031


def _cases(n: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(1)
    ties = [float(k * 10 + 5) * 10.0 ** int(p) for k, p in zip(rng.integers(10**9, 10**10, n // 20),
                                                                rng.integers(-3, 9, n // 20), strict=True)]
    ties += [2.0 ** -k for k in range(60)] + [5.0 ** k for k in range(30)]    # exact halves at the 11th digit
    edges = [12345678905.0, 0.5, 1.5, 2.5, 9999999999.5, 999999999.95, 0.00009999999999, 0.0001, 0.00001,
             1e16, 1e10, 9999999999.0, 1e-17, 4e18, 3.99999e18, 1.00000000005, 0.1, 0.2, 0.3]
    near = np.concatenate([10.0 ** np.arange(-20, 22) * f for f in (1.0, 1 - 1e-16, 1 + 2e-16, 0.99999999995,
                                                                      0.999999999949, 0.999999999951, 9.9999999995)])
    return {
        "normal": rng.normal(size=n),
        "log-uniform": np.exp(rng.uniform(np.log(1e-22), np.log(1e22), n)) * rng.choice([-1.0, 1.0], n),
        "any bits": rng.integers(0, 2**63, n, dtype=np.int64).view(np.float64),
        "integers": rng.integers(-10**12, 10**12, n).astype(float),
        "ties and edges": np.array(ties + edges),
        "rounded": np.round(rng.uniform(-1000, 1000, n), 3),
        "times": np.arange(n) * 0.05,
        "special": np.array([np.nan, -np.nan, np.inf, -np.inf, 0.0, -0.0, 5e-324, 2.2250738585072014e-308,
                             1.7976931348623157e308, 1e-300, -1e300]),
        "near powers of ten": near,
    }


@pytest.mark.parametrize("name", list(_cases(10)))
def test_the_compiled_format_is_pythons(name):
    v = _cases(60_000)[name]
    for m in (7, 1):
        d = v[: v.size // m * m].reshape(-1, m)
        assert floatfmt.format_rows(d) == _python(d)


def test_an_empty_or_odd_table():
    assert floatfmt.format_rows(np.zeros((0, 3))) == b""
    assert floatfmt.format_rows(np.array([[1.0, -2.5]])) == b"1,-2.5\n"
    with pytest.raises(ValueError):
        floatfmt.format_rows(np.zeros(3))
