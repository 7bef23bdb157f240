"""`cra simulate`: traces, their tokens and exit codes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cra_lang.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
ANBCN = str(ROOT / "specs/letterworld/anbcn.cra")


def test_simulate_json(capsys):
    assert main(["simulate", ANBCN, "--trace", "A A B C C -", "--json"]) == 0
    steps = json.loads(capsys.readouterr().out)
    assert [s["state"] for s in steps] == ["u0", "u0", "u1", "u1", "u1", "done"]
    assert steps[-1] == {"label": "-", "state": "done", "counters": {"n": 0}, "reward": 1.0,
                         "terminal": True}
    assert set(steps[0]) == {"label", "state", "counters", "reward", "terminal"}


def test_simulate_text(capsys):
    assert main(["simulate", ANBCN, "--trace", "A B C -"]) == 0
    out = capsys.readouterr().out
    assert "accept" in out and "return 1" in out


@pytest.mark.parametrize(("trace", "why"), [
    ("A+B", "exclusive"), ("D", "unknown proposition 'D'"), ("A++B", "malformed"),
    ("a", "unknown proposition 'a'"), ("A+A", "named twice"), ("+", "malformed"),
    ("A -  B+", "malformed"),
])
def test_simulate_bad_tokens_are_one_line_usage_errors(trace, why, capsys):
    assert main(["simulate", ANBCN, "--trace", trace]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --trace: trace token ") and why in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_simulate_empty_trace_is_zero_steps(capsys):
    assert main(["simulate", ANBCN, "--trace", "", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == []


def test_simulate_refuses_feature_rewards(tmp_path, capsys):
    spec = tmp_path / "f.cra"
    spec.write_text("machine f\npropositions p\nfeatures x in [0, 1]\nstates s\nstart s\n"
                    "accept d\ns -> d on p reward 1\ns -> s otherwise reward -x\n")
    assert main(["simulate", str(spec), "--trace", "-"]) == 1
    assert "needs environment features" in capsys.readouterr().err
