"""`emit/spec`: a Machine's IR printed by `lang.printer`; exports reload to the same tables."""

from __future__ import annotations

from pathlib import Path

import pytest

import cra_lang
from cra_lang.analysis.equivalence import compare
from cra_lang.analysis.trap_state import trap_state_machine, trap_state_spec
from cra_lang.emit.spec import machine_to_ir, machine_to_spec
from cra_lang.lang.check import check
from cra_lang.lang.parser import parse

ROOT = Path(__file__).resolve().parents[2]
SPECS = sorted((ROOT / "specs").rglob("*.cra"))


def test_export_text() -> None:
    m = cra_lang.load_machine("machine m\nhorizon 4\npropositions a, b\ncounters n = 1\n"
                              "states u\naccept ok\nstart u\n"
                              "u -> u otherwise\nu -> ok on a and n != 0 do n -= 1 reward 2\n"
                              "u -> u on b and not a do n += 3\n")
    assert machine_to_spec(m, "exported\nby a test") == (
        "# exported\n# by a test\nmachine m\nhorizon 4\npropositions a, b\ncounters n = 1\n"
        "states u\naccept ok\nstart u\n\n"
        "u -> ok on a and n != 0 do n -= 1 reward 2\nu -> u on b and not a do n += 3\n"
        "u -> u otherwise\n")
    spec = machine_to_ir(m)
    assert [t.guard is None for t in spec.transitions] == [False, False, True]


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_trap_state_export_reloads_to_the_same_machine(path: Path) -> None:
    """Same states (regrouped by kind in the text; the rejecting states nothing reaches are
    left out), same rewards and terminations, and the text checks without a warning."""
    m = cra_lang.load_machine(path)
    t = trap_state_machine(m, -2.5)
    text = trap_state_spec(m, -2.5)
    again = cra_lang.load_machine(text)
    kinds = {s: k for s, k in zip(t.states, t.kinds, strict=True) if s in again.states}
    assert dict(zip(again.states, again.kinds, strict=True)) == kinds
    left_out = {s for s, k in zip(t.states, t.kinds, strict=True) if k == "reject"}
    assert set(t.states) - set(again.states) <= left_out | {t.states[-1]}  # and the trap
    assert compare(t, again, 12).difference is None
    assert [d.message for d in check(parse(text))] == []


def test_the_plain_export_keeps_every_state() -> None:
    t = trap_state_machine(cra_lang.load_machine(ROOT / "specs/letterworld/anbcn.cra"))
    assert set(cra_lang.load_machine(machine_to_spec(t)).states) == set(t.states)
