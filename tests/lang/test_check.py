"""check: the number ranges (every integer fits what the machine stores)."""

from __future__ import annotations

import pytest

import cra_lang
from cra_lang.lang.check import COUNTER_LIMIT, check, has_errors
from cra_lang.lang.parser import parse

SPEC = ("machine m\n{horizon}propositions a\ncounters n = {init}\nstates s\nstart s\naccept d\n"
        "s -> d on a and n == 0\ns -> s otherwise do n += {step}\n")


def _diags(horizon: int | None = None, init: int = 0, step: int = 1):
    text = SPEC.format(horizon=f"horizon {horizon}\n" if horizon is not None else "",
                       init=init, step=step)
    spec = parse(text, "n.cra")
    return spec, [d for d in check(spec) if d.code == "number-range"]


def test_the_limit_is_the_analysis_headroom():
    from cra_lang.machine.configurations import INT64_SAFE

    assert COUNTER_LIMIT == INT64_SAFE == 2**62


@pytest.mark.parametrize(("kw", "where"), [
    ({"init": 2**62}, (3, 10)), ({"init": -(2**62)}, (3, 10)), ({"step": 2**62}, (8, 21)),
    ({"step": 10**30}, (8, 21)), ({"horizon": 2**62}, (2, 1)),
    ({"horizon": 2**61, "step": 2}, (2, 1)), ({"horizon": 10, "init": 2**62 - 5}, (2, 1)),
])
def test_out_of_range_integers_are_located_errors(kw, where):
    _, diags = _diags(**kw)
    assert len(diags) == 1 and diags[0].severity == "error"
    assert (diags[0].location.line, diags[0].location.column) == where


@pytest.mark.parametrize("kw", [
    {"init": 2**62 - 1}, {"step": 2**62 - 1}, {"horizon": 2**62 - 1},
    {"horizon": 2**61 - 1, "step": 2}, {"init": 2**62 - 11, "horizon": 10},
])
def test_values_just_inside_the_range_check_and_compile(kw):
    spec, diags = _diags(**kw)
    assert not diags and not has_errors(check(spec))
    m = cra_lang.compile(spec)
    if spec.horizon is not None:
        from cra_lang.machine.configurations import gamma_bound

        assert gamma_bound(m, spec.horizon) < 2**62


def test_feature_ranges_must_be_finite():
    spec = parse("machine m\npropositions a\nfeatures x in [0, 1e400]\nstates s\nstart s\n"
                 "accept d\ns -> d on a\ns -> s otherwise\n")
    assert [d.message for d in check(spec) if d.code == "number-range"] == [
        "the range of feature 'x' must be finite"]
