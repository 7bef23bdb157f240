"""LTLf formulas (De Giacomo & Vardi, IJCAI 2013) -> their minimal DFA -> the states and rules of
a CRA, in pure Python (no MONA, no external solver).

    text --parse_formula--> located AST --_Nnf--> interned negation normal form
         --_Progression (symbolic derivatives, DNF states)--> DFA --_refine--> minimal DFA
         --done/fail convention, _refine again--> IR states and rules

Semantics.  Traces are finite and non-empty; `X f` (strong next) needs a next position, `WX f`
(weak next) holds at the last one; `F`, `G`, `U`, `R` as usual.  A label is read as the set of
its true propositions; propositions the formula does not name are not looked at (the formula
is over all of them, as in the logic), and with `exclusive` propositions labels holding two of
them never occur, so the construction ranges over those labels only.

Progression.  After a prefix, what remains to be shown is a positive Boolean combination of
obligations `X f` / `WX f` on the next position.  Such a combination is always equivalent to
one pair (f, w): `X a and WX b` is `X (a and b)`, `X a or WX b` is `WX (a or b)`.  A DFA state
is that pair, f in a canonical form (a minimal DNF over the formula's temporal atoms, which
identifies equal monotone combinations and keeps the set of states finite) and w whether the
prefix read so far, as a whole trace, satisfies the formula (`WX` obligations hold at the end,
`X` ones do not).  The successors of a state are computed once for all labels as a partition
of the label space into BDD guards (a symbolic derivative), so 2^n labels cost what their
distinct outcomes cost, not 2^n.  Moore's partition refinement then gives the minimal DFA of
the formula's language.

Readings.  A *goal* completes at the first prefix that satisfies the formula (its accepting
states become one `done`) and fails at the first prefix no extension can satisfy (the dead
state becomes `fail`); a *constraint* never completes and fails at that same point (only its
dead state matters).  Either machine is minimised again after the terminals are merged, so it
is the minimal machine of its reading.
"""

from __future__ import annotations

import re
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

from cra_lang.lang import ir
from cra_lang.lang.bdd import BDD
from cra_lang.lang.bdd import FALSE as BFALSE
from cra_lang.lang.bdd import TRUE as BTRUE
from cra_lang.lang.diagnostics import CraError, Diagnostic, Location, clip, did_you_mean
from cra_lang.lang.printer import format_ltlf

MAX_FORMULA_CHARS = 10_000
"""Longest formula read (one line of a spec)."""
MAX_DEPTH = 100
"""Deepest operator nesting (`nesting`; parentheses alone add none, nor does a longer chain of
one of `&`, `|`): the progression recurses on it."""
MAX_PROPOSITIONS = 64
"""Most distinct propositions one formula may name (one BDD variable each)."""
MAX_DFA_STATES = 20_000
"""Most DFA states explored before the formula is refused (the size budget)."""
MAX_TRANSITIONS = 1_000_000
"""Most symbolic transitions (state, successor) explored before the formula is refused."""
MAX_SUCCESSORS = 100_000
"""Most distinct successors of one state (and 4x that many guard pairs while computing them)."""
MAX_CLAUSES = 5_000
"""Largest DNF of one state's obligations."""

Reading = Literal["goal", "constraint"]
READINGS = ("goal", "constraint")
OPERATORS = ("X", "WX", "F", "G", "U", "R", "true", "false")
"""Words that are operators inside a formula, never propositions."""


class LtlfError(Exception):
    """A formula that cannot be parsed or built (located diagnostics)."""

    def __init__(self, diagnostics: Sequence[Diagnostic]):
        super().__init__("; ".join(d.message for d in diagnostics))
        self.diagnostics = tuple(diagnostics)


def _error(msg: str, loc: Location, code: str = "ltlf") -> LtlfError:
    return LtlfError([Diagnostic("error", msg, loc, code=code)])


# ---------------------------------------------------------------------------- the AST


@dataclass(frozen=True)
class LConst:
    """`true` or `false`."""

    value: bool
    loc: Location


@dataclass(frozen=True)
class LProp:
    """A proposition: holds at a position whose label contains it."""

    name: str
    loc: Location


@dataclass(frozen=True)
class LUnary:
    """`! f`, `X f` (strong next), `WX f` (weak next), `F f`, `G f`."""

    op: Literal["!", "X", "WX", "F", "G"]
    arg: Formula
    loc: Location


@dataclass(frozen=True)
class LBinary:
    """`f & g`, `f | g`, `f -> g`, `f <-> g`, `f U g`, `f R g`."""

    op: Literal["&", "|", "->", "<->", "U", "R"]
    left: Formula
    right: Formula
    loc: Location


Formula = LConst | LProp | LUnary | LBinary


def kids(f: Formula) -> tuple[Formula, ...]:
    if isinstance(f, LUnary):
        return (f.arg,)
    if isinstance(f, LBinary):
        return (f.left, f.right)
    return ()


def atoms(f: Formula) -> list[LProp]:
    """The proposition occurrences of a formula, left to right (no recursion)."""
    out, stack = [], [f]
    while stack:
        n = stack.pop()
        if isinstance(n, LProp):
            out.append(n)
        stack.extend(reversed(kids(n)))
    return out


def propositions(f: Formula) -> list[str]:
    """The propositions a formula names, in order of first use."""
    return list(dict.fromkeys(a.name for a in atoms(f)))


# ---------------------------------------------------------------------------- parsing

_TOKEN = re.compile(r"\s+|(?P<name>[A-Za-z_][A-Za-z0-9_]*)|(?P<op><->|->|[!&|()])")
_BINARY = {"<->": (1, True), "->": (2, True), "|": (3, False), "&": (4, False),
           "U": (5, True), "R": (5, True)}
"""Binary operators: (precedence, right-associative).  Unary operators bind tightest."""
_UNARY = ("!", "X", "WX", "F", "G")
_OPERAND = "a proposition, 'true', 'false', '(' or a unary operator (! X WX F G)"
_OPERATOR = "a binary operator (& | -> <-> U R) or ')'"


@dataclass(frozen=True)
class _Tok:
    kind: str  # "name", "op" or "end"
    text: str
    start: int
    end: int


