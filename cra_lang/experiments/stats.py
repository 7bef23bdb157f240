"""Bootstrap confidence intervals over independent runs (Bester 2024, Section 4.5.1, App. B).

Seeds are the unit of resampling: each resample draws n runs with replacement and the statistic
is recomputed; the interval is the (α/2, 1 − α/2) percentiles of the m resampled statistics.
Curves are resampled as whole rows, so every time point of one resample uses the same seeds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Interval:
    mean: float
    low: float
    high: float
    n: int

    def to_dict(self) -> dict[str, float | int]:
        return {"mean": self.mean, "low": self.low, "high": self.high, "n": self.n}


def _resample_means(values: np.ndarray, n_resamples: int, rng: np.random.Generator
                    ) -> np.ndarray:
    n = values.shape[0]
    idx = rng.integers(0, n, size=(n_resamples, n))
    return values[idx].mean(axis=1)


def bootstrap_ci(values, n_resamples: int = 10_000, confidence: float = 0.95,
                 seed: int = 0) -> Interval:
    """Mean of `values` (one per run) with a percentile-bootstrap interval."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if v.size == 0:
        raise ValueError("no values to bootstrap")
    if not 0.0 < confidence < 1.0:
        raise ValueError("confidence must lie in (0, 1)")
    means = _resample_means(v, n_resamples, np.random.default_rng(seed))
    a = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(means, [a, 1.0 - a])
    return Interval(float(v.mean()), float(lo), float(hi), int(v.size))


def bootstrap_band(curves, n_resamples: int = 10_000, confidence: float = 0.95,
                   seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mean, low, high) per time point of curves [runs, T], resampling runs."""
    c = np.asarray(curves, dtype=np.float64)
    if c.ndim != 2 or c.shape[0] == 0:
        raise ValueError("curves must be a non-empty [runs, T] array")
    means = _resample_means(c, n_resamples, np.random.default_rng(seed))  # [m, T]
    a = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(means, [a, 1.0 - a], axis=0)
    return c.mean(axis=0), lo, hi
