"""The CLI contract other tools rely on: outputs, JSON keys and exit codes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cra_lang.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
ANBCN = str(ROOT / "specs/letterworld/anbcn.cra")


def test_check_ok(capsys):
    assert main(["check", ANBCN]) == 0
    assert "ok" in capsys.readouterr().out


def test_compile_json_contract(capsys):
    assert main(["compile", ANBCN, "--emit", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("name", "propositions", "counters", "states", "start", "accept", "reject",
                "transitions"):
        assert key in data
    assert data["name"] == "anbcn"
    assert data["accept"] == ["done"] and data["reject"] == ["fail"]
    assert data["transitions"] == 8


def test_compile_dot_marks_terminals(capsys):
    assert main(["compile", ANBCN, "--emit", "dot"]) == 0
    dot = capsys.readouterr().out
    assert dot.startswith("digraph")
    assert '"done" [shape=doublecircle' in dot and '"fail" [shape=doubleoctagon' in dot
    assert "n += 1" in dot and "r = 1" in dot


def test_compile_summary_to_file(tmp_path):
    out = tmp_path / "s.txt"
    assert main(["compile", ANBCN, "-o", str(out)]) == 0
    assert "machine anbcn" in out.read_text()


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


@pytest.mark.parametrize("trace", ["A+B", "D", "A++B", "a"])
def test_simulate_bad_tokens(trace, capsys):
    assert main(["simulate", ANBCN, "--trace", trace]) == 1
    assert "error: trace token 1" in capsys.readouterr().err


def test_simulate_refuses_feature_rewards(tmp_path, capsys):
    spec = tmp_path / "f.cra"
    spec.write_text("machine f\npropositions p\nfeatures x in [0, 1]\nstates s\nstart s\n"
                    "accept d\ns -> d on p reward 1\ns -> s otherwise reward -x\n")
    assert main(["simulate", str(spec), "--trace", "-"]) == 1
    assert "needs environment features" in capsys.readouterr().err


def test_missing_file_is_a_diagnostic(capsys):
    assert main(["check", "no/such/file.cra"]) == 1
    assert "no/such/file.cra:1:1: error: cannot read spec" in capsys.readouterr().err


def test_compile_of_a_bad_spec_exits_1_without_traceback(tmp_path, capsys):
    spec = tmp_path / "bad.cra"
    spec.write_text("machine b\nstates s\nstart s\naccept d\ns -> d on q\n")
    assert main(["compile", str(spec)]) == 1
    err = capsys.readouterr().err
    assert "unknown proposition 'q'" in err and "Traceback" not in err


def test_usage_errors_exit_2():
    with pytest.raises(SystemExit) as e:
        main(["compile"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["frobnicate"])
    assert e.value.code == 2


def test_every_shipped_spec_checks_and_compiles(capsys):
    specs = sorted(str(p) for p in (ROOT / "specs").rglob("*.cra"))
    assert specs
    assert main(["check", *specs]) == 0
    for s in specs:
        assert main(["compile", s, "--emit", "json"]) == 0
