"""Parser: IR shape, locations, and the syntax accepted by the grammar."""

from __future__ import annotations

import pytest

from cra_lang.lang import ir
from cra_lang.lang.diagnostics import CraError
from cra_lang.lang.parser import parse
from cra_lang.lang.printer import format_guard, format_term

HEAD = "machine m\npropositions a, b\ncounters n = 2, k\nstates s\nstart s\naccept d\n"


def test_locations_point_at_the_text():
    spec = parse(HEAD + "s -> d on a and n != 0 do n -= 1, k += 3 reward 1\n", "f.cra")
    t = spec.transitions[0]
    assert (t.loc.line, t.loc.column) == (7, 1)
    assert (t.target_loc.line, t.target_loc.column) == (7, 6)
    assert isinstance(t.guard, ir.GAnd)
    assert t.guard.args[1] == ir.GZero("n", False, t.guard.args[1].loc)
    assert t.guard.args[1].loc.column == 17
    assert [(u.counter, u.amount) for u in t.updates] == [("n", -1), ("k", 3)]
    assert spec.counters[0].initial == 2 and spec.counters[1].initial == 0


def test_precedence_and_flattening():
    g = parse(HEAD + "s -> d on not a or a and b or true\n").transitions[0].guard
    assert isinstance(g, ir.GOr) and len(g.args) == 3
    assert format_guard(g) == "not a or a and b or true"
    g = parse(HEAD + "s -> d on not (a or b) and (n == 0 or k != 0)\n").transitions[0].guard
    assert format_guard(g) == "not (a or b) and (n == 0 or k != 0)"


def test_terms_parse_with_precedence():
    spec = parse(HEAD.replace("counters", "features p[2] in [0, 1], q[2] in [-1, 1]\ncounters")
                 + "s -> d on a reward -dist(p, q) ^ 2 / 4 + max(p[0], 0.5, -3e-1)\n")
    assert format_term(spec.transitions[0].reward) == "-dist(p, q) ^ 2 / 4 + max(p[0], 0.5, -0.3)"


def test_otherwise_rule():
    t = parse(HEAD + "s -> s otherwise reward -1\n").transitions[0]
    assert t.guard is None and t.is_default


def test_comments_and_free_layout():
    spec = parse("# c\nmachine m # name\npropositions a\nstates s start s accept d\n"
                 "s -> d\n  on a\ns -> s otherwise\n")
    assert [s.name for s in spec.states] == ["s", "d"] and len(spec.transitions) == 2


def test_syntax_error_is_located():
    with pytest.raises(CraError) as e:
        parse("machine m\nstates s s\n", "k.cra")
    assert "k.cra:2:10: syntax error" in str(e.value)


def test_long_proposition_names():
    spec = parse("machine m\npropositions coffee_machine, office2 exclusive\nstates s\nstart s\n"
                 "accept d\ns -> d on coffee_machine\ns -> s otherwise\n")
    assert spec.exclusive and [p.name for p in spec.propositions] == ["coffee_machine", "office2"]
