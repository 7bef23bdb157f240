"""terms: reward terms of any depth, and numbers bounded at check time."""

from __future__ import annotations

import numpy as np
import pytest

from cra_lang.lang import ir
from cra_lang.lang.diagnostics import Location
from cra_lang.lang.parser import parse
from cra_lang.lang.terms import TermError, compile_reward

L = Location("t.cra", 1, 1)
X = {"x": ir.FeatureDecl("x", None, -1.0, 2.0, L)}


def _term(text: str) -> ir.Term:
    spec = parse("machine m\npropositions a\nfeatures x in [-1, 2]\nstates s\nstart s\n"
                 f"accept d\ns -> d on a reward {text}\ns -> s otherwise\n")
    return spec.transitions[0].reward  # type: ignore[return-value]


@pytest.mark.parametrize("text", ["2^100000", "1e400", "2^2^2^2^2^2", "1e308 * 10",
                                  "1e308 + 1e308", "x / 1e-320 + 1", "max(1e308, x) * 1e10"])
def test_every_value_must_be_a_finite_float(text):
    with pytest.raises(TermError) as e:
        compile_reward(_term(text), X)
    assert e.value.diagnostic.code == "number-range"
    assert "number out of range" in e.value.diagnostic.message


def test_deep_terms_compile_bound_and_evaluate():
    r = compile_reward(_term("abs(" * 3000 + "x" + ")" * 3000), X)
    assert (r.low, r.high) == (0.0, 2.0)
    assert r({"x": np.array([-0.5, 1.5])}).tolist() == [0.5, 1.5]
    assert r.term.features() == {"x"}
    r = compile_reward(_term("-" * 3001 + "x"), X)
    assert (r.low, r.high) == (-2.0, 1.0) and float(r({"x": 0.25})) == -0.25


def test_flat_sums_keep_left_to_right_float_semantics():
    text = " + ".join(["0.1"] * 1000) + " - x * 3 / 2"
    r = compile_reward(_term(text), X)
    expect = 0.0
    for _ in range(1000):
        expect += 0.1
    assert float(r({"x": 0.5})) == expect - 0.5 * 3 / 2
    assert r.low == pytest.approx(expect - 3.0) and r.high == pytest.approx(expect + 1.5)


def test_unknown_function_is_reported_before_its_arguments():
    with pytest.raises(TermError) as e:
        compile_reward(_term("frob(y)"), X)
    assert e.value.diagnostic.code == "unknown-function"
