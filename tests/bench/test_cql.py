"""The CQL benchmark trains every case on a tiny budget, after verifying pycrm's side."""

from __future__ import annotations

import pytest

pytest.importorskip("pycrm.automaton")
pytest.importorskip("gymnasium")

from cra_lang.bench import cql
from cra_lang.bench.common import BenchError


def test_tiny_run_reports_every_case():
    res = cql.run_benchmark(repeats=1, steps=150, verify_steps=200)
    assert set(res["cases"]) == {cql.PYCRM_CASE, *cql.OURS}
    pycrm = res["cases"][cql.PYCRM_CASE]
    assert pycrm["vs_pycrm"] == 1.0 and pycrm["updates_per_step"] == 12.0
    assert all(row["steps_per_s"] > 0 for row in res["cases"].values())
    assert res["verified"]["trace_steps"] > 0 and res["verified"]["letterworld_steps"] == 200
    assert "updates/step" in cql.format_report(res)


def test_nothing_is_timed_when_the_sides_disagree(monkeypatch):
    def disagree(*_a, **_k):
        raise BenchError("machines disagree")

    timed: list[str] = []
    monkeypatch.setattr(cql, "verify_letterworld", disagree)
    monkeypatch.setattr(cql, "pycrm_run", lambda *a: timed.append("pycrm") or 1.0)
    monkeypatch.setattr(cql, "ours_run", lambda *a: timed.append("ours") or 1.0)
    with pytest.raises(BenchError, match="disagree"):
        cql.run_benchmark(repeats=1, steps=10, verify_steps=10)
    assert timed == []
