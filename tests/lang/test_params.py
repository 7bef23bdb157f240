"""Parameters: `param N = V [in a..b]`, substituted by lang/params.py right after parsing."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cra_lang.api import compile as compile_spec
from cra_lang.api import load
from cra_lang.lang import ir
from cra_lang.lang.check import check
from cra_lang.lang.diagnostics import CraError
from cra_lang.lang.params import ParamUsageError, parse_assignment, values_of
from cra_lang.lang.parser import parse
from cra_lang.lang.printer import format_spec

SPEC = """\
param N = 3 in 1..10
param K = 2
machine p
horizon N
propositions a, b exclusive
counters n = N
states u
start u
accept done
u -> done on b and n == 0 reward K * 10 + N
u -> u on a and n != 0 do n -= K
u -> u otherwise do n += N
"""


def test_every_use_is_substituted_with_its_location_kept():
    spec = parse(SPEC, "p.cra")
    assert spec.horizon == 3 and spec.counters[0].initial == 3
    amounts = [u.amount for t in spec.transitions for u in t.updates]
    assert amounts == [-2, 3]
    reward = spec.transitions[0].reward
    nums = [n for n in ir.walk(reward) if isinstance(n, ir.TNum)]
    assert [n.value for n in nums] == [2.0, 10.0, 3.0]
    assert (nums[0].loc.line, nums[0].loc.column) == (10, 34)  # where `K` is written
    assert values_of(spec) == {"N": 3, "K": 2}


def test_overrides_change_the_compiled_machine():
    m = compile_spec(load(SPEC, params={"N": 5, "K": 1}))
    assert m.horizon == 5 and list(m.initial_counters) == [5]
    assert dict(m.params) == {"N": 5, "K": 1}
    assert "15" in {r.text for r in m.rewards} or any(r.constant == 15 for r in m.rewards)
    spec = load(SPEC, params={"N": 5})
    assert [p.overridden for p in spec.params] == [True, False]


def test_a_value_outside_the_range_is_located_at_the_declaration():
    with pytest.raises(CraError) as info:
        parse(SPEC, "p.cra", {"N": 11})
    d = info.value.diagnostics[0]
    assert (d.location.line, d.location.column) == (1, 7) and d.code == "param-range"
    assert "outside its range 1..10 (set by --param N=11)" in d.message


def test_an_unknown_override_is_a_usage_error():
    with pytest.raises(ParamUsageError, match="declares no parameter 'M'"):
        parse(SPEC, "p.cra", {"M": 1})


def test_values_are_bounded_like_every_integer():
    with pytest.raises(CraError, match="below 2\\^62"):
        parse(SPEC.replace("param N = 3 in 1..10", "param N = 3"), "p.cra", {"N": 1 << 62})


def test_unresolved_ir_prints_back_as_written_and_resolves_the_same():
    raw = parse(SPEC, "p.cra", resolve=False)
    assert isinstance(raw.horizon, ir.ParamRef)
    text = format_spec(raw)
    assert "horizon N" in text and "n = N" in text and "n -= K" in text and "n += N" in text
    assert "param N = 3 in 1..10" in text
    assert format_spec(parse(text, "q.cra")) == format_spec(parse(SPEC, "p.cra"))


def test_a_spec_without_parameters_is_untouched():
    text = SPEC.split("machine p\n", 1)[1].replace("N", "3").replace("K", "2")
    spec = parse("machine p\n" + text, "x.cra")
    assert spec.params == () and not [d for d in check(spec) if d.severity == "error"]


@pytest.mark.parametrize(("text", "ok"), [
    ("N=5", ("N", [5])), ("N=-2", ("N", [-2])), ("N=1,2,3", ("N", [1, 2, 3])),
    ("N = 4", ("N", [4])),
])
def test_parse_assignment(text, ok):
    assert parse_assignment(text) == ok


@pytest.mark.parametrize("text", ["N", "=3", "N=x", "N=1.5", "N=", "1N=2", "N=1,,2", "N=٣"])
def test_parse_assignment_refuses(text):
    with pytest.raises(ValueError):
        parse_assignment(text)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 10), k=st.integers(-50, 50))
def test_substitution_equals_writing_the_numbers(n, k):
    """A parametrised spec compiles to the same machine as the spec with the numbers written."""
    literal = (SPEC.replace("param N = 3 in 1..10\nparam K = 2\n", "")
               .replace("n -= K", f"n += {-k}" if k <= 0 else f"n -= {k}")
               .replace("K * 10", f"{k} * 10").replace("N", str(n)))
    a = compile_spec(load(SPEC, params={"N": n, "K": k}))
    b = compile_spec(load(literal))
    assert (a.delta == b.delta).all() and (a.next_state == b.next_state).all()
    assert list(a.initial_counters) == list(b.initial_counters) and a.horizon == b.horizon
    assert [r.text for r in a.rewards] == [r.text for r in b.rewards]