class _Parser:
    """Operator precedence (shunting-yard) over the formula's tokens: no recursion, so nesting
    is bounded by the length of the text only.  Positions map into the enclosing file."""

    def __init__(self, text: str, base: Location):
        self.text, self.base = text, base

    def loc(self, start: int, end: int | None = None) -> Location:
        end = start + 1 if end is None else max(end, start + 1)
        b = self.base
        return Location(b.file, b.line, b.column + start, b.line, b.column + end)

    def span(self, f: Formula) -> tuple[int, int]:
        start = f.loc.column - self.base.column
        return start, (f.loc.end_column or f.loc.column) - self.base.column

    def tokens(self) -> list[_Tok]:
        out, pos = [], 0
        while pos < len(self.text):
            m = _TOKEN.match(self.text, pos)
            if m is None:
                raise _error(f"unexpected character {self.text[pos]!r} in the formula (LTLf is "
                             f"written with propositions, true, false, ! & | -> <-> X WX F G "
                             f"U R and parentheses)", self.loc(pos), "ltlf-syntax")
            if m.lastgroup is not None:
                out.append(_Tok(m.lastgroup, m.group(), m.start(), m.end()))
            pos = m.end()
        out.append(_Tok("end", "", len(self.text), len(self.text)))
        return out

    def unexpected(self, t: _Tok, expected: str) -> LtlfError:
        found = "end of the formula" if t.kind == "end" else f"{t.text!r} in the formula"
        return _error(f"unexpected {found}; expected {expected}", self.loc(t.start, t.end),
                      "ltlf-syntax")

    def parse(self) -> Formula:
        toks = self.tokens()
        if len(toks) == 1:
            raise _error("empty formula", self.loc(0), "ltlf-syntax")
        vals: list[Formula] = []
        ops: list[_Tok] = []  # pending operators and '('
        operand = True  # whether an operand is expected next

        def reduce() -> None:
            t = ops.pop()
            if is_unary(t):
                arg = vals.pop()
                vals.append(LUnary(t.text, arg, self.loc(t.start, self.span(arg)[1])))  # type: ignore[arg-type]
                return
            right, left = vals.pop(), vals.pop()
            vals.append(LBinary(t.text, left, right,  # type: ignore[arg-type]
                                self.loc(self.span(left)[0], self.span(right)[1])))

        def is_unary(t: _Tok) -> bool:
            return t.text in _UNARY and (t.kind == "name" or t.text == "!")

        def is_binary(t: _Tok) -> bool:
            return t.text in _BINARY and (t.kind == "op" or t.text in ("U", "R"))

        for t in toks:
            if operand:
                if is_unary(t) or t.text == "(":
                    ops.append(t)
                elif t.kind == "name" and t.text not in OPERATORS:
                    vals.append(LProp(t.text, self.loc(t.start, t.end)))
                    operand = False
                elif t.text in ("true", "false"):
                    vals.append(LConst(t.text == "true", self.loc(t.start, t.end)))
                    operand = False
                else:
                    raise self.unexpected(t, _OPERAND)
                continue
            if is_binary(t):
                prec, right = _BINARY[t.text]
                while ops and ops[-1].text != "(" and (
                        is_unary(ops[-1]) or _BINARY[ops[-1].text][0] > prec
                        or (_BINARY[ops[-1].text][0] == prec and not right)):
                    reduce()
                ops.append(t)
                operand = True
            elif t.text == ")" or t.kind == "end":
                while ops and ops[-1].text != "(":
                    reduce()
                if t.kind == "end":
                    if ops:
                        raise _error("'(' is never closed", self.loc(ops[-1].start),
                                     "ltlf-syntax")
                    break
                if not ops:
                    raise _error("unmatched ')' in the formula", self.loc(t.start),
                                 "ltlf-syntax")
                ops.pop()
            else:
                raise self.unexpected(t, _OPERATOR)
        return vals[0]


def nesting(f: Formula) -> int:
    """Levels of operators, a chain of one of `&` or `|` counted once (the normal form
    flattens it: `a & b & c` is one conjunction)."""

    def combine(n: Formula, ds: list[tuple[int, str]]) -> tuple[int, str]:
        op = n.op if isinstance(n, (LUnary, LBinary)) else ""
        flat = op in ("&", "|")
        return max((d + (0 if flat and k == op else 1) for d, k in ds), default=1), op

    return ir.fold(f, kids, combine)[0]


def parse_formula(text: str, base: Location | None = None) -> Formula:
    """Parse an LTLf formula; `base` is where its first character sits in the enclosing file.
    Raises `LtlfError` (located)."""
    base = base or Location("<ltlf>", 1, 1)
    if len(text) > MAX_FORMULA_CHARS:
        raise _error(f"the formula has {len(text):,} characters (at most "
                     f"{MAX_FORMULA_CHARS:,})", base, "too-large")
    f = _Parser(text, base).parse()
    depth = nesting(f)
    if depth > MAX_DEPTH:
        raise _error(f"the formula is nested too deep ({depth} levels of operators, at most "
                     f"{MAX_DEPTH})", f.loc, "too-large")
    return f


def validate(f: Formula, declared: Sequence[str]) -> None:
    """Every proposition of the formula must be declared (did-you-mean otherwise)."""
    known = set(declared)
    diags = []
    for a in atoms(f):
        if a.name not in known:
            hint = did_you_mean(a.name, sorted(known))
            if not hint:
                hint = (f"; the propositions are {', '.join(declared)}" if 0 < len(known) <= 20
                        else " (none are declared)" if not known else "")
            if a.name in OPERATORS:
                hint = f" ('{a.name}' is an operator here)"
            diags.append(Diagnostic("error", f"unknown proposition '{a.name}' in the formula"
                                    f"{hint}", a.loc, code="unknown-proposition"))
    if diags:
        raise LtlfError(diags)
    names = propositions(f)
    if len(names) > MAX_PROPOSITIONS:
        raise _error(f"the formula names {len(names)} propositions (at most "
                     f"{MAX_PROPOSITIONS})", f.loc, "too-large")


# ---------------------------------------------------------------------------- normal form

_T, _F = 0, 1
"""The ids of `true` and `false` among the interned formulas."""


