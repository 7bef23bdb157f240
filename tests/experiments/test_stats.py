"""Bootstrap confidence intervals: coverage of the mean, degenerate data, curve bands."""

from __future__ import annotations

import numpy as np
import pytest

from cra_lang.experiments.stats import bootstrap_band, bootstrap_ci


def test_constant_data_has_a_zero_width_interval():
    ci = bootstrap_ci([3.0] * 7)
    assert (ci.mean, ci.low, ci.high, ci.n) == (3.0, 3.0, 3.0, 7)


def test_interval_matches_the_normal_approximation_for_a_large_sample():
    x = np.random.default_rng(1).uniform(size=400)
    ci = bootstrap_ci(x, n_resamples=10_000)
    half = 1.96 * x.std(ddof=1) / np.sqrt(x.size)
    assert ci.low < x.mean() < ci.high
    assert ci.high - ci.low == pytest.approx(2 * half, rel=0.1)


def test_coverage_is_near_95_percent():
    rng = np.random.default_rng(7)
    hits = 0
    trials = 300
    for t in range(trials):
        x = rng.exponential(size=30)  # true mean 1, skewed: no Student-t symmetry
        ci = bootstrap_ci(x, n_resamples=2_000, seed=t)
        hits += ci.low <= 1.0 <= ci.high
    assert 0.88 <= hits / trials <= 0.99


def test_band_resamples_whole_runs():
    curves = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    mean, lo, hi = bootstrap_band(curves, n_resamples=2_000)
    assert np.allclose(mean, [0.0, 0.5, 1.0])
    assert np.allclose(lo, [0.0, 0.0, 1.0]) and np.allclose(hi, [0.0, 1.0, 1.0])


def test_bad_input_is_rejected():
    with pytest.raises(ValueError):
        bootstrap_ci([])
    with pytest.raises(ValueError):
        bootstrap_ci([1.0], confidence=1.5)
