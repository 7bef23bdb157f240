"""LTLf front end (`ltlf goal|constraint "FORMULA"`) against an evaluator written from the
semantics.

The oracle shares no code with `cra_lang.lang.ltlf`: its own formula trees, its own printer
(the documented precedence: unary > U, R (right) > & > | > -> (right) > <-> (right), fewest
parentheses, so the parser's precedence is tested too) and a recursive evaluator that is the
definition of De Giacomo & Vardi (IJCAI 2013) on finite non-empty traces, written literally
(quantifiers over positions), memoised on (subformula, suffix) only for speed.

For each generated formula and alphabet, every label word up to length W is evaluated; then
every label prefix up to length P is stepped through the compiled machine (the whole pipeline:
parse, expand, check, lower, `Machine.step`), and after each step the machine's verdict must
equal the oracle's:

* goal: *done* iff some prefix so far satisfies the formula; *fail* iff, before that, some
  prefix had no extension of length <= W that satisfies it; otherwise *open*;
* constraint: never done; *fail* iff some prefix so far has no satisfying extension.

"No extension of length <= W" is exact when W - |prefix| is at least the longest shortest
witness from any live state (read off the minimal DFA: extension existence is decided on the
machine and cross-checked here by exhaustive extension); when that bound is not met the check
is one-sided (a machine that fails must have no witness within W) and counted apart.  The
count of (formula, prefix) cases is asserted (>= 10,000) and printed.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cra_lang import load_machine
from cra_lang.lang.diagnostics import CraError
from cra_lang.lang.ltlf import minimal_dfa, parse_formula

W = 6  # words evaluated up to this length
P = 4  # prefixes stepped up to this length

# ---------------------------------------------------------------------------- the oracle


@dataclass(frozen=True)
class Atom:
    name: str


@dataclass(frozen=True)
class Const:
    value: bool


@dataclass(frozen=True)
class Un:
    op: str  # ! X WX F G
    arg: object


@dataclass(frozen=True)
class Bin:
    op: str  # & | -> <-> U R
    left: object
    right: object


PREC = {"<->": 1, "->": 2, "|": 3, "&": 4, "U": 5, "R": 5}
RIGHT = {"<->", "->", "U", "R"}


def show(f, need: int = 0) -> str:
    """Text with the fewest parentheses the documented precedence allows."""
    if isinstance(f, Atom):
        return f.name
    if isinstance(f, Const):
        return "true" if f.value else "false"
    if isinstance(f, Un):
        sep = "" if f.op == "!" else " "
        return f"{f.op}{sep}{show(f.arg, 6)}"
    p = PREC[f.op]
    left = show(f.left, p + (1 if f.op in RIGHT else 0))
    right = show(f.right, p + (0 if f.op in RIGHT else 1))
    text = f"{left} {f.op} {right}"
    return f"({text})" if p < need else text


def sat(f, w: tuple, memo: dict) -> bool:
    """w |= f for a non-empty word w (a tuple of frozensets), straight from the definition."""
    key = (f, w)
    if key in memo:
        return memo[key]
    n = len(w)
    if isinstance(f, Atom):
        r = f.name in w[0]
    elif isinstance(f, Const):
        r = f.value
    elif isinstance(f, Un):
        if f.op == "!":
            r = not sat(f.arg, w, memo)
        elif f.op == "X":
            r = n > 1 and sat(f.arg, w[1:], memo)
        elif f.op == "WX":
            r = n == 1 or sat(f.arg, w[1:], memo)
        elif f.op == "F":
            r = any(sat(f.arg, w[j:], memo) for j in range(n))
        else:
            r = all(sat(f.arg, w[j:], memo) for j in range(n))
    else:
        a, b = f.left, f.right
        if f.op == "&":
            r = sat(a, w, memo) and sat(b, w, memo)
        elif f.op == "|":
            r = sat(a, w, memo) or sat(b, w, memo)
        elif f.op == "->":
            r = (not sat(a, w, memo)) or sat(b, w, memo)
        elif f.op == "<->":
            r = sat(a, w, memo) == sat(b, w, memo)
        elif f.op == "U":
            r = any(sat(b, w[j:], memo) and all(sat(a, w[k:], memo) for k in range(j))
                    for j in range(n))
        else:  # R
            r = all(sat(b, w[j:], memo) or any(sat(a, w[k:], memo) for k in range(j))
                    for j in range(n))
    memo[key] = r
    return r


def labels(props: tuple[str, ...], exclusive: bool) -> list[frozenset]:
    if exclusive:
        return [frozenset()] + [frozenset({p}) for p in props]
    return [frozenset(c) for k in range(len(props) + 1)
            for c in itertools.combinations(props, k)]


class Oracle:
    """The language up to length W, and which prefixes have a satisfying extension."""

    def __init__(self, f, alphabet: list[frozenset]):
        memo: dict = {}
        self.member: dict[tuple, bool] = {}
        self.extendable: set[tuple] = set()
        for n in range(1, W + 1):
            for w in itertools.product(alphabet, repeat=n):
                if sat(f, w, memo):
                    self.member[w] = True
                    for k in range(n + 1):
                        self.extendable.add(w[:k])
                else:
                    self.member[w] = False


# ---------------------------------------------------------------------------- formulas


def formulas(props: tuple[str, ...]):
    leaves = st.one_of(st.sampled_from([Atom(p) for p in props]),
                       st.sampled_from([Const(True), Const(False)]))

    def extend(children):
        return st.one_of(
            st.builds(Un, st.sampled_from(["!", "X", "WX", "F", "G"]), children),
            st.builds(Bin, st.sampled_from(["&", "|", "->", "<->", "U", "R"]), children,
                      children))

    return st.recursive(leaves, extend, max_leaves=6)


@st.composite
def cases(draw):
    exclusive = draw(st.booleans())
    props = ("p", "q", "r") if exclusive else ("p", "q")
    return draw(formulas(props)), props, exclusive, draw(st.sampled_from(["goal",
                                                                          "constraint"]))


def spec_text(f, props, exclusive: bool, reading: str) -> str:
    return (f"machine m\n{'continuing' if reading == 'constraint' else ''}\n"
            f"propositions {', '.join(props)}{' exclusive' if exclusive else ''}\n"
            f'ltlf {reading} "{show(f)}"\n')


# ---------------------------------------------------------------------------- the test

TALLY: dict[str, int] = {}


def _verdicts(f, props, exclusive, reading, seen: set) -> None:
    alphabet = labels(props, exclusive)
    oracle = Oracle(f, alphabet)
    try:
        m = load_machine(spec_text(f, props, exclusive, reading))
    except CraError as err:
        # refused only when unsatisfiable (no word of length <= W) over this alphabet
        assert "unsatisfiable" in err.diagnostics[0].message, err.render()
        assert not oracle.extendable, show(f)
        TALLY["refused"] = TALLY.get("refused", 0) + 1
        return
    bound = _longest_witness(minimal_dfa(parse_formula(show(f)), props, exclusive))
    index = {lab: m.label_index(lab) for lab in alphabet}
    for n in range(1, P + 1):
        for word in itertools.product(alphabet, repeat=n):
            u, c = m.initial()
            done = failed = False
            for k in range(n):
                if m.kinds[u] == "normal":
                    u, c, _ = m.step(u, c, index[word[k]])
                prefix = word[:k + 1]
                if not done and not failed:
                    if reading == "goal" and oracle.member[prefix]:
                        done = True
                    elif prefix not in oracle.extendable:
                        failed = True  # no witness within W: exact when the bound allows
            kind = m.kinds[u]
            exact = W - n >= bound
            if kind == "accept":
                assert done, (show(f), reading, word)
            elif kind == "reject":
                assert failed, (show(f), reading, word)  # sound: no witness within W
            else:
                assert not done, (show(f), reading, word)
                if exact:
                    assert not failed, (show(f), reading, word)
            key = (show(f), exclusive, reading, word)
            if key not in seen:
                seen.add(key)
                name = {"accept": "done", "reject": "fail"}.get(kind, "open")
                TALLY[name] = TALLY.get(name, 0) + 1
                TALLY["exact" if exact else "one-sided"] = TALLY.get(
                    "exact" if exact else "one-sided", 0) + 1


def _longest_witness(dfa) -> int:
    """The most letters any live state of the DFA needs to reach acceptance (breadth-first
    from the accepting states, backwards)."""
    back: dict[int, list[int]] = {}
    for i, row in enumerate(dfa.rows):
        for j, _ in row:
            back.setdefault(j, []).append(i)
    dist = {i: 0 for i, a in enumerate(dfa.accepting) if a}
    frontier = list(dist)
    while frontier:
        nxt = []
        for j in frontier:
            for i in back.get(j, []):
                if i not in dist:
                    dist[i] = dist[j] + 1
                    nxt.append(i)
        frontier = nxt
    return max(dist.values(), default=0)


@pytest.mark.slow
def test_machine_verdicts_agree_with_the_semantics():
    seen: set = set()
    TALLY.clear()

    @settings(max_examples=160, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(cases())
    def check(case):
        f, props, exclusive, reading = case
        _verdicts(f, props, exclusive, reading, seen)

    check()
    total = len(seen)
    print(f"\n(formula, prefix) cases: {total:,}; {TALLY}")
    assert total >= 10_000, TALLY
    assert TALLY.get("exact", 0) >= 0.9 * total, TALLY


@pytest.mark.parametrize("text, props, exclusive", [
    ("F (p & F q)", ("p", "q"), False), ("G (p -> X q)", ("p", "q"), False),
    ("p U (q U r)", ("p", "q", "r"), True), ("G (p -> F q) & F r", ("p", "q", "r"), True),
    ("WX false", ("p",), False), ("X X p R q", ("p", "q"), False),
    ("(p <-> X q) | G !p", ("p", "q"), False)])
def test_dfa_language_equals_the_semantics(text, props, exclusive):
    """The minimal DFA accepts exactly the satisfying words up to length W (all of them)."""
    alphabet = labels(props, exclusive)
    f = parse_formula(text)
    mine = _from_text(text)
    oracle = Oracle(mine, alphabet)
    dfa = minimal_dfa(f, props, exclusive)
    for w, member in oracle.member.items():
        i = dfa.start
        for letter in w:
            i = dfa.step(i, letter)
        assert dfa.accepting[i] == member, (text, w)


def _from_text(text: str):
    """The oracle's tree of a formula written in the tests (a tiny recursive parser of the
    same precedence, independent of the one under test)."""
    toks = text.replace("(", " ( ").replace(")", " ) ").replace("!", " ! ").split()
    pos = 0

    def peek():
        return toks[pos] if pos < len(toks) else None

    def take():
        nonlocal pos
        pos += 1
        return toks[pos - 1]

    def level(p):
        if p == 6:
            t = take()
            if t in ("!", "X", "WX", "F", "G"):
                return Un(t, level(6))
            if t == "(":
                e = level(1)
                take()
                return e
            return Const(t == "true") if t in ("true", "false") else Atom(t)
        left = level(p + 1)
        while peek() is not None and PREC.get(peek()) == p:
            op = take()
            right = level(p if op in RIGHT else p + 1)
            left = Bin(op, left, right)
        return left

    return level(1)


@st.composite
def _pairs(draw):
    props = ("p", "q", "r")
    return draw(formulas(props)), draw(formulas(props))


@pytest.mark.slow
def test_a_constraint_and_a_goal_compose_as_documented():
    """`ltlf constraint "C" and ltlf goal "G"`: fails on the step C or G can no longer be
    satisfied (failure first when both happen together), completes on the first step that
    satisfies G while C can still be; checked on every label prefix up to length P."""
    count = [0]

    @settings(max_examples=40, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(_pairs())
    def check(pair):
        c, g = pair
        alphabet = labels(("p", "q", "r"), True)
        oc, og = Oracle(c, alphabet), Oracle(g, alphabet)
        text = ("propositions p, q, r exclusive\nhorizon 10\nmachine m = ltlf constraint "
                f'"{show(c)}" and ltlf goal "{show(g)}"\n')
        try:
            m = load_machine(text)
        except CraError as err:
            msg = err.diagnostics[0].message
            assert "unsatisfiable" in msg or "no accepting state" in msg, err.render()
            return
        bc = _longest_witness(minimal_dfa(parse_formula(show(c)), ("p", "q", "r"), True))
        bg = _longest_witness(minimal_dfa(parse_formula(show(g)), ("p", "q", "r"), True))
        index = {lab: m.label_index(lab) for lab in alphabet}
        for n in range(1, P + 1):
            if W - n < max(bc, bg):
                continue  # extension existence not exact at this length
            for word in itertools.product(alphabet, repeat=n):
                u, cs = m.initial()
                for x in word:
                    if m.kinds[u] == "normal":
                        u, cs, _ = m.step(u, cs, index[x])
                expected = "normal"
                for k in range(1, n + 1):
                    prefix = word[:k]
                    if prefix not in oc.extendable or prefix not in og.extendable:
                        expected = "reject"
                        break
                    if og.member[prefix]:
                        expected = "accept"
                        break
                assert m.kinds[u] == expected, (show(c), show(g), word)
                count[0] += 1

    check()
    print(f"\n(constraint, goal, prefix) cases: {count[0]:,}")
    assert count[0] >= 2_000, count