class _Nnf:
    """Interned formulas in negation normal form: equal formulas get equal ids.

    Nodes: ("T",), ("F",), ("lit", var, positive), ("and", ids), ("or", ids) with `ids` a
    frozenset (flattened, duplicates and constants simplified away), ("X", a), ("WX", a),
    ("U", a, b), ("R", a, b).  `F f` is `true U f` and `G f` is `false R f`."""

    def __init__(self) -> None:
        self.nodes: list[tuple] = [("T",), ("F",)]
        self.index: dict[tuple, int] = {("T",): _T, ("F",): _F}

    def mk(self, node: tuple) -> int:
        i = self.index.get(node)
        if i is None:
            i = self.index[node] = len(self.nodes)
            self.nodes.append(node)
        return i

    def lit(self, var: int, positive: bool) -> int:
        return self.mk(("lit", var, positive))

    def junction(self, kind: str, ids: Sequence[int]) -> int:
        unit, zero = (_T, _F) if kind == "and" else (_F, _T)
        flat: set[int] = set()
        for i in ids:
            node = self.nodes[i]
            if node[0] == kind:
                flat |= node[1]
            elif i == zero:
                return zero
            elif i != unit:
                flat.add(i)
        lits = {self.nodes[i][1:] for i in flat if self.nodes[i][0] == "lit"}
        if any((v, not p) in lits for v, p in lits):
            return zero  # p and !p, or p or !p
        if not flat:
            return unit
        if len(flat) == 1:
            return next(iter(flat))
        return self.mk((kind, frozenset(flat)))

    def next(self, strong: bool, a: int) -> int:
        if strong and a == _F:
            return _F
        if not strong and a == _T:
            return _T
        return self.mk(("X" if strong else "WX", a))

    def until(self, a: int, b: int) -> int:
        if b in (_T, _F) or a == _F:
            return b
        node = self.nodes[b]
        if a == _T and node[0] == "U" and node[1] == _T:
            return b  # F F f = F f
        return self.mk(("U", a, b))

    def release(self, a: int, b: int) -> int:
        if b in (_T, _F) or a == _T:
            return b
        node = self.nodes[b]
        if a == _F and node[0] == "R" and node[1] == _F:
            return b  # G G f = G f
        return self.mk(("R", a, b))

    def of(self, f: Formula, var: dict[str, int]) -> int:
        """The NNF of a formula (both polarities of every subformula, bottom-up, no
        recursion)."""
        j = self.junction

        def combine(n: Formula, args: list[tuple[int, int]]) -> tuple[int, int]:
            if isinstance(n, LConst):
                return (_T, _F) if n.value else (_F, _T)
            if isinstance(n, LProp):
                return self.lit(var[n.name], True), self.lit(var[n.name], False)
            if isinstance(n, LUnary):
                p, q = args[0]
                if n.op == "!":
                    return q, p
                if n.op == "X":
                    return self.next(True, p), self.next(False, q)
                if n.op == "WX":
                    return self.next(False, p), self.next(True, q)
                if n.op == "F":
                    return self.until(_T, p), self.release(_F, q)
                return self.release(_F, p), self.until(_T, q)
            (a, na), (b, nb) = args
            if n.op == "&":
                return j("and", (a, b)), j("or", (na, nb))
            if n.op == "|":
                return j("or", (a, b)), j("and", (na, nb))
            if n.op == "->":
                return j("or", (na, b)), j("and", (a, nb))
            if n.op == "<->":
                return (j("or", (j("and", (a, b)), j("and", (na, nb)))),
                        j("or", (j("and", (a, nb)), j("and", (na, b)))))
            if n.op == "U":
                return self.until(a, b), self.release(na, nb)
            return self.release(a, b), self.until(na, nb)

        return ir.fold(f, kids, combine)[0]


# ---------------------------------------------------------------------------- progression

Dnf = frozenset  # frozenset[frozenset[int]]: a disjunction of conjunctions of atom ids
_TOP: Dnf = frozenset({frozenset()})
_BOTTOM: Dnf = frozenset()
State = tuple  # (Dnf, bool): the obligation on the next position, and "satisfied if it ends"
_ONE: State = (_TOP, True)
_ZERO: State = (_BOTTOM, False)


class _Budget(Exception):
    def __init__(self, what: str, reached: int, limit: int):
        super().__init__(what)
        self.what, self.reached, self.limit = what, reached, limit


MAX_IMPLICATION_DEPTH = 200
"""Deepest structural implication check (deeper: "not known to imply", which is sound)."""


