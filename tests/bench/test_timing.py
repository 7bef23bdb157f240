"""The one timing helper: interleaved rounds, every sample kept, progress after each round."""

from __future__ import annotations

import pytest

from cra_lang.bench.timing import interleaved, interleaved_runs


def test_interleaved_timing_keeps_every_round():
    calls: list[str] = []
    t = interleaved({"a": lambda: calls.append("a"), "b": lambda: calls.append("b")},
                    repeats=3, min_time=1e-6)
    assert [len(t[k].samples) for k in "ab"] == [3, 3]
    assert t["a"].median > 0 and t["a"].rate == 1 / t["a"].median
    with pytest.raises(ValueError):
        interleaved({"a": lambda: None}, repeats=0, min_time=1e-6)


def test_runs_alternate_get_their_round_and_report_progress():
    order: list[tuple[str, int]] = []
    rounds: list[tuple[int, int]] = []

    def run(name: str, per_unit: float):
        def fn(r: int) -> float:
            order.append((name, r))
            return per_unit * (r + 1)
        return fn

    t = interleaved_runs({"x": run("x", 1.0), "y": run("y", 2.0)}, repeats=3,
                         on_round=lambda d, n: rounds.append((d, n)))
    assert order == [("x", 0), ("y", 0), ("x", 1), ("y", 1), ("x", 2), ("y", 2)]
    assert rounds == [(1, 3), (2, 3), (3, 3)]
    assert t["x"].samples == (1.0, 2.0, 3.0) and t["y"].median == 4.0 and t["x"].number == 1
    with pytest.raises(ValueError):
        interleaved_runs({"x": run("x", 1.0)}, repeats=0)
