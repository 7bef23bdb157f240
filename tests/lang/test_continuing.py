"""`continuing`: a task without a required accepting state (Definition 1 allows F = {})."""

from __future__ import annotations

import pytest

from cra_lang.lang.check import check
from cra_lang.lang.diagnostics import CraError
from cra_lang.lang.parser import parse
from cra_lang.lang.printer import format_spec

BODY = """\
machine m
propositions a, b
states u
start u
reject fail
u -> u on a reward 1
u -> fail on b and not a
u -> u otherwise
"""


def _codes(text: str) -> set[str]:
    return {d.code for d in check(parse(text, "m.cra")) if d.severity == "error"}


def test_without_continuing_an_accepting_state_is_required():
    assert _codes(BODY) == {"no-accept"}


def test_continuing_needs_no_accepting_state():
    assert _codes("continuing\n" + BODY) == set()
    spec = parse("continuing success >= 3\n" + BODY, "m.cra")
    assert spec.continuing is not None and spec.continuing.threshold == 3.0


def test_an_unreachable_accepting_state_is_fine_in_a_continuing_task():
    text = BODY.replace("reject fail", "reject fail\naccept done")
    assert _codes(text) == {"no-accept-reachable"}
    assert _codes("continuing\n" + text) == set()


def test_the_threshold_may_be_a_parameter():
    spec = parse("param T = 4\ncontinuing success >= T\n" + BODY, "m.cra", {"T": 7})
    assert spec.continuing.threshold == 7.0  # type: ignore[union-attr]
    with pytest.raises(CraError, match="unknown parameter 'T'"):
        parse("continuing success >= T\n" + BODY, "m.cra")


def test_a_second_continuing_is_a_duplicate():
    diags = check(parse("continuing\ncontinuing success >= 1\n" + BODY, "m.cra"))
    assert [d.code for d in diags if d.severity == "error"] == ["duplicate"]


@pytest.mark.parametrize("head", ["continuing\n", "continuing success >= -2.5\n"])
def test_printer_round_trip(head):
    spec = parse(head + BODY, "m.cra")
    text = format_spec(spec)
    assert head in text
    assert format_spec(parse(text, "n.cra")) == text
