"""The LTLf construction against ltlf2dfa + MONA (where both are installed; skipped otherwise).

On a fixed corpus (the families of `cra bench ltlf` at small sizes: sequences
F(p1 & F(p2 & ... F pn)), conjunctions of eventualities, response G(p -> F q) and its
conjunctions, G(p -> X q) and longer delays, until chains, the OfficeWorld tasks; plus classic
formulas and 60 seeded random ones), over the free alphabet (2^props labels, as MONA's):

* the two DFAs accept the same non-empty traces (a product search over their guards), and
* ours has exactly as many states as MONA's minimal DFA of that language (MONA's DFA less the
  empty trace, which ltlf2dfa accepts for formulas such as `G a`, re-minimised).
"""

from __future__ import annotations

import random

import pytest

from cra_lang.bench.ltlf import (
    SIZES,
    formula,
    mona_available,
    mona_dfa,
    run_mona,
    same_language,
    without_empty_trace,
)
from cra_lang.lang.ltlf import minimal_dfa, parse_formula

MISSING = mona_available()
pytestmark = pytest.mark.skipif(MISSING is not None, reason=f"needs {MISSING}")

CLASSIC = ["G(p -> F q)", "G(p -> X q)", "G(p -> WX q)", "p U (q U r)", "(p U q) U r",
           "p R q", "G p", "F G p", "G F p", "X p", "WX p", "WX false", "X true", "p U X q",
           "!(p U q)", "G(p <-> X q)", "F(p & X(q & X r))", "(p | X q) U (r & WX p)",
           "G(p -> (q U r))", "F p -> G q"]


def _random_formula(rng: random.Random, depth: int) -> str:
    props = ("p", "q", "r")
    if depth == 0 or rng.random() < 0.25:
        return rng.choice(props)
    k = rng.random()
    if k < 0.4:
        op = rng.choice(["!", "X ", "WX ", "F ", "G "])
        return f"{op}({_random_formula(rng, depth - 1)})"
    op = rng.choice(["&", "|", "->", "<->", "U", "R"])
    return f"({_random_formula(rng, depth - 1)} {op} {_random_formula(rng, depth - 1)})"


RNG = random.Random(27)
RANDOM = [_random_formula(RNG, 4) for _ in range(60)]
FAMILIES = [formula(f, n) for f, sizes in (("seq", range(1, 7)), ("conj", range(1, 6)),
                                          ("resp", range(1, 4)), ("until", range(2, 7)),
                                          ("next", range(1, 5)), ("office", SIZES["office"]))
            for n in sizes]


@pytest.mark.parametrize("text", FAMILIES + CLASSIC + RANDOM)
def test_same_language_and_state_count_as_mona(text):
    f = parse_formula(text)
    ours = minimal_dfa(f)
    run = run_mona(f, timeout=60, memory_bytes=4 << 30)
    assert run.status == "ok", run.output[-500:]
    if "unsatisfiable" in run.output and "Transitions:" not in run.output:
        assert not any(ours.live()), text
        return
    theirs = mona_dfa(run.output, ours)
    assert same_language(ours, theirs) is None, text
    assert ours.size == without_empty_trace(theirs).size, (text, ours.size, theirs.size)