class _Progression:
    """Symbolic derivatives: for a state's obligation, the partition of the label space into
    guards (BDDs over the formula's propositions) by successor state."""

    def __init__(self, nnf: _Nnf, n_vars: int, exclusive: bool):
        self.nnf = nnf
        self.bdd = BDD(n_vars)
        self.care = self._at_most_one(n_vars) if exclusive else BTRUE
        self.exclusive = exclusive
        self._dnf: dict[int, Dnf] = {}
        self._lin: dict[int, dict] = {}
        self._state_lin: dict[Dnf, dict] = {}
        self._and: dict[tuple, Dnf] = {}
        self._implies: dict[tuple[int, int], bool] = {}
        self._or: dict[tuple, Dnf] = {}

    def _at_most_one(self, n: int) -> int:
        """Labels with at most one true proposition (`exclusive`), built bottom-up."""
        zero = one = BTRUE  # "no var from i on is true", "at most one from i on"
        for level in reversed(range(n)):
            zero, one = (self.bdd.node(level, zero, BFALSE), self.bdd.node(level, one, zero))
        return one

    # -- syntactic implication, which keeps the DNF states small: `b` implies `a U b`, so the
    # disjunction of a chain of untils is its outermost one, `F p` and `F (p & F q)` merge...
    def implies(self, x: int, y: int, depth: int = 0) -> bool:
        """Whether formula x implies formula y by the structural rules below (sound, not
        complete: False means "not shown")."""
        if x in (y, _F) or y == _T:
            return True
        if depth > MAX_IMPLICATION_DEPTH:
            return False
        key = (x, y)
        r = self._implies.get(key)
        if r is not None:
            return r
        nodes, d = self.nnf.nodes, depth + 1
        nx, ny = nodes[x], nodes[y]
        r = False
        if ny[0] == "U":  # b -> a U b; a U b -> c U d when a -> c and b -> d
            r = self.implies(x, ny[2], d) or (nx[0] == "U" and self.implies(nx[1], ny[1], d)
                                                and self.implies(nx[2], ny[2], d))
            if not r and ny[1] == _T and nx[0] == "U":  # a U b -> F d when b -> F d
                r = self.implies(nx[2], y, d)
        elif ny[0] == "R":  # a & b -> a R b; a R b -> c R d when a -> c and b -> d
            r = (nx[0] == "R" and self.implies(nx[1], ny[1], d)
                 and self.implies(nx[2], ny[2], d)) or (
                self.implies(x, ny[1], d) and self.implies(x, ny[2], d))
        elif ny[0] == "or":
            r = any(self.implies(x, k, d) for k in ny[1])
        elif ny[0] == "and":
            r = all(self.implies(x, k, d) for k in ny[1])
        elif ny[0] in ("X", "WX") and nx[0] in ("X", "WX") and (nx[0] == "X" or
                                                             ny[0] == "WX"):
            r = self.implies(nx[1], ny[1], d)  # X a -> X b, X a -> WX b, WX a -> WX b
        if not r and nx[0] == "R":  # a R b -> b
            r = self.implies(nx[2], y, d)
        if not r and nx[0] == "and":
            r = any(self.implies(k, y, d) for k in nx[1])
        elif not r and nx[0] == "or":
            r = all(self.implies(k, y, d) for k in nx[1])
        self._implies[key] = r
        return r

    def _clause(self, c: frozenset) -> frozenset:
        """A conjunction without the atoms another of its atoms implies."""
        if len(c) < 2:
            return c
        atoms_ = sorted(c)
        keep = [a for a in atoms_ if not any(
            b != a and self.implies(b, a) and (not self.implies(a, b) or b < a)
            for b in atoms_)]
        return frozenset(keep)

    def _clause_implies(self, c: frozenset, d: frozenset) -> bool:
        """Whether conjunction c implies conjunction d: each atom of d is implied by one of c."""
        if len(c) == 1 and len(d) == 1:
            return self.implies(next(iter(c)), next(iter(d)))
        return d <= c or all(any(self.implies(b, a) for b in c) for a in d)

    def _minimal(self, clauses) -> Dnf:
        """The disjunction without redundant clauses: each clause reduced (`_clause`), and a
        clause dropped when it implies another one (of two equivalent ones, the later)."""
        if len(clauses) > MAX_CLAUSES:
            raise _Budget("clauses in one state's obligation", len(clauses), MAX_CLAUSES)
        cs = sorted({self._clause(c) for c in clauses}, key=lambda c: (len(c), sorted(c)))
        if len(cs) < 2:
            return frozenset(cs)
        keep = []
        for i, c in enumerate(cs):
            if not any(i != j and self._clause_implies(c, d) and (
                    j < i or not self._clause_implies(d, c)) for j, d in enumerate(cs)):
                keep.append(c)
        return frozenset(keep)

    # -- DNF over atoms (literals, X, WX, U, R)
    def dnf(self, i: int) -> Dnf:
        r = self._dnf.get(i)
        if r is None:
            node = self.nnf.nodes[i]
            if i == _T:
                r = _TOP
            elif i == _F:
                r = _BOTTOM
            elif node[0] == "and":
                r = _TOP
                for k in node[1]:
                    r = self.dnf_and(r, self.dnf(k))
            elif node[0] == "or":
                r = _BOTTOM
                for k in node[1]:
                    r = self.dnf_or(r, self.dnf(k))
            else:
                r = frozenset({frozenset({i})})
            self._dnf[i] = r
        return r

    def dnf_and(self, a: Dnf, b: Dnf) -> Dnf:
        if not a or not b:
            return _BOTTOM
        if a == _TOP:
            return b
        if b == _TOP or a == b:
            return a
        key = (a, b)
        r = self._and.get(key)
        if r is None:
            r = self._and[key] = self._minimal([x | y for x in a for y in b])
        return r

    def dnf_or(self, a: Dnf, b: Dnf) -> Dnf:
        if a == _TOP or b == _TOP:
            return _TOP
        if not a or a == b:
            return b
        if not b:
            return a
        key = (a, b)
        r = self._or.get(key)
        if r is None:
            r = self._or[key] = self._union(a, b)
        return r

    def _union(self, a: Dnf, b: Dnf) -> Dnf:
        """a or b, both already without redundant clauses: b's clauses that imply one of a's
        are left out, then a's that imply one of the new ones (so every clause dropped implies
        one kept)."""
        if len(a) + len(b) > MAX_CLAUSES:
            raise _Budget("clauses in one state's obligation", len(a) + len(b), MAX_CLAUSES)
        implies = self._clause_implies
        new = [d for d in b if not any(implies(d, c) for c in a)]
        if not new:
            return a
        old = [c for c in a if not any(implies(c, d) for d in new)]
        return frozenset(old + new)

    def s_and(self, s: State, t: State) -> State:
        return self.dnf_and(s[0], t[0]), s[1] and t[1]

    def s_or(self, s: State, t: State) -> State:
        return self.dnf_or(s[0], t[0]), s[1] or t[1]

    # -- partitions: successor state -> guard
    def combine(self, p: dict, q: dict, op) -> dict:
        care = self.care
        if len(p) == 1 and next(iter(p.values())) == care:
            s = next(iter(p))
            out: dict = {}
            for t, g in q.items():
                u = op(s, t)
                out[u] = self.bdd.disj(out[u], g) if u in out else g
            return out
        if len(q) == 1 and next(iter(q.values())) == care:
            return self.combine(q, p, lambda a, b: op(b, a))
        if len(p) * len(q) > 4 * MAX_SUCCESSORS:
            raise _Budget("successors of one state", len(p) * len(q), MAX_SUCCESSORS)
        out = {}
        conj, disj = self.bdd.conj, self.bdd.disj
        for s, g in p.items():
            for t, h in q.items():
                x = conj(g, h)
                if x != BFALSE:
                    u = op(s, t)
                    out[u] = disj(out[u], x) if u in out else x
            if len(out) > MAX_SUCCESSORS:
                raise _Budget("successors of one state", len(out), MAX_SUCCESSORS)
        return out

    def lin(self, i: int) -> dict:
        """The partition of formula i at the current position."""
        r = self._lin.get(i)
        if r is not None:
            return r
        node = self.nnf.nodes[i]
        kind = node[0]
        care = self.care
        if kind == "T":
            r = {_ONE: care}
        elif kind == "F":
            r = {_ZERO: care}
        elif kind == "lit":
            x = self.bdd.var(node[1], node[2])
            r = {}
            for s, g in ((_ONE, self.bdd.conj(care, x)),
                         (_ZERO, self.bdd.conj(care, self.bdd.neg(x)))):
                if g != BFALSE:
                    r[s] = g
        elif kind in ("and", "or"):
            op = self.s_and if kind == "and" else self.s_or
            parts = [self.lin(k) for k in sorted(node[1])]
            r = parts[0]
            for p in parts[1:]:
                r = self.combine(r, p, op)
        elif kind in ("X", "WX"):
            r = {(self.dnf(node[1]), kind == "WX"): care}
        elif kind == "U":  # b or (a and X (a U b))
            again = {(frozenset({frozenset({i})}), False): care}
            r = self.combine(self.lin(node[2]), self.combine(self.lin(node[1]), again,
                                                             self.s_and), self.s_or)
        else:  # R: b and (a or WX (a R b))
            again = {(frozenset({frozenset({i})}), True): care}
            r = self.combine(self.lin(node[2]), self.combine(self.lin(node[1]), again,
                                                             self.s_or), self.s_and)
        self._lin[i] = r
        return r

    def successors(self, d: Dnf) -> dict:
        """The partition of a state's obligation (the next position's letter decides)."""
        r = self._state_lin.get(d)
        if r is None:
            r = {_ZERO: self.care}
            for clause in sorted(d, key=sorted):
                part = {_ONE: self.care}
                for a in sorted(clause):
                    part = self.combine(part, self.lin(a), self.s_and)
                r = self.combine(r, part, self.s_or)
            self._state_lin[d] = r
        return r


