"""The parser's fused loop (`_drive`) and reduce callbacks give exactly what Lark's own pipeline
gives (parse tree, `propagate_positions`, then the Transformer over the tree): the same IR with
the same locations, or the same error, on every shipped spec and on fuzzed mutants of them."""

from __future__ import annotations

import functools
import random
import sys

import pytest

from cra_lang.lang import parser as P
from cra_lang.lang.diagnostics import CraError
from tests.fuzz.fuzzer import generate, mutate, shipped_specs, tokens, untokenize


@functools.cache
def _lark():
    from lark import Lark

    return Lark(P.grammar_text(), **P.OPTIONS)


def _reference(text: str, file: str) -> tuple:
    """What parsing gave before: Lark builds the tree with positions, then `_ToIR` walks it."""
    from lark.exceptions import UnexpectedInput

    lark = _lark()
    try:
        return ("ok", repr(P.lark_transformer(file).transform(lark.parse(text))))
    except UnexpectedInput as err:
        return ("syntax", str(P.syntax_diagnostic(err, file, lark)))
    except Exception as err:  # the transformer's located errors arrive wrapped in VisitError
        return ("grammar", str(getattr(err, "orig_exc", err).diagnostic))


def _fast(text: str, file: str) -> tuple:
    try:
        return ("ok", repr(P.parse(text, file, resolve=False, expand_patterns=False)))
    except CraError as err:
        (diag,) = err.diagnostics
        kind = "syntax" if diag.code == "syntax" else "grammar"
        return (kind, str(diag))


def _cases() -> list[tuple[str, str]]:
    rng = random.Random(10)
    out = list(shipped_specs())
    for i in range(80):
        if i % 4 == 0:
            out.append((f"generated{i}", generate(rng)))
        else:
            name, text = rng.choice(shipped_specs())
            out.append((f"{name}~{i}", untokenize(mutate(rng, tokens(text), 200))))
    return out


@pytest.mark.parametrize("name,text", _cases(), ids=lambda x: x[:40])
def test_fast_parse_equals_lark_tree_and_transformer(name: str, text: str) -> None:
    # the IRs are compared by their dataclass reprs, which recurse once per nesting level: a
    # deeply nested mutant needs more than the default limit under pytest-xdist's deeper stack
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 20_000))
    try:
        assert _fast(text, name) == _reference(text, name)
    finally:
        sys.setrecursionlimit(limit)


def test_fast_loop_is_taken_and_the_fallback_gives_the_same() -> None:
    text = "machine m\nhorizon 5\npropositions A, B exclusive\nstates s\nstart s\naccept t\n" \
        "s -> t on A or (B and not A) reward 2 * 3\ns -> s otherwise\n"
    tables = P.fast_tables()
    callbacks = [P._rule_callback(r, P._ToIR("x"), []) for r in tables.rules]
    assert P.lalr.drive(tables, text, callbacks) is not P.lalr.FAILED
    fast = P._parse_to_ir(text, P._ToIR("x"))
    slow = P._parse_to_ir(text, P._ToIR("x"), fast=False)
    assert repr(fast) == repr(slow)
    assert fast == slow


def test_a_syntax_error_after_a_grammar_level_error_is_reported_first() -> None:
    """Methods run during parsing, but the first error reported is still the syntax error, as
    when the whole file was parsed before any method ran."""
    text = "machine m\ncounters n\nstates s\nstart s\naccept t\ns -> t on n == 5\ns -> ->\n"
    with pytest.raises(CraError) as err:
        P.parse(text, "f.cra")
    assert err.value.diagnostics[0].code == "syntax"
    assert err.value.diagnostics[0].location.line == 7


def test_plain_rules_take_the_written_out_callback_and_equal_the_reference() -> None:
    """`transition: NAME "->" NAME _trigger` reduces by `_plain_rule_callback`'s function, and
    rules of every other shape (updates, rewards, guards, spans) still equal the reference."""
    tables = P.fast_tables()
    callbacks = [P._rule_callback(rule, P._ToIR("f.cra"), []) for rule in tables.rules]
    plain = [cb for rule, cb in zip(tables.rules, callbacks, strict=True)
             if rule[0] == "transition" and rule[1] == 4]
    assert plain and all(cb.__name__ == "transition" for cb in plain)
    text = ("machine m\ncounters n = 0\npropositions a, b\nstates s, t\nstart s\naccept t\n"
            "s -> t on a\ns -> s on not (a or b) and b\nt -> s otherwise\n"
            "s -> t on b do n += 1\nt -> t otherwise reward 2\ns->s on true do n -= 1 reward n\n")
    assert _fast(text, "f.cra") == _reference(text, "f.cra")
