"""Parser: IR shape, locations, and the syntax accepted by the grammar."""

from __future__ import annotations

from pathlib import Path

import pytest
from lark.exceptions import UnexpectedInput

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


# ---------------------------------------------------------------------------- long and deep input
ANBCN = "specs/letterworld/anbcn.cra"


def _spec_with(guard: str = "a", reward: str = "1") -> str:
    return HEAD + f"s -> d on {guard} reward {reward}\ns -> s otherwise\n"


def test_long_chains_are_one_flat_node():
    g = parse(_spec_with(" or ".join(["a"] * 5000))).transitions[0].guard
    assert isinstance(g, ir.GOr) and len(g.args) == 5000
    g = parse(_spec_with(" and ".join(["b"] * 5000))).transitions[0].guard
    assert isinstance(g, ir.GAnd) and len(g.args) == 5000
    t = parse(_spec_with(reward=" + ".join(["1"] * 2500) + " - 2")).transitions[0].reward
    assert isinstance(t, ir.TNary) and len(t.args) == 2501 and t.ops[-1] == "-"
    t = parse(_spec_with(reward="(2 - 3) - 4 * 5 / 6")).transitions[0].reward
    assert isinstance(t, ir.TNary) and t.ops == ("-", "-") and format_term(t) == "2 - 3 - 4 * 5 / 6"
    t = parse(_spec_with(reward="2 - (3 - 4)")).transitions[0].reward
    assert format_term(t) == "2 - (3 - 4)"


def test_deep_nesting_up_to_the_limit_parses_and_prints():
    from cra_lang.lang.parser import MAX_NESTING

    deep = "not " * (MAX_NESTING - 1) + "a"
    g = parse(_spec_with(deep)).transitions[0].guard
    assert ir.depth(g) == MAX_NESTING
    assert format_guard(g) == deep
    assert g == parse(_spec_with(deep)).transitions[0].guard  # structural ==, no recursion
    assert hash(g) == hash(parse(_spec_with(deep)).transitions[0].guard)


@pytest.mark.parametrize("text", [
    _spec_with("not " * 10_000 + "a"),
    _spec_with("(not " * 10_000 + "a" + ")" * 10_000),
    _spec_with(reward="-" * 10_001 + "1"),
    _spec_with(reward="abs(" * 10_000 + "1" + ")" * 10_000),
])
def test_nesting_beyond_the_limit_is_a_located_error(text):
    with pytest.raises(CraError) as e:
        parse(text, "deep.cra")
    assert "deep.cra:7:" in str(e.value) and "nesting too deep (limit 10000)" in str(e.value)


def test_many_parentheses_add_no_depth():
    g = parse(_spec_with("(" * 20_000 + "a" + ")" * 20_000)).transitions[0].guard
    assert g == ir.GProp("a", g.loc)


def test_a_byte_order_mark_is_skipped():
    spec = parse("\ufeff" + _spec_with(), "bom.cra")
    assert spec.name == "m" and spec.states[0].loc.line == 4


def test_an_integer_with_absurdly_many_digits_is_a_located_error():
    with pytest.raises(CraError) as e:
        parse(HEAD.replace("n = 2", "n = " + "9" * 5000) + "s -> d on a\n", "big.cra")
    assert "big.cra:3:14: error: number out of range" in e.value.render()


# ---------------------------------------------------------------------------- parse tables
@pytest.mark.slow
def test_shipped_tables_are_in_sync_with_the_grammar():
    """Regenerate with `python -m cra_lang.lang.parser --write-tables` after a grammar edit."""
    from lark import Lark

    from cra_lang.lang import cra_tables
    from cra_lang.lang.parser import (
        OPTIONS,
        grammar_hash,
        grammar_text,
        lark_parser,
        serialize_tables,
    )

    # Lark numbers LALR states in set-iteration order, so tables built in two processes differ
    # textually; the hash pins the grammar, and the two parsers must agree on real input.
    assert grammar_hash(grammar_text()) == cra_tables.GRAMMAR_SHA256
    assert set(cra_tables.TABLES) == set(serialize_tables())
    shipped, fresh = lark_parser(), Lark(grammar_text(), **OPTIONS)
    root = Path(__file__).resolve().parents[2]
    texts = [p.read_text(encoding="utf-8") for p in sorted(root.glob("specs/**/*.cra"))]
    assert texts
    for text in texts:
        assert shipped.parse(text) == fresh.parse(text)
    for bad in ("machine m\nstates s s\n", "s -> d on", "s -> d on a reward 1 +"):
        with pytest.raises(UnexpectedInput) as e1:
            shipped.parse(bad)
        with pytest.raises(UnexpectedInput) as e2:
            fresh.parse(bad)
        assert getattr(e1.value, "expected", None) == getattr(e2.value, "expected", None)


def test_no_pickle_from_any_cache_directory_is_loaded(tmp_path):
    """Plant pickles where the old cache (and its world-writable fallback) looked: none runs."""
    import hashlib
    import os
    import pickle
    import subprocess
    import sys

    from cra_lang.lang.parser import grammar_text

    marker = tmp_path / "pwned"

    class Payload:
        def __reduce__(self):
            return (os.mkdir, (str(marker),))

    digest = hashlib.sha256(grammar_text().encode()).hexdigest()[:16]
    planted = []
    for root in (tmp_path / "xdg" / "cra-lang", tmp_path / "tmp" / "cra-lang",
                 tmp_path / "home" / ".cache" / "cra-lang"):
        root.mkdir(parents=True)
        path = root / f"cra.lark.{digest}.lark-cache"
        path.write_bytes(b"0\n" + pickle.dumps(Payload()) + pickle.dumps(Payload()))
        planted.append(path)
    root_dir = Path(__file__).resolve().parents[2]
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "xdg"), "TMPDIR": str(tmp_path / "tmp"),
           "HOME": str(tmp_path / "home"), "PYTHONPATH": str(root_dir)}
    out = subprocess.run([sys.executable, "-m", "cra_lang.cli", "check", ANBCN], cwd=root_dir,
                         env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert not marker.exists()
    # the unpickling itself is what ran code; make sure the test's payload would have fired
    pickle.loads(planted[0].read_bytes()[2:])
    assert marker.exists()