# ---------------------------------------------------------------------------- the DFA


@dataclass
class Dfa:
    """A complete DFA over labels: `rows[i]` is [(target, guard)] with disjoint BDD guards over
    `variables` covering every label (restricted to at most one true variable when
    `exclusive`).  State `start` reads the first position; `accepting[i]`: the prefix that led
    to i, as a whole trace, satisfies the formula."""

    variables: tuple[str, ...]
    exclusive: bool
    bdd: BDD
    start: int
    accepting: list[bool]
    rows: list[list[tuple[int, int]]]

    @property
    def size(self) -> int:
        return len(self.rows)

    @property
    def transitions(self) -> int:
        return sum(len(r) for r in self.rows)

    def step(self, i: int, label: frozenset[str] | set[str]) -> int:
        """The successor of state i on a label (propositions the formula does not name are
        not looked at)."""
        bits = [v in label for v in self.variables]
        for j, g in self.rows[i]:
            if self.bdd.evaluate(g, bits):
                return j
        raise ValueError(f"label {sorted(label)} is not in the alphabet")

    def live(self) -> list[bool]:
        """Whether some accepting state is reachable from each state (extension exists)."""
        back: list[list[int]] = [[] for _ in self.rows]
        for i, row in enumerate(self.rows):
            for j, _ in row:
                back[j].append(i)
        ok = list(self.accepting)
        stack = [i for i, a in enumerate(ok) if a]
        while stack:
            for k in back[stack.pop()]:
                if not ok[k]:
                    ok[k] = True
                    stack.append(k)
        return ok


def _explore(prog: _Progression, root: int) -> Dfa:
    start: State = (prog.dnf(root), False)  # the first position must exist
    index = {start: 0}
    states = [start]
    rows: list[list[tuple[int, int]]] = []
    n_trans = 0
    i = 0
    while i < len(states):
        row = []
        for s, g in prog.successors(states[i][0]).items():
            j = index.get(s)
            if j is None:
                j = index[s] = len(states)
                states.append(s)
                if len(states) > MAX_DFA_STATES:
                    raise _Budget("DFA states", len(states), MAX_DFA_STATES)
            row.append((j, g))
        n_trans += len(row)
        if n_trans > MAX_TRANSITIONS:
            raise _Budget("DFA transitions", n_trans, MAX_TRANSITIONS)
        rows.append(row)
        i += 1
    return Dfa((), False, prog.bdd, 0, [s[1] for s in states], rows)


def _refine(rows: list[list[tuple[int, int]]], initial: list[int], bdd: BDD) -> list[int]:
    """Moore's partition refinement over symbolic rows: two states stay together while their
    classes agree and, class by class, so do the guards leading into each class (BDDs are
    canonical, so equal guards are equal ids).  Returns each state's class, numbered by first
    appearance."""
    cls = list(initial)
    n = len(set(cls))
    disj = bdd.disj
    while True:
        ids: dict[tuple, int] = {}
        new = []
        for i, row in enumerate(rows):
            by: dict[int, int] = {}
            for j, g in row:
                c = cls[j]
                by[c] = disj(by[c], g) if c in by else g
            new.append(ids.setdefault((cls[i], frozenset(by.items())), len(ids)))
        if len(ids) == n:
            order: dict[int, int] = {}
            return [order.setdefault(c, len(order)) for c in new]
        cls, n = new, len(ids)


def _quotient(dfa: Dfa, cls: list[int]) -> Dfa:
    n = max(cls) + 1
    rows: list[list[tuple[int, int]] | None] = [None] * n
    acc = [False] * n
    for i, row in enumerate(dfa.rows):
        c = cls[i]
        if rows[c] is None:
            by: dict[int, int] = {}
            for j, g in row:
                d = cls[j]
                by[d] = dfa.bdd.disj(by[d], g) if d in by else g
            rows[c] = sorted(by.items())
            acc[c] = dfa.accepting[i]
    return replace(dfa, start=cls[dfa.start], accepting=acc, rows=rows)  # type: ignore[arg-type]


