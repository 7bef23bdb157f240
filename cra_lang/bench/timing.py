"""Interleaved, repeated timing of several workloads, summarised by the median.

Shared machines are noisy: a burst of load slows whatever runs during it.  Running every
workload once per round, round after round, spreads that noise over all of them, so ratios of
medians taken in the same run compare like with like.  Every benchmark in cra_lang.bench times
through this module, in one of two forms:

  * `interleaved`: a side-effect-free call, repeated; its inner repeat count is calibrated once
    (as timeit's autorange does) and then held fixed across rounds;
  * `interleaved_runs`: a whole run that builds its own state (a fresh agent, a fresh env) and
    times only its own inner loop, once per round, given the round number as its seed.

`on_round(done, total)` is called after each round, so a caller can show progress.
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
    number: int  # calls per measurement (1 for a self-timed run)
    samples: tuple[float, ...]  # seconds per call (per unit of work for a run), one per round

    @property
    def median(self) -> float:
        return statistics.median(self.samples)

    @property
    def rate(self) -> float:
        """Calls (units of work) per second at the median."""
        return 1.0 / self.median


Progress = Callable[[int, int], None]  # (rounds done, rounds in all)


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


def _rounds(measures: Mapping[str, Callable[[int], float]], repeats: int,
            on_round: Progress | None) -> dict[str, tuple[float, ...]]:
    """`repeats` rounds of every measure in a fixed order; each gets the round number."""
    if repeats < 1:
        raise ValueError("repeats must be at least 1")
    samples: dict[str, list[float]] = {name: [] for name in measures}
    for r in range(repeats):
        for name, measure in measures.items():
            samples[name].append(measure(r))
        if on_round is not None:
            on_round(r + 1, repeats)
    return {name: tuple(v) for name, v in samples.items()}


def interleaved(workloads: Mapping[str, Callable[[], object]], repeats: int,
                min_time: float, on_round: Progress | None = None) -> dict[str, Timing]:
    """Time each workload `repeats` times, one of each per round, in a fixed order."""
    if repeats < 1:
        raise ValueError("repeats must be at least 1")
    numbers = {name: calibrate(fn, min_time) for name, fn in workloads.items()}
    measures = {name: (lambda _r, fn=fn, n=numbers[name]: _measure(fn, n))
                for name, fn in workloads.items()}
    samples = _rounds(measures, repeats, on_round)
    return {name: Timing(name, numbers[name], samples[name]) for name in workloads}


def interleaved_runs(runs: Mapping[str, Callable[[int], float]], repeats: int,
                     on_round: Progress | None = None) -> dict[str, Timing]:
    """Run each `run(round)` once per round; each returns its seconds per unit of work.

    A run times only its own inner loop (set-up excluded) with the collector left on, since
    training allocates as it goes; the round number is its seed, so every round differs alike.
    """
    samples = _rounds(runs, repeats, on_round)
    return {name: Timing(name, 1, samples[name]) for name in runs}
