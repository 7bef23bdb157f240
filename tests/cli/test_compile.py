"""`cra compile`: the emitted forms and exit codes."""

from __future__ import annotations

import json
from pathlib import Path

from cra_lang.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
ANBCN = str(ROOT / "specs/letterworld/anbcn.cra")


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


def test_compile_of_a_bad_spec_exits_1_without_traceback(tmp_path, capsys):
    spec = tmp_path / "bad.cra"
    spec.write_text("machine b\nstates s\nstart s\naccept d\ns -> d on q\n")
    assert main(["compile", str(spec)]) == 1
    err = capsys.readouterr().err
    assert "unknown proposition 'q'" in err and "Traceback" not in err