def minimal_dfa(f: Formula, variables: Sequence[str] | None = None,
                exclusive: bool = False) -> Dfa:
    """The minimal complete DFA of the formula's language over non-empty traces (its dead state
    included when reachable).  `variables`: the propositions, in BDD order (default: the
    formula's, in order of first use); only the formula's own matter.  Raises `LtlfError`
    (the size budget, located at the formula)."""
    names = tuple(variables) if variables is not None else tuple(propositions(f))
    names = tuple(n for n in names if n in set(propositions(f)))
    nnf = _Nnf()
    root = nnf.of(f, {n: i for i, n in enumerate(names)})
    prog = _Progression(nnf, len(names), exclusive)
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 5_000))  # the progression recurses on the nesting
    try:
        dfa = _explore(prog, root)
    except RecursionError:  # not expected within MAX_DEPTH: a located refusal all the same
        raise _error("the formula is nested too deep for the construction", f.loc,
                     "too-large") from None
    except _Budget as b:
        raise _error(f"the automaton of this formula is too large: more than {b.limit:,} "
                     f"{b.what} ({b.reached:,} reached); simplify the formula or split it "
                     f"into composed parts", f.loc, "too-large") from None
    finally:
        sys.setrecursionlimit(limit)
    dfa = replace(dfa, variables=names, exclusive=exclusive)
    return _quotient(dfa, _refine(dfa.rows, [int(a) for a in dfa.accepting], dfa.bdd))


def minimise(dfa: Dfa) -> Dfa:
    """The minimal DFA of another `Dfa`'s language (its states reachable from the start,
    merged by Moore's refinement), in the same BDD manager; state 0 is the start."""
    seen = {dfa.start: 0}
    order = [dfa.start]
    for i in order:
        for j, _ in dfa.rows[i]:
            if j not in seen:
                seen[j] = len(order)
                order.append(j)
    rows = [[(seen[j], g) for j, g in dfa.rows[i]] for i in order]
    part = replace(dfa, start=0, accepting=[dfa.accepting[i] for i in order], rows=rows)
    return _quotient(part, _refine(rows, [int(a) for a in part.accepting], dfa.bdd))


# ---------------------------------------------------------------------------- the machine


@dataclass(frozen=True)
class LtlfMachine:
    """A formula's machine as IR pieces, with its sizes and build time."""

    states: tuple[ir.StateDecl, ...]
    transitions: tuple[ir.Transition, ...]
    start: str
    reading: Reading
    dfa_states: int
    seconds: float
    warnings: tuple[Diagnostic, ...] = ()

    @property
    def size(self) -> dict[str, int]:
        return {"states": len(self.states), "transitions": len(self.transitions),
                "dfa_states": self.dfa_states}


_DONE, _FAIL = -1, -2


def machine_graph(dfa: Dfa, reading: Reading) -> tuple[int, list[list[tuple[int, int]]]]:
    """The machine of a reading: (start, rows) over normal states 0..k-1, targets `_DONE` and
    `_FAIL` for the terminals; minimised after the terminals are merged.  State 0 is the
    start, the others in breadth-first order."""
    live = dfa.live()
    n = dfa.size
    # node n: done, node n + 1: fail (absorbing); kinds: 0 normal, 1 done, 2 fail
    kind = []
    for i in range(n):
        if i != dfa.start and not live[i]:
            kind.append(2)
        elif reading == "goal" and dfa.accepting[i]:
            kind.append(1)
        else:
            kind.append(0)
    care = _care(dfa) if dfa.exclusive else BTRUE
    rows = [[(j if kind[j] == 0 else n + kind[j] - 1, g) for j, g in row] for row in dfa.rows]
    rows += [[(n, care)], [(n + 1, care)]]
    kinds = [*kind, 1, 2]
    # the start state keeps a class of its own when it is dead (an unsatisfiable formula)
    initial = [k if not (i == dfa.start and not live[i]) else 3 for i, k in enumerate(kinds)]
    cls = _refine(rows, initial, dfa.bdd)
    done_c, fail_c = cls[n], cls[n + 1]
    order: dict[int, int] = {cls[dfa.start]: 0}
    queue = [dfa.start]
    rep: dict[int, int] = {cls[dfa.start]: dfa.start}
    while queue:
        i = queue.pop(0)
        for j, _ in sorted(rows[i], key=lambda x: x[0]):
            c = cls[j]
            if c not in order and c not in (done_c, fail_c):
                order[c] = len(order)
                rep[c] = j
                queue.append(j)
    out: list[list[tuple[int, int]]] = []
    for c, _k in sorted(order.items(), key=lambda x: x[1]):
        by: dict[int, int] = {}
        for j, g in rows[rep[c]]:
            d = cls[j]
            t = _DONE if d == done_c else _FAIL if d == fail_c else order[d]
            by[t] = dfa.bdd.disj(by[t], g) if t in by else g
        out.append(sorted(by.items(), key=lambda x: (x[0] < 0, x[0] == _FAIL, x[0])))
    return 0, out


def _care(dfa: Dfa) -> int:
    """The union of one row's guards: every label (at most one true variable if exclusive)."""
    u = BFALSE
    for _, g in dfa.rows[0]:
        u = dfa.bdd.disj(u, g)
    return u


def _isop(bdd: BDD, lo: int, hi: int, n: int, memo: dict) -> tuple[list[dict[int, bool]], int]:
    """Minato's irredundant sum of products of some f with lo <= f <= hi: (cubes, f)."""
    if lo == BFALSE:
        return [], BFALSE
    if hi == BTRUE:
        return [{}], BTRUE
    key = (lo, hi)
    if key in memo:
        return memo[key]
    x = min(bdd.level(lo), bdd.level(hi))
    l0, l1 = bdd.cofactors(lo, x)
    h0, h1 = bdd.cofactors(hi, x)
    c0, f0 = _isop(bdd, bdd.conj(l0, bdd.neg(h1)), h0, n, memo)
    c1, f1 = _isop(bdd, bdd.conj(l1, bdd.neg(h0)), h1, n, memo)
    rest = bdd.disj(bdd.conj(l0, bdd.neg(f0)), bdd.conj(l1, bdd.neg(f1)))
    cd, fd = _isop(bdd, rest, bdd.conj(h0, h1), n, memo)
    f = bdd.disj(bdd.disj(bdd.conj(bdd.var(x, False), f0), bdd.conj(bdd.var(x, True), f1)), fd)
    cubes = [{**c, x: False} for c in c0] + [{**c, x: True} for c in c1] + cd
    memo[key] = (cubes, f)
    return cubes, f


