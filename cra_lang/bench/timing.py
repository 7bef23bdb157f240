"""Interleaved, repeated timing of several workloads, summarised by the median.

Shared machines are noisy: a burst of load slows whatever runs during it.  Running every
workload once per round, round after round, spreads that noise over all of them, so ratios of
medians taken in the same run compare like with like.  Each workload's inner repeat count is
calibrated once (as timeit's autorange does) and then held fixed across rounds.
"""

from __future__ import annotations

import gc
import statistics
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class Timing:
    """Seconds per call of one workload: every round's figure and their median."""

    name: str
    number: int  # calls per measurement
    samples: tuple[float, ...]  # seconds per call, one per round

    @property
    def median(self) -> float:
        return statistics.median(self.samples)


def _measure(fn: Callable[[], object], number: int) -> float:
    """Seconds per call of `fn` over `number` calls, with the collector off (as timeit)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        start = time.perf_counter()
        for _ in range(number):
            fn()
        elapsed = time.perf_counter() - start
    finally:
        if enabled:
            gc.enable()
    return elapsed / number


def calibrate(fn: Callable[[], object], min_time: float) -> int:
    """Smallest power of two of calls that takes at least `min_time` seconds."""
    number = 1
    while True:
        if _measure(fn, number) * number >= min_time or number >= 1 << 30:
            return number
        number *= 2


def interleaved(workloads: Mapping[str, Callable[[], object]], repeats: int,
                min_time: float) -> dict[str, Timing]:
    """Time each workload `repeats` times, one of each per round, in a fixed order."""
    if repeats < 1:
        raise ValueError("repeats must be at least 1")
    numbers = {name: calibrate(fn, min_time) for name, fn in workloads.items()}
    samples: dict[str, list[float]] = {name: [] for name in workloads}
    for _ in range(repeats):
        for name, fn in workloads.items():
            samples[name].append(_measure(fn, numbers[name]))
    return {name: Timing(name, numbers[name], tuple(samples[name])) for name in workloads}
