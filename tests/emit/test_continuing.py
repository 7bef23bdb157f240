"""Emitters carry a continuing task: JSON, the .cra printer (round trip) and the RM text."""

from __future__ import annotations

import json

from cra_lang.api import load_machine
from cra_lang.cli.compile import emit
from cra_lang.emit.rm_text import machine_to_rm_text
from cra_lang.emit.spec import machine_to_spec
from cra_lang.lang.rm_front import import_rm

SPEC = """\
machine loop
horizon 10
continuing success >= 1.5
propositions a, b
states u0, u1
start u0
reject fail
u0 -> u1 on a and not b
u0 -> fail on b
u0 -> u0 otherwise
u1 -> u0 on b reward 1
u1 -> u1 otherwise
"""


def test_json_records_continuing_and_the_threshold():
    d = json.loads(emit(load_machine(SPEC), "json"))
    assert d["continuing"] is True and d["success_return"] == 1.5 and d["accept"] == []
    assert d["params"] == {}


def test_cra_printer_round_trip():
    m = load_machine(SPEC)
    text = machine_to_spec(m)
    assert "\ncontinuing success >= 1.5\n" in text
    again = load_machine(text)
    assert again.continuing and again.success_return == 1.5
    assert (again.next_state == m.next_state).all() and machine_to_spec(again) == text


def test_rm_text_round_trip_is_continuing():
    m = load_machine(SPEC)
    rm = machine_to_rm_text(m)
    assert "# continuing task: no accepting state; success when the return >= 1.5" in rm
    notices: list[str] = []
    back = import_rm(rm, "loop.txt", propositions=list(m.propositions), notices=notices)
    assert "\ncontinuing\n" in back and notices
    assert (load_machine(back).next_state[:2] == m.next_state[:2]).all()


def test_python_and_dot_emitters_accept_a_continuing_machine():
    m = load_machine(SPEC)
    assert "ACCEPTING = frozenset()" in emit(m, "python")
    assert "digraph" in emit(m, "dot")