def _or(args: list[ir.Guard], loc: Location) -> ir.Guard:
    return args[0] if len(args) == 1 else ir.GOr(tuple(args), loc)


def _and(args: list[ir.Guard], loc: Location) -> ir.Guard:
    return args[0] if len(args) == 1 else ir.GAnd(tuple(args), loc)


def _cube(bdd: BDD, g: int) -> dict[int, bool] | None:
    """The literals of a BDD that is one conjunction of literals (one path to true), else
    None: most guards of a DFA over free propositions are such cubes."""
    out: dict[int, bool] = {}
    while g > BTRUE:
        level = bdd.level(g)
        low, high = bdd.cofactors(g, level)
        if low == BFALSE:
            out[level], g = True, high
        elif high == BFALSE:
            out[level], g = False, low
        else:
            return None
    return out if g == BTRUE else None


def guard_of(dfa: Dfa, g: int, loc: Location, memo: dict | None = None
             ) -> tuple[ir.Guard, int]:
    """A BDD guard as a `.cra` guard, and its size (literals): with exclusive propositions,
    the labels it holds on (`a or b`, or `not (a or b)` when the empty label is among them);
    otherwise an irredundant sum of products."""
    names = dfa.variables
    if dfa.exclusive:
        n = len(names)
        hit = [dfa.bdd.evaluate(g, [k == i for k in range(n)]) for i in range(n)]
        none = dfa.bdd.evaluate(g, [False] * n)
        if not none:
            props = [ir.GProp(names[i], loc) for i in range(n) if hit[i]]
            return _or(props, loc), len(props)  # type: ignore[arg-type]
        props = [ir.GProp(names[i], loc) for i in range(n) if not hit[i]]
        if not props:
            return ir.GConst(True, loc), 0
        return ir.GNot(_or(props, loc), loc), len(props)  # type: ignore[arg-type]
    cube = _cube(dfa.bdd, g)
    cubes = [cube] if cube is not None else _isop(dfa.bdd, g, g, len(names),
                                                   {} if memo is None else memo)[0]
    if cubes == [{}]:
        return ir.GConst(True, loc), 0
    memo = {} if memo is None else memo
    lits = memo.get("literals")
    if lits is None:  # one node per literal, shared by every guard (IR nodes are immutable)
        pos = [ir.GProp(n, loc) for n in names]
        lits = memo["literals"] = (pos, [ir.GNot(p, loc) for p in pos])
    terms = []
    for c in cubes:
        terms.append(_and([lits[0][v] if c[v] else lits[1][v] for v in sorted(c)], loc))
    return _or(terms, loc), sum(len(c) for c in cubes)


def _fresh(base: str, taken: set[str]) -> str:
    name, i = base, 1
    while name in taken:
        name, i = f"{base}_{i}", i + 1
    taken.add(name)
    return name


def build(f: Formula, propositions_: Sequence[str], *, exclusive: bool, reading: Reading,
          reward: ir.Term | None = None, taken: Sequence[str] = (),
          loc: Location | None = None) -> LtlfMachine:
    """The machine of a formula over declared propositions (raises `LtlfError`).

    Goal: the rules into `done` pay `reward` (default 1).  Constraint: there is no `done`; the
    rules into `fail` pay `reward` (default none).  `taken`: names the generated states
    avoid; `loc` locates the generated declarations and rules."""
    t0 = time.perf_counter()
    loc = loc or f.loc
    validate(f, propositions_)
    dfa = minimal_dfa(f, propositions_, exclusive)
    live = dfa.live()
    if not live[dfa.start]:
        why = ("the task could never be completed" if reading == "goal" else
               "every episode would fail on its first step")
        how = " (declared exclusive: at most one holds per step)" if exclusive else ""
        raise _error(f"the formula is unsatisfiable over these propositions{how}: {why}",
                     f.loc, "ltlf-unsatisfiable")
    warnings = []
    if reading == "goal" and dfa.accepting[dfa.step(dfa.start, frozenset())]:
        warnings.append(Diagnostic(
            "warning", "as a goal, this formula is satisfied by one step on which none of its "
            "propositions holds, so the task completes on the first such step; a condition "
            "that must hold throughout the episode is an 'ltlf constraint'", f.loc,
            code="ltlf-trivial-goal"))
    start, rows = machine_graph(dfa, reading)
    used = set(propositions_) | set(taken)
    names = [_fresh(f"u{i}", used) for i in range(len(rows))]
    done = _fresh("done", used) if reading == "goal" else ""
    fail = _fresh("fail", used)
    if reading == "goal":
        pay_done, pay_fail = reward if reward is not None else ir.TNum(1.0, loc), None
    else:
        pay_done, pay_fail = None, reward
    rules: list[ir.Transition] = []
    has_fail = False
    memo: dict = {}  # ISOP sub-results, shared by every guard of the machine
    for u, row in enumerate(rows):
        guards = [(t, *guard_of(dfa, g, loc, memo)) for t, g in row]
        # the most complex guard (the self-loop on a tie) is written `otherwise`
        other = max(range(len(guards)), key=lambda k: (guards[k][2], guards[k][0] == u))
        for k, (t, guard, _size) in enumerate(guards):
            target = done if t == _DONE else fail if t == _FAIL else names[t]
            has_fail = has_fail or t == _FAIL
            pay = pay_done if t == _DONE else pay_fail if t == _FAIL else None
            if k != other:
                rules.append(ir.Transition(names[u], target, guard, (), pay, loc, loc, loc))
        t, _guard, _size = guards[other]
        target = done if t == _DONE else fail if t == _FAIL else names[t]
        pay = pay_done if t == _DONE else pay_fail if t == _FAIL else None
        rules.append(ir.Transition(names[u], target, None, (), pay, loc, loc, loc))
    states = [ir.StateDecl(s, "normal", loc) for s in names]
    if reading == "goal":
        states.append(ir.StateDecl(done, "accept", loc))
    if has_fail:
        states.append(ir.StateDecl(fail, "reject", loc))
    return LtlfMachine(tuple(states), tuple(rules), names[start], reading, dfa.size,
                       time.perf_counter() - t0, tuple(warnings))


