"""`lalr.drive` (the root lexer's tokens, re-read by a state's own terminals where that state
does not accept them) lexes and parses exactly as Lark's contextual lexer and LALR loop do."""

from __future__ import annotations

import random
import subprocess
import sys
from pathlib import Path

import pytest

from cra_lang.lang import lalr
from cra_lang.lang import parser as P
from tests.fuzz.fuzzer import generate, mutate, shipped_specs, tokens, untokenize

ROOT = Path(__file__).resolve().parents[2]


def _outcome(text: str, fast: bool) -> tuple:
    try:
        return ("ok", repr(P._parse_to_ir(text, P._ToIR("f.cra"), fast=fast)))
    except P._GrammarLevelError as err:
        return ("error", str(err.diagnostic))


def _texts(n: int, seed: int) -> list[str]:
    rng = random.Random(seed)
    specs = [text for _, text in shipped_specs()]
    out = []
    for i in range(n):
        if i % 5 == 0:
            out.append(generate(rng))
        else:
            out.append(untokenize(mutate(rng, tokens(rng.choice(specs)), 50)))
    return out


TRICKY = [
    # numbers of every terminal (INT, SIGNED_INT, NUMBER, SIGNED_NUMBER) next to minus signs
    "machine m\nhorizon 7\nparam N = -3 in -5..+5\ncounters n = -2, k = +4, j = N\n"
    "features x in [-1.5e3, +2]\npropositions a, b\nstates s\nstart s\naccept t\n"
    "s -> t on a and n == 0 do n -= 1, k += N reward -x^-2 - -3.5e-1 * 2 / x\n"
    "s -> s otherwise reward 1-1\n",
    # keywords where a name is read, and names that start with keywords
    "machine machinery\npropositions on, orange, notable\nstates s, states2\nstart s\n"
    "accept t\ns -> t on on or orange and not notable\ns -> states2 otherwise\n",
    # a pattern body (a terminal of its own, below NAME) and comments everywhere
    "machine p # c\npropositions a, b # c\npattern a b* (a|b)+ ignore b reward 2 # c\n",
    "continuing success >= -2.5\nmachine c\npropositions a\nstates s\nstart s\n"
    "s -> s on a reward 1\ns -> s otherwise\n",
    'import "x.cra" as x\nimport "y.cra" as y\nmachine m = x then y and (x or y)\n',
    "",
    "machine",
    "s -> 5",
    "machine m\r\nstates s\r\n\r\n\tstart s",
    # rule lines read by the line shortcut (`lalr._line`), and lines it must leave to the loop
    "machine m\npropositions a, b, on2\nstates s, t, _u\nstart s\naccept t\n"
    "s->t on a\ns\t->\x0ct  on\ta and b\n_u -> s on not a\ns -> t on(a)\ns -> t on true\n"
    "s -> t on on2 or a_1\ns -> t otherwise do n += 1\nt -> s otherwise reward 1 # c\n"
    "t -> t otherwise#c\n_u -> _u otherwise",
    "machine m\npropositions a\nstates s, t\nstart s\ns -> ton a\n",
    "machine m\npropositions a\nstates s, t\nstart s\ns -> t onA\n",
    "machine m\npropositions a\nstates s, t\nstart s\ns -> t otherwisereward 1\n",
    "machine m\npropositions a\nstates s, t\nstart s\non -> t on a\n",
    "machine m\npropositions a\nstates s, t\nstart s\ns -> states on a\n",
    "machine m\npropositions a\nstates s, t\nstart s\ns -> t on a -> b\n",
    "machine m\npropositions a\nstates s, t\nstart s\ns -> -> t on a\n",
    "machine m\npropositions a\nstates s, t\nstart s\ns -> t on a",
    "machine m\r\npropositions a\r\nstates s, t\r\nstart s\r\ns -> t on a\r\n\r\n"
    "t -> t otherwise\n\n \t\n# c\ns -> s otherwise \n\x0c\n  t -> s on a # c\n\n",
]


@pytest.mark.parametrize("text", TRICKY)
def test_drive_equals_lark_on_tricky_tokens(text: str) -> None:
    assert _outcome(text, True) == _outcome(text, False)


def test_line_shortcut_is_enabled_on_the_shipped_tables() -> None:
    """The reasoning of `lalr._line` holds for the shipped grammar (else the shortcut is off and
    a 20,000-state chain parses ~10% slower: say so here rather than silently)."""
    tables = P.fast_tables()
    assert tables.line_match is not None and tables.line_states
    assert tables.line_match("s0 -> s1 on A\n\n  s1 ->", 3).group(0) == "-> s1 on A\n\n  s1 "


@pytest.mark.slow
def test_drive_equals_lark_on_mutants() -> None:
    for text in _texts(400, seed=7):
        assert _outcome(text, True) == _outcome(text, False), text


def test_shipped_fast_tables_are_read_off_the_shipped_lark_tables() -> None:
    """`FAST` is `tables_from_lark` of the very parser `TABLES` loads (no stale copy)."""
    from lark import Lark

    from cra_lang.lang import cra_tables

    fresh = lalr.tables_from_lark(Lark.load(dict(cra_tables.TABLES)))
    assert fresh == cra_tables.FAST


def test_a_spec_that_parses_does_not_import_lark() -> None:
    code = ("import sys\nfrom cra_lang.lang.parser import parse_file\n"
            "parse_file('specs/letterworld/anbcn.cra')\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('lark', 'hashlib')))\n"
            "from cra_lang.lang.diagnostics import CraError\n"
            "try:\n    from cra_lang.lang.parser import parse\n    parse('s -> ->', 'f')\n"
            "except CraError as e:\n    print(e.diagnostics[0])\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert out[0] == "[]"
    assert "unexpected '->'; expected a name" in out[1] and "line=1, column=6" in out[1]


def test_fast_built_ir_classes_equal_their_init_built_twins() -> None:
    """`parser._location`, `_transition`, `_state_decl` and `g_prop` skip the frozen `__init__`:
    only sound for classes without `__post_init__` or slots, and the objects must be equal,
    hash alike and print alike."""
    from dataclasses import fields

    from cra_lang.lang import ir
    from cra_lang.lang.diagnostics import Location

    for cls in P.FAST_BUILT:
        assert not hasattr(cls, "__post_init__") and "__slots__" not in vars(cls), cls
    loc = P._location("f", 1, 2, 3, 4)
    assert loc == Location("f", 1, 2, 3, 4) and hash(loc) == hash(Location("f", 1, 2, 3, 4))
    assert repr(loc) == repr(Location("f", 1, 2, 3, 4))
    t = P._transition("s", "t", None, (), None, loc, loc, loc)
    assert t == ir.Transition("s", "t", None, (), None, loc, loc, loc)
    assert [f.name for f in fields(ir.Transition)] == list(vars(t))
    d = P._state_decl("s", "accept", loc)
    assert d == ir.StateDecl("s", "accept", loc) and hash(d) == hash(ir.StateDecl("s", "accept",
                                                                                  loc))
    assert repr(d) == repr(ir.StateDecl("s", "accept", loc))
    assert [f.name for f in fields(ir.StateDecl)] == list(vars(d))
    spec = P.parse("machine m\npropositions a\nstates s\nstart s\naccept t\ns -> t on a\n"
                   "s -> s otherwise\n", "f")
    g = spec.transitions[0].guard
    assert g == ir.GProp("a", g.loc) and repr(g) == repr(ir.GProp("a", g.loc))
