"""Counting patterns (lang/pattern.py) against brute-force membership oracles.

Each required example has an oracle written by hand, independent of the construction: the
words of the language up to a length bound W, generated directly from the definition (and
cross-checked with a Python regular expression per exponent value).  Every label sequence up
to length P is stepped through the machine (depth first, so each prefix is stepped once) and,
after every step, the machine's verdict is compared with the oracle's:

    done   the letters read so far form a word of the language (the first such step),
    failed no word of the language (of length <= W) starts with them,
    open   otherwise.

P and W are chosen per example so that every prefix of length <= P that can be completed has a
completion of length <= W (the bound is argued next to each example), which makes "failed"
exact.  The hypothesis test at the end draws random patterns and words.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cra_lang.api import compile as compile_spec
from cra_lang.lang import ir
from cra_lang.lang.check import check
from cra_lang.lang.diagnostics import CraError, Location
from cra_lang.lang.parser import parse
from cra_lang.lang.pattern import (
    Alt,
    Atom,
    Cat,
    PatternError,
    Regex,
    expand,
    parse_pattern,
    pattern_spec,
)

Word = tuple[str, ...]
SKIP = "-"  # a step whose letter is empty
OTHER = "*"  # a step whose letter is not a single proposition of the pattern


# ---------------------------------------------------------------------------- the oracles


@dataclass(frozen=True)
class Example:
    pattern: str
    letters: tuple[str, ...]
    members: Callable[[int], set[Word]]  # the words of the language of length <= W
    regex: Callable[..., str]  # one Python regex (letters as their index) per exponent value
    arity: int  # how many exponent variables
    prefix_len: int  # P
    word_len: int  # W


def _anbcn(w: int) -> set[Word]:
    return {("A",) * n + ("B",) + ("C",) * n for n in range(1, w) if 2 * n + 1 <= w}


def _t1t2t3(w: int) -> set[Word]:
    return {("T1",) * n + ("T2",) * n + ("T3",) * n for n in range(1, w) if 3 * n <= w}


def _ab_c_d(w: int) -> set[Word]:
    return {(*mix, "c", *("d",) * n) for n in range(1, w) if 2 * n + 1 <= w
            for mix in itertools.product("ab", repeat=n)}


def _crossing(w: int) -> set[Word]:
    return {("A",) * n + ("B",) * m + ("C",) * n + ("D",) * m
            for n in range(1, w) for m in range(1, w) if 2 * (n + m) <= w}


def _coffee_office(w: int) -> set[Word]:
    return {("coffee", "office") * 3} if w >= 6 else set()


EXAMPLES = {
    # A^k (B C^j)?: completed by A^k B C^k, of length 2k + 1 <= 2P + 1
    "anbcn": Example("A^n B C^n", ("A", "B", "C"), _anbcn,
                     lambda n: f"0{{{n}}}12{{{n}}}", 1, 10, 21),
    # T1^k T2^j T3^i: completed within 3k <= 3P letters
    "t1t2t3": Example("T1^n T2^n T3^n", ("T1", "T2", "T3"), _t1t2t3,
                      lambda n: f"0{{{n}}}1{{{n}}}2{{{n}}}", 1, 9, 27),
    # a mix of k letters (c d^j)?: completed within 2k + 1 <= 2P + 1
    "ab_c_d": Example("(a|b)^n c d^n", ("a", "b", "c", "d"), _ab_c_d,
                      lambda n: f"[01]{{{n}}}23{{{n}}}", 1, 8, 17),
    # A^k B^l C^j D^i: completed by A^k B^max(l,1) C^k D^max(l,1), within 2P + 2
    "crossing": Example("A^n B^m C^n D^m", ("A", "B", "C", "D"), _crossing,
                        lambda n, m: f"0{{{n}}}1{{{m}}}2{{{n}}}3{{{m}}}", 2, 8, 18),
    # one word of 6 letters; P = 10 also steps past it
    "coffee_office": Example("(coffee office){3}", ("coffee", "office"), _coffee_office,
                             lambda: "(?:01){3}", 0, 10, 10),
}


def prefixes(words: Iterable[Word]) -> set[Word]:
    return {w[:i] for w in words for i in range(len(w) + 1)}


def _regex_agrees(ex: Example, members: set[Word]) -> None:
    """The generated members are exactly the words <= W matched by the regex for some value."""
    code = {x: str(i) for i, x in enumerate(ex.letters)}
    # every variable of the examples counts two blocks or more, so its value is <= W / 2
    values = itertools.product(range(1, ex.word_len // 2 + 1), repeat=ex.arity)
    regex = re.compile("|".join(f"(?:{ex.regex(*v)})" for v in values))
    for w in members:
        assert regex.fullmatch("".join(code[x] for x in w)), w
    short = ex.word_len if len(ex.letters) ** ex.word_len <= 200_000 else 8
    for n in range(short + 1):
        for w in itertools.product(ex.letters, repeat=n):
            assert (regex.fullmatch("".join(code[x] for x in w)) is not None) == (w in members)


# ---------------------------------------------------------------------------- stepping


def _labels(m, ignore: Iterable[str] = ()) -> list[tuple[int, str]]:
    """Every label of the machine with the letter it reads (SKIP, a proposition or OTHER)."""
    out = []
    for i in range(m.alphabet.size):
        letter = sorted(set(m.alphabet.label(i)) - set(ignore))
        out.append((i, SKIP if not letter else letter[0] if len(letter) == 1 else OTHER))
    return out


def explore(m, ex: Example, ignore: Iterable[str] = ()) -> dict[str, int]:
    """Compare machine and oracle after every prefix of every label sequence up to length P;
    returns how many prefixes ended done / failed / open."""
    members = ex.members(ex.word_len)
    alive = prefixes(members)
    labels = _labels(m, ignore)
    counts = {"done": 0, "failed": 0, "open": 0}
    stack: list[tuple[int, tuple[int, ...], Word, list[str]]] = [(*m.initial(), (), [])]
    while stack:
        u, c, word, trace = stack.pop()
        if len(trace) == ex.prefix_len:
            continue
        for lab, letter in labels:
            nu, nc, r = m.step(u, c, lab)
            w = word if letter == SKIP else (*word, letter)
            kind = m.kinds[nu]
            want = "done" if w in members else "open" if w in alive else "failed"
            got = {"accept": "done", "reject": "failed"}.get(kind, "open")
            assert got == want, (ex.pattern, [*trace, m.alphabet.format(lab)])
            assert r == (1.0 if got == "done" else 0.0)
            counts[got] += 1
            if got == "open":
                stack.append((nu, nc, w, [*trace, m.alphabet.format(lab)]))
    return counts


def _machine(text: str):
    return compile_spec(parse(text, "<test>"))


def _spec_text(ex: Example, *, exclusive: bool = True, extra: Iterable[str] = (),
               ignore: Iterable[str] = ()) -> str:
    props = ", ".join([*ex.letters, *extra])
    ign = f" ignore {', '.join(ignore)}" if ignore else ""
    return (f"machine t\npropositions {props}{' exclusive' if exclusive else ''}\n"
            f"pattern {ex.pattern}{ign} reward 1\n")


# ---------------------------------------------------------------------------- required examples


@pytest.mark.parametrize("name", list(EXAMPLES))
def test_oracle_members_agree_with_a_regex(name: str) -> None:
    ex = EXAMPLES[name]
    _regex_agrees(ex, ex.members(ex.word_len))


@pytest.mark.parametrize("name", list(EXAMPLES))
def test_required_example_matches_the_oracle_on_every_prefix(name: str) -> None:
    ex = EXAMPLES[name]
    # an extra proposition X the pattern does not read: its steps fail the task
    m = _machine(_spec_text(ex, extra=["X"]))
    counts = explore(m, ex)
    assert counts["done"] and counts["failed"] and counts["open"]


def test_a_prefix_ambiguous_block_is_still_counted_when_the_next_step_decides() -> None:
    """`(a|a b)`: after `a`, a `b` continues the iteration and an `a` starts the next one."""
    ex = Example("(a|a b)^n c^n", ("a", "b", "c"), lambda w: {
        (*itertools.chain.from_iterable(mix), *("c",) * n) for n in range(1, w)
        for mix in itertools.product([("a",), ("a", "b")], repeat=n)
        if sum(map(len, mix)) + n <= w}, lambda n: f"(?:0|01){{{n}}}2{{{n}}}", 1, 6, 18)
    _regex_agrees(ex, ex.members(ex.word_len))
    assert explore(_machine(_spec_text(ex)), ex)["done"] > 0


def test_not_exclusive_with_an_ignored_proposition() -> None:
    """Labels are sets: {A, D} reads A when D is ignored, {A, B} reads no letter (fails)."""
    ex = replace_bounds(EXAMPLES["anbcn"], 4, 9)
    m = _machine(_spec_text(ex, exclusive=False, extra=["D"], ignore=["D"]))
    assert m.alphabet.size == 16
    counts = explore(m, ex, ignore=["D"])
    assert counts["done"] > 0


def replace_bounds(ex: Example, p: int, w: int) -> Example:
    from dataclasses import replace

    return replace(ex, prefix_len=p, word_len=w)


def test_pattern_statement_and_from_pattern_give_the_same_machine() -> None:
    for ex in EXAMPLES.values():
        spec, _ = pattern_spec(ex.pattern, propositions=list(ex.letters), exclusive=True,
                               name="t")
        a = compile_spec(spec)
        b = _machine(_spec_text(ex))
        assert a.states == b.states and a.counters == b.counters
        assert (a.next_state == b.next_state).all() and (a.delta == b.delta).all()


SIZES = {  # (normal + terminal states, counters, transitions), pinned
    "anbcn": (5, 1, 11), "t1t2t3": (6, 2, 16), "ab_c_d": (5, 1, 11), "crossing": (7, 2, 20),
    "coffee_office": (8, 0, 18),
}


@pytest.mark.parametrize("name", list(EXAMPLES))
def test_sizes_and_no_diagnostics(name: str) -> None:
    ex = EXAMPLES[name]
    spec = parse(_spec_text(ex), "<test>")
    assert check(spec) == []
    assert (len(spec.states), len(spec.counters), len(spec.transitions)) == SIZES[name]


def test_anbcn_completes_on_the_last_c() -> None:
    m = _machine(_spec_text(EXAMPLES["anbcn"]))
    u, c = m.initial()
    for i, tok in enumerate("A A - B C C".split()):
        u, c, r = m.step(u, c, m.alphabet.parse_token(tok))
        assert (m.kinds[u] == "accept") == (i == 5)
    assert r == 1.0


# ---------------------------------------------------------------------------- errors


def _refusal(text: str, props: str = "a b c") -> PatternError:
    with pytest.raises(PatternError) as e:
        expand(parse_pattern(text, Location("f.cra", 3, 9)), props.split())
    return e.value


@pytest.mark.parametrize(("text", "col", "words"), [
    ("a^n (b c", 9 + 8, "end of the pattern"),
    ("a^n (b c^n", 9 + 8, "inside parentheses"),
    ("a^n b | c", 9 + 6, "top level"),
    ("a^3", 9 + 1, "'{3}'"),
    ("(a^n) b", 9 + 2, "inside parentheses"),
    ("a{0}", 9 + 2, "between 1"),
    ("a^n*", 9 + 3, "nothing may follow"),
    ("a & b", 9 + 2, "unexpected character '&'"),
    ("a^n q c^n", 9 + 4, "unknown proposition 'q'"),
    ("(a?)^n b^n", 9, "empty word"),
    ("a* b?", 9, "empty word"),
    ("(a|a a)^n b^n", 9, "deterministically"),
    ("a^n (b|b b)^n", 9 + 4, "deterministically"),
    ("a* a^n b^n", 9 + 3, "deterministically"),
    ("a^n a^n", 9, "deterministically"),
])
def test_refusals_are_located_inside_the_pattern(text: str, col: int, words: str) -> None:
    d = _refusal(text).diagnostics[0]
    assert (d.location.file, d.location.line, d.location.column) == ("f.cra", 3, col)
    assert words in d.message


def test_refusal_in_a_spec_is_located_in_the_file() -> None:
    text = "machine t\npropositions a, b exclusive\n\npattern a^n (a|b)^n reward 1\n"
    with pytest.raises(CraError) as e:
        parse(text, "t.cra")
    d = e.value.diagnostics[0]
    assert (d.location.line, d.location.column) == (4, 9)  # the block that would count
    assert "t.cra:4:9: error:" in e.value.render()


@pytest.mark.parametrize(("extra", "words"), [
    ("states u\n", "remove this 'states'"),
    ("counters k\n", "remove this 'counters'"),
    ("start u\n", "remove this 'start'"),
    ("pattern b\n", "only one 'pattern'"),
])
def test_a_pattern_spec_declares_no_machine_of_its_own(extra: str, words: str) -> None:
    with pytest.raises(CraError) as e:
        parse(f"propositions a, b\npattern a^n b^n\n{extra}", "t.cra")
    assert any(words in d.message for d in e.value.diagnostics)


def test_ignore_names_must_be_declared_and_not_read() -> None:
    with pytest.raises(CraError, match="unknown proposition 'z' in 'ignore'"):
        parse("propositions a, b\npattern a^n b^n ignore z\n", "t.cra")
    with pytest.raises(CraError, match="both read by the pattern and ignored"):
        parse("propositions a, b\npattern a^n b^n ignore b\n", "t.cra")


def test_huge_fixed_counts_and_deep_nesting_are_refused_not_crashed() -> None:
    assert "too large" in _refusal("((a b c){1000}){1000}").diagnostics[0].message
    assert "nested too deep" in _refusal("(" * 500 + "a" + ")" * 500).diagnostics[0].message


def test_unexpanded_parse_keeps_the_statement() -> None:
    spec = parse("propositions a, b\npattern a^n b^n reward 2\n", "t.cra",
                 expand_patterns=False)
    assert spec.states == () and spec.patterns[0].body == "a^n b^n"
    assert isinstance(spec.patterns[0].reward, ir.TNum)


def test_generated_names_avoid_declared_ones() -> None:
    spec = parse("machine t\npropositions u0, done, n exclusive\npattern u0^n done n^n\n",
                 "t.cra")
    names = [s.name for s in spec.states] + [c.name for c in spec.counters]
    assert not set(names) & {"u0", "done", "n"} and check(spec) == []


# ---------------------------------------------------------------------------- hypothesis


def _words(r: Regex, w: int) -> set[Word]:
    """The words of a regular expression of length <= w (set semantics, no automaton)."""
    if isinstance(r, Atom):
        return {(r.name,)} if w >= 1 else set()
    if isinstance(r, Cat):
        out: set[Word] = {()}
        for x in r.items:
            out = {a + b for a in out for b in _words(x, w - len(a)) if len(a + b) <= w}
        return out
    if isinstance(r, Alt):
        return set().union(*(_words(x, w) for x in r.options))
    one = _words(r.arg, w)
    if r.op == "?":
        return one | {()}
    if r.op == "{}":
        return _power(one, r.count, w)
    out, frontier = ({()} if r.op == "*" else set()), {()}
    for _ in range(w + 1):
        frontier = {a + b for a in frontier for b in one if len(a + b) <= w}
        if not frontier - out:
            break
        out |= frontier
    return out


def _power(words: set[Word], k: int, w: int) -> set[Word]:
    out: set[Word] = {()}
    for _ in range(k):
        out = {a + b for a in out for b in words if len(a + b) <= w}
    return out


def _language(text: str, w: int) -> set[Word]:
    """Words of a pattern of length <= w: every value >= 1 of every variable, by definition."""
    pat = parse_pattern(text)
    variables = list(pat.variables())
    out: set[Word] = set()
    for values in itertools.product(range(1, w + 1), repeat=len(variables)):
        value = dict(zip(variables, values, strict=True))
        words: set[Word] = {()}
        for b in pat.blocks:
            block = _words(b.regex, w)
            if b.var is not None:
                block = _power(block, value[b.var], w)
            words = {x + y for x in words for y in block if len(x + y) <= w}
            if not words:
                break
        out |= words
    return out


_ATOMS = st.sampled_from(["a", "b", "c"])
_REGEX = st.one_of(
    _ATOMS,
    st.builds(lambda x, y: f"({x}|{y})", _ATOMS, _ATOMS),
    st.builds(lambda x, y: f"({x} {y})", _ATOMS, _ATOMS),
    st.builds(lambda x, y: f"{x}{y}", _ATOMS, st.sampled_from(["?", "*", "+", "{2}"])),
)
_BLOCK = st.builds(lambda r, e: r + e, _REGEX, st.sampled_from(["", "", "^n", "^n", "^m", "{2}"]))
W = 8


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(blocks=st.lists(_BLOCK, min_size=1, max_size=4),
       trace=st.lists(st.sampled_from(["a", "b", "c", "-"]), max_size=W))
def test_random_patterns_agree_with_the_language(blocks: list[str], trace: list[str]) -> None:
    """Accepted patterns complete exactly at the first prefix in the language and fail only
    when no word of length <= W continues it; refused ones are refused with a location."""
    text = " ".join(blocks)
    try:
        spec, _ = pattern_spec(text, propositions=["a", "b", "c"], exclusive=True, name="t")
    except CraError as err:
        d = err.diagnostics[0]
        assert d.location.file == "<pattern>" and 1 <= d.location.column <= len(text)
        return
    m = compile_spec(spec)
    members = _language(text, W)
    alive = prefixes(members)
    u, c = m.initial()
    word: Word = ()
    for tok in trace:
        u, c, _ = m.step(u, c, m.alphabet.parse_token(tok))
        word = word if tok == "-" else (*word, tok)
        kind = m.kinds[u]
        assert (kind == "accept") == (word in members), (text, trace)
        if kind == "reject":  # (the converse is exact in the bounded tests above)
            assert word not in alive, (text, trace)
        if kind != "normal":
            break


def test_the_thesis_machine_completes_exactly_one_step_later() -> None:
    """specs/letterworld/anbcn.cra (hand-written, Figure 4.2) against the generated A^n B C^n:
    on every label trace of length 7 both fail at the same step, and the thesis's machine
    completes exactly one step after the generated one (on its `n == 0` edge, whatever the
    label), or not at all when the trace ends first."""
    from cra_lang.api import load_machine

    thesis = load_machine("specs/letterworld/anbcn.cra")
    mine = _machine(_spec_text(EXAMPLES["anbcn"]))
    assert thesis.propositions == mine.propositions

    def outcome(m, trace) -> tuple[str, int]:
        u, c = m.initial()
        for i, lab in enumerate(trace, 1):
            u, c, _ = m.step(u, c, lab)
            if m.kinds[u] != "normal":
                return m.kinds[u], i
        return "normal", len(trace)

    n = 7
    for trace in itertools.product(range(mine.alphabet.size), repeat=n):
        got, want = outcome(mine, trace), outcome(thesis, trace)
        if got[0] == "accept" and got[1] < n:
            assert want == ("accept", got[1] + 1), trace
        elif got[0] == "accept":
            assert want == ("normal", n), trace
        else:
            assert want == got, trace