# ---------------------------------------------------------------------------- inside a spec


def _conflicts(spec: ir.Spec) -> list[Diagnostic]:
    """A spec with an `ltlf` statement gets its states and rules from it."""
    first = spec.ltlf[0].loc
    diags = [Diagnostic("error", "only one 'ltlf' statement per spec; to combine formulas, "
                        "compose them (machine m = ltlf goal \"...\" and ltlf constraint "
                        "\"...\")", d.loc, code="ltlf", notes=(("first one here", first),))
             for d in spec.ltlf[1:]]
    clashes: list[tuple[str, Location]] = []
    clashes += [(f"'{s.kind if s.kind != 'normal' else 'states'}' declaration", s.loc)
                for s in spec.states[:1]]
    clashes += [("'counters' declaration", c.loc) for c in spec.counters[:1]]
    clashes += [("transition", t.loc) for t in spec.transitions[:1]]
    clashes += [("'pattern' statement", p.loc) for p in spec.patterns[:1]]
    clashes += [("'start' declaration", s.loc) for s in spec.settings if s.key == "start"][:1]
    for what, where in clashes:
        diags.append(Diagnostic("error", f"a spec with an 'ltlf' statement gets its states and "
                                f"transitions from the formula; remove this {what}", where,
                                code="ltlf", notes=(("the formula", first),)))
    decl = spec.ltlf[0]
    if spec.imports or spec.composition is not None:
        diags.append(Diagnostic("error", "in a composition an LTLf formula is a part of the "
                                "expression: write 'machine NAME = ltlf goal \"...\" and ...'",
                                decl.loc, code="ltlf"))
    if decl.reading == "constraint" and spec.continuing is None:
        diags.append(Diagnostic(
            "error", "a spec whose machine is an 'ltlf constraint' never completes: use the "
            "constraint inside a composition (machine m = ltlf constraint \"...\" and TASK), "
            "write it as a goal, or declare the spec 'continuing'", decl.loc, code="ltlf"))
    return diags


def formula_base(decl: ir.LtlfDecl) -> Location:
    """Where the formula's first character sits (one past the opening quote)."""
    q = decl.formula_loc
    return Location(q.file, q.line, q.column + 1, q.line, q.column + 2)


def machine_of(decl: ir.LtlfDecl, props: Sequence[str], exclusive: bool,
               taken: Sequence[str] = ()) -> LtlfMachine:
    """The machine of one `ltlf` statement or part (raises `LtlfError`)."""
    f = parse_formula(decl.formula, formula_base(decl))
    return build(f, props, exclusive=exclusive, reading=decl.reading, reward=decl.reward,
                 taken=taken, loc=decl.loc)


def expand_spec(spec: ir.Spec, text: str | None = None) -> ir.Spec:
    """The spec with its `ltlf` statement expanded into ordinary states and rules (`ltlf` is
    then empty, so printing it prints the machine).  Raises `CraError` (located)."""
    if not spec.ltlf:
        return spec
    sources = {spec.file: text} if text is not None else {}
    diags = _conflicts(spec)
    if diags:
        raise CraError(diags, sources)
    decl = spec.ltlf[0]
    try:
        m = machine_of(decl, [p.name for p in spec.propositions], spec.exclusive,
                       [f.name for f in spec.features])
    except LtlfError as err:
        raise CraError(list(err.diagnostics), sources) from None
    return replace(spec, start=m.start, states=m.states, transitions=m.transitions, ltlf=(),
                   settings=(*spec.settings, ir.Setting("start", m.start, decl.loc)),
                   warnings=(*spec.warnings, *m.warnings))


def display(decl: ir.LtlfDecl) -> str:
    """`ltlf goal "F a"` (and its reward), as a composition's size report names the part."""
    return clip(format_ltlf(decl), 60)


# ---------------------------------------------------------------------------- a whole spec

LTLF_FILE = "<ltlf>"
"""The file name of diagnostics about a formula given on the command line."""


def ltlf_spec(text: str, *, propositions_: Sequence[str] | None = None,
              exclusive: bool = False, reading: Reading = "goal", name: str = "ltlf",
              horizon: int | None = None, reward: float | None = None
              ) -> tuple[ir.Spec, LtlfMachine]:
    """A whole spec for a formula (`cra from-ltlf`); `propositions_` default to the formula's
    own in order of first use.  A constraint is written as a `continuing` spec (it never
    completes).  Raises `CraError` located in the formula text (file `<ltlf>`)."""
    loc = Location(LTLF_FILE, 1, 1)
    try:
        f = parse_formula(text, loc)
        props = list(propositions_) if propositions_ is not None else propositions(f)
        m = build(f, props, exclusive=exclusive, reading=reading,
                  reward=ir.TNum(float(reward), loc) if reward is not None else None, loc=loc)
    except LtlfError as err:
        raise CraError(list(err.diagnostics), {LTLF_FILE: text}) from None
    spec = ir.Spec(file=LTLF_FILE, name=name, horizon=horizon, start=m.start,
                   exclusive=exclusive,
                   propositions=tuple(ir.PropositionDecl(p, loc) for p in props),
                   counters=(), features=(), states=m.states, transitions=m.transitions,
                   settings=(), loc=loc,
                   continuing=ir.Continuing(None, loc) if reading == "constraint" else None)
    return spec, m


def header(text: str, reading: Reading) -> str:
    """The comment at the top of a generated spec: the formula and how it is read."""
    how = ("completes on the first step after which the trace so far satisfies it,\nand "
           "fails as soon as no continuation can satisfy it" if reading == "goal" else
           "never completes; it fails as soon as no\ncontinuation can satisfy it (a continuing "
           "spec; compose it with a goal using 'and')")
    return (f"The LTLf formula {text}, generated by `cra from-ltlf` (docs/language.md, "
            f"\"LTLf\").\nRead as a {reading}: the task {how}.")
