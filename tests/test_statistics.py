"""Statistics over seeds: bootstrap CI coverage, paired tests, Holm, ties, stats.csv columns."""

import numpy as np
import pytest
from scipy import stats as sps

from auv_mj.experiments import statistics as st


def test_bootstrap_ci_of_the_median_covers_the_true_median_at_about_the_nominal_rate():
    # lognormal(0, 0.5): true median exp(0) = 1. 300 samples of n = 60 -> coverage std ~1.3 %;
    # the percentile bootstrap of a median is known to undercover slightly at small n
    rng = np.random.default_rng(1)
    hits = 0
    trials = 300
    for _ in range(trials):
        x = rng.lognormal(0.0, 0.5, 60)
        lo, hi = st.bootstrap_median_ci(x, rng, resamples=500)
        hits += lo <= 1.0 <= hi
    assert 0.90 <= hits / trials <= 0.99


def test_paired_test_agrees_with_scipy_and_holm_is_the_textbook_step_down():
    rng = np.random.default_rng(2)
    a = rng.normal(1.0, 0.1, 40)
    b = a + rng.normal(0.02, 0.05, 40)
    assert st.wilcoxon_p(a, b) == pytest.approx(sps.wilcoxon(a, b).pvalue, rel=1e-12)
    assert st.wilcoxon_p(a, a) == 1.0
    # Holm: sorted p (0.01, 0.02, 0.04) with m = 3 -> (0.03, 0.04, 0.04)
    np.testing.assert_allclose(st.holm([0.04, 0.01, 0.02]), [0.04, 0.03, 0.04])
    np.testing.assert_allclose(st.holm([0.5, 0.9]), [1.0, 1.0])


def _samples(values, study="s", scenario="sc"):
    return [st.Sample(study, scenario, c, k, {"rmse": {"y_e": v, "x_e": v}, "saturation_fraction": 0.0}, False)
            for c, vals in values.items() for k, v in enumerate(vals)]


def test_identical_controllers_are_tied_and_a_clear_difference_is_not():
    rng = np.random.default_rng(3)
    base = rng.lognormal(0, 0.3, 30)
    values = {"a": base, "b": base.copy(), "c": base * 1.5}
    stats, comps, ranks = st.summarize(_samples(values), metrics=("rmse_y",))
    verdict = {(c["a"], c["b"]): c["verdict"] for c in comps}
    assert verdict["a", "b"] == "tied"
    assert verdict["a", "c"] == "a" and verdict["b", "c"] == "b"
    assert ranks["s", "sc", "rmse_y"] in ("a ~ b < c", "b ~ a < c")
    md = st.stats_markdown(stats, ranks, "s", ("rmse_y",))
    assert "~" in md and "tied" in md


def test_describe_counts_diverged_runs_as_failures_and_keeps_never_reached():
    rng = np.random.default_rng(0)
    d = st.describe([1.0, 2.0, 3.0, np.inf], failures=1, rng=rng)
    assert d["n"] == 4 and d["worst"] == np.inf and d["median"] in (2.0, 3.0) and d["failures"] == 1
    d = st.describe([np.nan, np.nan], failures=2, rng=rng)   # all diverged (summarize passes NaN)
    assert d["n"] == 0 and d["failures"] == 2
    x = np.arange(1.0, 101.0)
    d = st.describe(x, 0, rng)
    assert d["median"] == 50.5 and d["iqr"] == pytest.approx(49.5) and d["p95"] == pytest.approx(95.05)
    assert d["ci_low"] < 50.5 < d["ci_high"] and d["worst"] == 100.0


def test_stats_csv_has_exactly_the_contract_columns(tmp_path):
    stats, comps, _ = st.summarize(_samples({"a": [1.0, 2.0, 3.0], "b": [2.0, 3.0, 4.0]}), metrics=("rmse_y",))
    st.write_stats(stats, comps, tmp_path)
    head = (tmp_path / "stats.csv").read_text().splitlines()[0]
    assert head == "study,scenario,controller,metric,n,median,mean,iqr,ci_low,ci_high,p95,worst,failures"
