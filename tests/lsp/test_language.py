"""`lsp/language`, the protocol-free part of the editor server: which names completion offers
in which context, what is declared where, and keywords taken from the grammar."""

from __future__ import annotations

from pathlib import Path

import pytest

from cra_lang.lsp import language

ROOT = Path(__file__).resolve().parents[2]
DENSE = (ROOT / "specs/puckworld/t1t2t3_dense.cra").read_text()


def _labels(line: str) -> set[str]:
    spec, _ = language.diagnostics(DENSE, "d.cra")
    assert spec is not None
    text = DENSE + line
    n = text.count("\n") + 1
    return {c.label for c in language.completions(text, n, len(line) + 1,
                                                  language.symbols(spec))}


@pytest.mark.parametrize(("line", "expected", "absent"), [
    ("u0 -> ", {"u0", "u1", "u2", "done", "fail"}, {"T1", "on"}),
    ("u0 -> u1 ", {"on", "otherwise"}, {"u0"}),
    ("u0 -> u1 on ", {"T1", "E", "n1", "not", "true"}, {"u0", "agent"}),
    ("u0 -> u1 on T1 ", {"and", "or", "do", "reward"}, {"T1"}),
    ("u0 -> u1 on T1 and (", {"T2", "n3"}, {"done"}),
    ("u0 -> u1 on T1 do ", {"n1", "n2", "n3"}, {"T1"}),
    ("u0 -> u1 on T1 do n1 -= 1, ", {"n1"}, {"T1"}),
    ("u0 -> u1 on T1 reward -", {"agent", "t1", "dist", "abs"}, {"T1", "n1"}),
    ("u0 -> u1 otherwise ", {"do", "reward"}, {"T1"}),
    ("start ", {"u0", "done"}, {"T1"}),
    ("propositions X", set(), {"T1", "u0"}),
    ("propositions X ", {"exclusive"}, {"T1"}),
    ("", {"machine", "states", "u0", "reward"}, set()),
    ("u0 -> u1 on T1 # a comment ", set(), {"T1", "and"}),
])
def test_completion_by_context(line: str, expected: set[str], absent: set[str]) -> None:
    got = _labels(line)
    assert expected <= got and not absent & got, got


def test_symbols_and_word_at() -> None:
    spec, _ = language.diagnostics(DENSE, "d.cra")
    syms = language.symbols(spec)
    assert syms["agent"].detail == "feature[2] in [0, 1]"
    assert syms["n1"].detail == "counter, starts at 10"
    assert syms["u0"].detail == "start state" and syms["fail"].detail == "rejecting state"
    line = DENSE.split("\n").index("states u0, u1, u2") + 1
    assert language.word_at(DENSE, line, 9)[0] == "u0"
    assert language.word_at(DENSE, 1, 5) is None  # inside the header comment


def test_scanned_names_of_a_document_that_does_not_parse() -> None:
    text = "propositions a, b\ncounters n = 2, m  # c\nstates s0 start s0 accept done\ns0 ->"
    syms = language.scan_symbols(text)
    assert {s: syms[s].kind for s in syms} == {"a": "proposition", "b": "proposition",
                                                "n": "counter", "m": "counter",
                                                "s0": "state"}


def test_keywords_come_from_the_grammar() -> None:
    kws = language.keywords()
    assert {"machine", "on", "otherwise", "exclusive", "in", "true"} <= set(kws)
    assert "->" not in kws and "NAME" not in kws
