"""`cra bench ltlf` on a tiny budget: it runs (with MONA where installed), reports every case,
and a disagreement with MONA stops it before timing.  No timing is asserted."""

from __future__ import annotations

import pytest

from cra_lang.bench import ltlf as bench
from cra_lang.bench.common import BenchError
from cra_lang.cli.main import main


def test_runs_without_mona():
    res = bench.run_benchmark(["office", "until"], repeats=1, mona=False, say=lambda m: None)
    assert [(r["family"], r["n"]) for r in res["cases"]][:2] == [("office", 1), ("office", 2)]
    assert all(r["seconds"] > 0 for r in res["cases"])
    assert "| office | 1 | 4 |" in bench.format_report(res)


def test_formulas_of_the_families():
    assert bench.formula("seq", 3) == "F(p1 & F(p2 & F(p3)))"
    assert bench.formula("until", 3) == "p1 U (p2 U (p3))"
    assert bench.formula("next", 2) == "G(p -> X X q)"


@pytest.mark.skipif(bench.mona_available() is not None, reason="needs mona and ltlf2dfa")
def test_a_disagreement_with_mona_stops_the_benchmark(monkeypatch):
    res = bench.run_benchmark(["office"], repeats=1, say=lambda m: None)
    assert all(r["same_language"] and r["mona_nonempty"] == r["states"] for r in res["cases"])
    monkeypatch.setattr(bench, "same_language", lambda a, b: [0, 0])
    with pytest.raises(BenchError, match="accept different traces"):
        bench.run_benchmark(["office"], repeats=1, say=lambda m: None)


def test_cli_flags(capsys):
    assert main(["bench", "ltlf", "--", "--only", "nope"]) == 2
    assert "use seq" in capsys.readouterr().err
    assert main(["bench", "ltlf", "--", "--only", "office", "--repeats", "1", "--no-mona"]) == 0
    assert "| office | 4 | 6 |" in capsys.readouterr().out
