"""Counting patterns: a language such as `A^n B C^n` -> the states, counters and rules of a CRA.

The thesis gives its tasks as languages (Section 4.2.2: L = {A^N B C^N}; Section 4.6:
{T1^N T2^N T3^N}).  A pattern is a sequence of blocks, each a regular expression over
propositions raised to an exponent variable (`^n`) or a fixed count (`{3}`).  This module is the
whole pipeline, written once:

    text --parse_pattern--> located AST --_build_nfa--> NFA with counter edges
         --_Subsets (subset construction over letters x zero patterns)--> minimised table
         --_emit--> IR states, counters and transitions (an ordinary `ir.Spec`)

Counting.  A variable used k >= 2 times gets k - 1 counters.  Its first block counts *up*: each
iteration after the first adds 1 to each of its counters, so a counter holds n - 1.  Each later
block counts one counter *down*: an iteration that starts while the counter is non-zero
subtracts 1, one that starts at zero is the last.  Keeping n - 1 rather than n lets the machine
know, with zero tests only, that the iteration it is reading is the last one, so the task
completes on the very step that completes the word (the thesis's hand-written `anbcn` completes
one step later, on a tautology edge).  A variable used once (`R^n`, n >= 1) is `R+`.

Determinism.  The subset construction runs over (letter, zero pattern) pairs; it refuses a
pattern when two readings of the same prefix would change the counters differently, which is
exactly when no deterministic counter machine of this shape recognises it (for instance
`(a|aa)^n b^n`, or `a* a^n b^n`).  Such refusals, and every other problem, are located
diagnostics inside the pattern text.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

from cra_lang.lang import ir
from cra_lang.lang.diagnostics import CraError, Diagnostic, Location, clip, did_you_mean

MAX_NESTING = 100
"""Deepest parenthesis nesting inside a pattern (the pattern parser is recursive)."""
MAX_COUNT = 1000
"""Largest fixed count `{k}`."""
MAX_NFA_STATES = 20_000
"""Largest automaton built from a pattern (fixed counts multiply it)."""
MAX_MACHINE_STATES = 2_000
"""Most states of a generated machine (the subset construction can be exponential)."""
MAX_COUNTERS = 8
"""Most counters a pattern may need (each doubles the zero patterns a state is tabled on)."""
MAX_TABLE_CELLS = 2_000_000
"""Most (state, letter, zero pattern) cells the construction fills."""


class PatternError(Exception):
    """A pattern that cannot be parsed or turned into a deterministic counter machine."""

    def __init__(self, diagnostics: Sequence[Diagnostic]):
        super().__init__("; ".join(d.message for d in diagnostics))
        self.diagnostics = tuple(diagnostics)


def _error(msg: str, loc: Location, code: str = "pattern") -> PatternError:
    return PatternError([Diagnostic("error", msg, loc, code=code)])


# ---------------------------------------------------------------------------- the AST


@dataclass(frozen=True)
class Atom:
    """A proposition: matches a step whose (non-ignored) label is exactly {name}."""

    name: str
    loc: Location


@dataclass(frozen=True)
class Cat:
    items: tuple[Regex, ...]
    loc: Location


@dataclass(frozen=True)
class Alt:
    options: tuple[Regex, ...]
    loc: Location


@dataclass(frozen=True)
class Repeat:
    """`x*`, `x+`, `x?`, or `x{k}` (op "{}" with count k)."""

    arg: Regex
    op: str
    count: int
    loc: Location


Regex = Atom | Cat | Alt | Repeat


@dataclass(frozen=True)
class Block:
    """A top-level item: a regular expression, counted by `var` (None: once, or a fixed `{k}`
    already inside `regex`)."""

    regex: Regex
    var: str | None
    var_loc: Location | None
    loc: Location
    text: str


@dataclass(frozen=True)
class Pattern:
    blocks: tuple[Block, ...]
    text: str
    loc: Location

    def variables(self) -> dict[str, list[int]]:
        """Each exponent variable and the indices of the blocks it counts, in order."""
        out: dict[str, list[int]] = {}
        for i, b in enumerate(self.blocks):
            if b.var is not None:
                out.setdefault(b.var, []).append(i)
        return out

    def atoms(self) -> list[Atom]:
        """Every proposition occurrence, in source order."""
        out: list[Atom] = []
        for b in self.blocks:
            out.extend(_atoms(b.regex))
        return out


def _kids(r: Regex) -> tuple[Regex, ...]:
    if isinstance(r, Cat):
        return r.items
    if isinstance(r, Alt):
        return r.options
    if isinstance(r, Repeat):
        return (r.arg,)
    return ()


def _atoms(r: Regex) -> list[Atom]:
    out, stack = [], [r]
    while stack:
        node = stack.pop()
        if isinstance(node, Atom):
            out.append(node)
        stack.extend(reversed(_kids(node)))
    return out


def nullable(r: Regex) -> bool:
    """Whether the expression matches the empty word."""
    if isinstance(r, Atom):
        return False
    if isinstance(r, Cat):
        return all(nullable(x) for x in r.items)
    if isinstance(r, Alt):
        return any(nullable(x) for x in r.options)
    return r.op in "*?" or nullable(r.arg)


# ---------------------------------------------------------------------------- parsing

_TOKEN = re.compile(r"\s+|(?P<name>[A-Za-z_][A-Za-z0-9_]*)|(?P<int>[0-9]+)|(?P<sym>[()|*+?^{}])")


@dataclass(frozen=True)
class _Tok:
    kind: str  # "name", "int", a symbol, or "end"
    text: str
    start: int
    end: int


class _Parser:
    """Recursive descent over the pattern's tokens; positions map into the enclosing file."""

    def __init__(self, text: str, base: Location):
        self.text, self.base = text, base
        self.toks = self._tokens()
        self.i = 0
        self.depth = 0

    def loc(self, start: int, end: int | None = None) -> Location:
        """The file location of text offsets [start, end) (the pattern is one line)."""
        end = start + 1 if end is None else max(end, start + 1)
        return Location(self.base.file, self.base.line, self.base.column + start,
                        self.base.line, self.base.column + end)

    def _tokens(self) -> list[_Tok]:
        out, pos = [], 0
        while pos < len(self.text):
            m = _TOKEN.match(self.text, pos)
            if m is None:
                raise _error(f"unexpected character {self.text[pos]!r} in a pattern (a pattern "
                             f"is made of propositions, ( ) | * + ? ^name and {{count}})",
                             self.loc(pos))
            if m.lastgroup is not None:
                kind = m.lastgroup if m.lastgroup != "sym" else m.group()
                out.append(_Tok(kind, m.group(), m.start(), m.end()))
            pos = m.end()
        out.append(_Tok("end", "", len(self.text), len(self.text)))
        return out

    @property
    def tok(self) -> _Tok:
        return self.toks[self.i]

    def take(self) -> _Tok:
        t = self.toks[self.i]
        self.i += 1
        return t

    def unexpected(self, expected: str) -> PatternError:
        t = self.tok
        found = "end of the pattern" if t.kind == "end" else f"{t.text!r} in the pattern"
        return _error(f"unexpected {found}; expected {expected}",
                      self.loc(t.start, t.end))

    def pattern(self) -> Pattern:
        blocks = []
        while self.tok.kind != "end":
            if self.tok.kind == "|":
                raise _error("'|' at the top level of a pattern: group the alternatives in "
                             "parentheses, e.g. '(a b | c)'", self.loc(self.tok.start))
            blocks.append(self.block())
        if not blocks:
            raise _error("empty pattern", self.loc(0))
        end = self.toks[-1].end
        return Pattern(tuple(blocks), self.text, self.loc(0, end))

    def block(self) -> Block:
        start = self.tok.start
        regex = self.item()
        var = var_loc = None
        if self.tok.kind == "^":
            caret = self.take()
            if self.tok.kind == "int":
                n = self.tok.text
                raise _error(f"an exponent is a variable name; for a fixed count write "
                             f"'{{{n}}}' instead of '^{n}'", self.loc(caret.start, self.tok.end))
            if self.tok.kind != "name":
                raise self.unexpected("an exponent variable after '^'")
            t = self.take()
            var, var_loc = t.text, self.loc(t.start, t.end)
            if self.tok.kind in ("*", "+", "?", "{", "^"):
                raise _error(f"nothing may follow the exponent '^{var}' of a block: put the "
                             f"block in parentheses first", self.loc(self.tok.start))
        end = self.toks[self.i - 1].end
        return Block(regex, var, var_loc, self.loc(start, end), self.text[start:end])

    def item(self) -> Regex:
        start = self.tok.start
        node = self.primary()
        while self.tok.kind in ("*", "+", "?", "{"):
            op = self.take()
            count = 0
            if op.kind == "{":
                count = self.count(op)
            node = Repeat(node, op.kind if op.kind != "{" else "{}", count,
                          self.loc(start, self.toks[self.i - 1].end))
        return node

    def count(self, brace: _Tok) -> int:
        if self.tok.kind != "int":
            raise self.unexpected("a count after '{'")
        t = self.take()
        if len(t.text) > 6 or not 1 <= int(t.text) <= MAX_COUNT:
            raise _error(f"a fixed count must be between 1 and {MAX_COUNT}",
                         self.loc(t.start, t.end))
        if self.tok.kind != "}":
            raise self.unexpected("'}'")
        self.take()
        return int(t.text)

    def primary(self) -> Regex:
        t = self.tok
        if t.kind == "name":
            self.take()
            return Atom(t.text, self.loc(t.start, t.end))
        if t.kind == "(":
            self.depth += 1
            if self.depth > MAX_NESTING:
                raise _error(f"parentheses nested too deep (limit {MAX_NESTING})",
                             self.loc(t.start))
            self.take()
            node = self.alt()
            if self.tok.kind == "^":
                raise _error("an exponent '^name' counts a whole top-level block; it cannot "
                             "appear inside parentheses", self.loc(self.tok.start))
            if self.tok.kind != ")":
                raise self.unexpected("')' or '|'")
            close = self.take()
            self.depth -= 1
            return _relocate(node, self.loc(t.start, close.end))
        if t.kind == "int":
            raise _error(f"a number {t.text!r} in a pattern: counts are written '{{{t.text}}}' "
                         f"after a block", self.loc(t.start, t.end))
        raise self.unexpected("a proposition or '('")

    def alt(self) -> Regex:
        start = self.tok.start
        options = [self.cat()]
        while self.tok.kind == "|":
            self.take()
            options.append(self.cat())
        if len(options) == 1:
            return options[0]
        return Alt(tuple(options), self.loc(start, self.toks[self.i - 1].end))

    def cat(self) -> Regex:
        start = self.tok.start
        items = []
        while self.tok.kind in ("name", "(", "int"):
            items.append(self.item())
        if not items:
            raise self.unexpected("a proposition or '('")
        if len(items) == 1:
            return items[0]
        return Cat(tuple(items), self.loc(start, self.toks[self.i - 1].end))


def _relocate(node: Regex, loc: Location) -> Regex:
    """A parenthesised expression is located at its parentheses."""
    return node if isinstance(node, Atom) else replace(node, loc=loc)


def parse_pattern(text: str, base: Location | None = None) -> Pattern:
    """Parse pattern text; `base` is where its first character sits in the enclosing file."""
    return _Parser(text, base or Location("<pattern>", 1, 1)).pattern()


# ---------------------------------------------------------------------------- validation


def validate(pat: Pattern, propositions: Sequence[str], ignore: Sequence[str] = ()) -> None:
    """Every problem that does not need the automaton: names, counted blocks, the empty word."""
    diags: list[Diagnostic] = []
    known = set(propositions)
    ignored = set(ignore)
    for a in pat.atoms():
        if a.name not in known:
            diags.append(Diagnostic("error", f"unknown proposition '{a.name}' in the pattern"
                                    f"{did_you_mean(a.name, sorted(known))}", a.loc,
                                    code="unknown-proposition"))
        elif a.name in ignored:
            diags.append(Diagnostic("error", f"'{a.name}' is both read by the pattern and "
                                    f"ignored", a.loc, code="pattern"))
    counted = {v for v, uses in pat.variables().items() if len(uses) >= 2}
    for b in pat.blocks:
        if b.var is not None and b.var in counted and nullable(b.regex):
            diags.append(Diagnostic(
                "error", f"the block '{clip(b.text)}' can match the empty word, so how many "
                f"times it repeats is ambiguous; a block counted by a shared variable must "
                f"read at least one step per repetition", b.loc, code="pattern"))
    if not diags and all(nullable(b.regex) for b in pat.blocks):
        diags.append(Diagnostic("error", "the pattern matches the empty word, so the task "
                                "would be complete before any step", pat.loc, code="pattern"))
    if diags:
        raise PatternError(diags)


# ---------------------------------------------------------------------------- the NFA


@dataclass(frozen=True)
class _Edge:
    """An ε-edge; `tests` (counter, is_zero) hold before the step, `ops` (counter, delta)."""

    dst: int
    tests: tuple[tuple[int, bool], ...] = ()
    ops: tuple[tuple[int, int], ...] = ()
    block: int = -1


@dataclass
class _NFA:
    eps: list[list[_Edge]] = field(default_factory=list)
    letters: list[list[tuple[str, int]]] = field(default_factory=list)
    counters: list[tuple[str, int]] = field(default_factory=list)  # (variable, block index)
    start: int = 0
    final: int = 0
    loc: Location | None = None

    def new(self) -> int:
        if len(self.eps) >= MAX_NFA_STATES:
            raise _error(f"the pattern is too large: more than {MAX_NFA_STATES:,} automaton "
                         f"states (fixed counts multiply the size)", self.loc)  # type: ignore
        self.eps.append([])
        self.letters.append([])
        return len(self.eps) - 1

    def link(self, a: int, b: int, **kw) -> None:
        self.eps[a].append(_Edge(b, **kw))

    def fragment(self, r: Regex) -> tuple[int, int]:
        """Thompson's construction: fresh (start, end) states for `r`."""
        s, e = self.new(), self.new()
        if isinstance(r, Atom):
            self.letters[s].append((r.name, e))
        elif isinstance(r, Cat):
            cur = s
            for x in r.items:
                a, b = self.fragment(x)
                self.link(cur, a)
                cur = b
            self.link(cur, e)
        elif isinstance(r, Alt):
            for x in r.options:
                a, b = self.fragment(x)
                self.link(s, a)
                self.link(b, e)
        elif r.op == "{}":
            cur = s
            for _ in range(r.count):
                a, b = self.fragment(r.arg)
                self.link(cur, a)
                cur = b
            self.link(cur, e)
        else:
            a, b = self.fragment(r.arg)
            self.link(s, a)
            self.link(b, e)
            if r.op in "*+":
                self.link(b, a)
            if r.op in "*?":
                self.link(s, e)
        return s, e


def _build_nfa(pat: Pattern) -> _NFA:
    """The pattern's automaton: Thompson fragments glued by counting edges (module docstring)."""
    nfa = _NFA(loc=pat.loc)
    uses = pat.variables()
    counter_of: dict[tuple[str, int], int] = {}  # (variable, occurrence j >= 1) -> counter
    for v, blocks in uses.items():
        for j, bi in enumerate(blocks[1:], 1):
            counter_of[(v, j)] = len(nfa.counters)
            nfa.counters.append((v, bi))
    if len(nfa.counters) > MAX_COUNTERS:
        v, bi = nfa.counters[MAX_COUNTERS]
        raise _error(f"the pattern needs {len(nfa.counters)} counters; at most {MAX_COUNTERS} "
                     f"are supported", pat.blocks[bi].loc)
    cur = nfa.start = nfa.new()
    for i, b in enumerate(pat.blocks):
        occurrence = uses[b.var].index(i) if b.var is not None else 0
        shared = b.var is not None and len(uses[b.var]) >= 2
        if not shared:
            regex = b.regex if b.var is None else Repeat(b.regex, "+", 0, b.loc)
            s, e = nfa.fragment(regex)
            nfa.link(cur, s)
            cur = e
        elif occurrence == 0:  # counts up: every iteration after the first adds 1
            s, e = nfa.fragment(b.regex)
            after = nfa.new()
            nfa.link(cur, s)
            nfa.link(e, after)
            ups = tuple((counter_of[(b.var, j)], 1) for j in range(1, len(uses[b.var])))
            nfa.link(after, s, ops=ups, block=i)
            cur = after
        else:  # counts down: non-zero -> subtract and repeat; zero -> this is the last
            c = counter_of[(b.var, occurrence)]  # type: ignore[index]
            between = nfa.new()  # its own node: iterations must not loop back into the past
            nfa.link(cur, between)
            s1, e1 = nfa.fragment(b.regex)
            nfa.link(between, s1, tests=((c, False),), ops=((c, -1),), block=i)
            nfa.link(e1, between)
            s2, e2 = nfa.fragment(b.regex)
            nfa.link(between, s2, tests=((c, True),), block=i)
            cur = e2
    nfa.final = cur
    return nfa


def _live(nfa: _NFA) -> set[int]:
    """States on some path from the start to the final state (counters ignored)."""
    n = len(nfa.eps)
    fwd: list[list[int]] = [[] for _ in range(n)]
    back: list[list[int]] = [[] for _ in range(n)]
    for a in range(n):
        for b in [e.dst for e in nfa.eps[a]] + [d for _, d in nfa.letters[a]]:
            fwd[a].append(b)
            back[b].append(a)

    def reach(root: int, adj: list[list[int]]) -> set[int]:
        seen, stack = {root}, [root]
        while stack:
            for y in adj[stack.pop()]:
                if y not in seen:
                    seen.add(y)
                    stack.append(y)
        return seen

    return reach(nfa.start, fwd) & reach(nfa.final, back)


# ---------------------------------------------------------------------------- subset construction

ACCEPT, FAIL = -1, -2
"""Targets of the generated table besides the machine's normal states."""

Ops = tuple[int, ...]  # one delta per counter


@dataclass(frozen=True)
class _Path:
    state: int
    tests: frozenset[tuple[int, bool]]
    ops: tuple[tuple[int, int], ...]
    block: int


class _Subsets:
    """Subset construction over letters x zero patterns, with counter updates kept consistent.

    A machine state is the set of automaton states the prefix read so far can be in (right
    after a letter); all of them share one counter vector, because the construction refuses a
    step whose readings would update the counters differently.
    """

    def __init__(self, nfa: _NFA, pat: Pattern, letters: Sequence[str]):
        self.nfa, self.pat, self.letters = nfa, pat, tuple(letters)
        self.k = len(nfa.counters)
        self.live = _live(nfa)
        self.sets: list[frozenset[int]] = []
        self.index: dict[frozenset[int], int] = {}
        self.witness: list[tuple[str, ...]] = []
        # table[u][letter][z] = (target, ops); z is a bitmask, bit i set when counter i != 0
        self.table: list[list[list[tuple[int, Ops]]]] = []
        self.cells = 0

    def closure(self, roots: frozenset[int]) -> list[_Path]:
        """Every ε-path from the roots that stays inside live states, with its tests and ops."""
        out: list[_Path] = []
        seen: set[tuple] = set()
        stack = [_Path(r, frozenset(), (), -1) for r in roots]
        while stack:
            p = stack.pop()
            key = (p.state, p.tests, p.ops)
            if key in seen:
                continue
            seen.add(key)
            out.append(p)
            for e in self.nfa.eps[p.state]:
                if e.dst in self.live:
                    stack.append(_Path(e.dst, p.tests | set(e.tests), p.ops + e.ops,
                                       e.block if e.ops or e.tests else p.block))
        return out

    def accepting(self, states: frozenset[int]) -> bool:
        return any(p.state == self.nfa.final for p in self.closure(states) if not p.tests)

    def run(self) -> None:
        self._add(frozenset({self.nfa.start}), ())
        u = 0
        while u < len(self.sets):
            paths = self.closure(self.sets[u])
            self.table.append([self._step(u, paths, x) for x in self.letters])
            u += 1

    def _add(self, states: frozenset[int], word: tuple[str, ...]) -> int:
        if states not in self.index:
            if len(self.sets) >= MAX_MACHINE_STATES:
                raise _error(f"the pattern needs more than {MAX_MACHINE_STATES:,} machine "
                             f"states", self.pat.loc)
            self.index[states] = len(self.sets)
            self.sets.append(states)
            self.witness.append(word)
        return self.index[states]

    def _step(self, u: int, paths: list[_Path], x: str) -> list[tuple[int, Ops]]:
        """The (target, counter deltas) of letter x in state u, for every zero pattern."""
        moves = [(p, d) for p in paths for (y, d) in self.nfa.letters[p.state]
                 if y == x and d in self.live]
        mask = 0
        for p, _ in moves:
            for c, _zero in p.tests:
                mask |= 1 << c
        self.cells += 1 << self.k
        if self.cells > MAX_TABLE_CELLS:
            raise _error(f"the pattern's machine is too large: more than {MAX_TABLE_CELLS:,} "
                         f"(state, letter, zero test) cells", self.pat.loc)
        done: dict[int, tuple[int, Ops]] = {}  # by the zero tests that matter here
        for z in range(1 << self.k):
            if z & mask not in done:
                done[z & mask] = self._outcome(u, x, moves, z & mask)
        return [done[z & mask] for z in range(1 << self.k)]

    def _outcome(self, u: int, x: str, moves: list[tuple[_Path, int]],
                 z: int) -> tuple[int, Ops]:
        """Where letter x leads from state u when the counters' zero pattern is z."""
        ok = [(p, d) for p, d in moves
              if all(((z >> c) & 1) == (0 if zero else 1) for c, zero in p.tests)]
        if not ok:
            return FAIL, (0,) * self.k
        deltas = {self._deltas(p.ops) for p, _ in ok}
        if len(deltas) > 1:
            raise self._ambiguous(u, x, ok)
        targets = frozenset(d for _, d in ok)
        if self.accepting(targets):
            return ACCEPT, (0,) * self.k
        return self._add(targets, (*self.witness[u], x)), deltas.pop()

    def _deltas(self, ops: tuple[tuple[int, int], ...]) -> Ops:
        out = [0] * self.k
        for c, d in ops:
            out[c] += d
        return tuple(out)

    def _ambiguous(self, u: int, x: str, ok: list[tuple[_Path, int]]) -> PatternError:
        """The located refusal of a pattern no deterministic counter machine reads this way."""
        counting = next(p for p, _ in ok if p.ops)
        block = self.pat.blocks[counting.block]
        prefix = " ".join(self.witness[u]) or "nothing"
        what = ", ".join(f"{self.nfa.counters[c][0]} {'+=' if d > 0 else '-='} {abs(d)}"
                         for c, d in counting.ops)
        return _error(
            f"the pattern cannot be counted deterministically: after reading '{prefix}', the "
            f"step '{x}' may repeat the block '{clip(block.text)}' ({what}) or be read "
            f"another way; a counted block must end exactly when its expression matches, and "
            f"what follows it must not begin like it", block.loc)


def _minimise(table: list[list[list[tuple[int, Ops]]]]) -> tuple[list[int], int]:
    """Moore's partition refinement: the class of each state, and the number of classes."""
    cls = [0] * len(table)
    n = 1
    while True:
        sigs = [tuple(tuple((t if t < 0 else cls[t], o) for t, o in row) for row in st)
                for st in table]
        ids: dict[tuple, int] = {}
        new = [ids.setdefault((cls[u], s), len(ids)) for u, s in enumerate(sigs)]
        if len(ids) == n:
            # renumber in order of first appearance so that the start state stays 0
            order: dict[int, int] = {}
            return [order.setdefault(c, len(order)) for c in new], n
        cls, n = new, len(ids)


# ---------------------------------------------------------------------------- to the IR


@dataclass(frozen=True)
class Expansion:
    """A pattern's machine as IR pieces, plus its size."""

    states: tuple[ir.StateDecl, ...]
    counters: tuple[ir.CounterDecl, ...]
    transitions: tuple[ir.Transition, ...]
    start: str
    accept: str
    reject: str | None

    @property
    def size(self) -> dict[str, int]:
        return {"states": len(self.states), "counters": len(self.counters),
                "transitions": len(self.transitions)}


def _fresh(base: str, taken: set[str]) -> str:
    name, i = base, 1
    while name in taken:
        name, i = f"{base}_{i}", i + 1
    taken.add(name)
    return name


def _counter_names(nfa: _NFA, pat: Pattern, taken: set[str]) -> list[str]:
    """`n` for a variable used twice; `n_2`, `n_3`, ... (by occurrence) for one used more."""
    uses = pat.variables()
    out = []
    for v, bi in nfa.counters:
        j = uses[v].index(bi) + 1
        out.append(_fresh(v if len(uses[v]) == 2 else f"{v}_{j}", taken))
    return out


def _flat(kind: type, args: list[ir.Guard], loc: Location) -> ir.Guard:
    """A flat `and`/`or` chain, as the parser builds one (so printing and parsing round-trip)."""
    flat: list[ir.Guard] = []
    for a in args:
        flat.extend(a.args if isinstance(a, kind) else (a,))  # type: ignore[attr-defined]
    return flat[0] if len(flat) == 1 else kind(tuple(flat), loc)


def _or(args: list[ir.Guard], loc: Location) -> ir.Guard:
    return _flat(ir.GOr, args, loc)


def _and(args: list[ir.Guard], loc: Location) -> ir.Guard:
    return _flat(ir.GAnd, args, loc)


@dataclass(frozen=True)
class _Alphabet:
    """What a step reads: the letter of its label (the non-ignored propositions that hold)."""

    propositions: tuple[str, ...]
    exclusive: bool
    ignore: frozenset[str]
    loc: Location

    @property
    def read(self) -> list[str]:
        return [p for p in self.propositions if p not in self.ignore]

    def letter(self, x: str) -> ir.Guard:
        """The label's letter is exactly {x}."""
        if self.exclusive:
            return ir.GProp(x, self.loc)
        others = [ir.GProp(p, self.loc) for p in self.read if p != x]
        if not others:
            return ir.GProp(x, self.loc)
        return ir.GAnd((ir.GProp(x, self.loc), ir.GNot(_or(others, self.loc), self.loc)),
                       self.loc)

    def empty(self) -> ir.Guard:
        """The letter is empty: the step is skipped."""
        return ir.GNot(_or([ir.GProp(p, self.loc) for p in self.read], self.loc), self.loc)

    def has_other_letters(self, used: Sequence[str]) -> bool:
        """Whether some label's letter is neither empty nor one of `used`."""
        return len(self.read) > len(used) or (not self.exclusive and len(self.read) >= 2)


def _relevant(row: list[tuple[int, Ops]], k: int) -> list[int]:
    """The counters whose zero test changes the outcome of this (state, letter)."""
    return [c for c in range(k) if any(row[z] != row[z | (1 << c)] for z in range(1 << k)
                                       if not (z >> c) & 1)]


def _emit(table, cls: list[int], n: int, counters: list[str], letters: Sequence[str],
          alpha: _Alphabet, names: tuple[list[str], str, str], reward: ir.Term,
          loc: Location) -> list[ir.Transition]:
    """The transitions of the minimised table, one rule per (source, target, update)."""
    state_names, accept, reject = names
    k = len(counters)
    reps = [cls.index(c) for c in range(n)]
    out: list[ir.Transition] = []
    for c in range(n):
        u = reps[c]
        groups: dict[tuple[int, Ops], list[ir.Guard]] = {}
        falls = alpha.has_other_letters(letters)
        for x, row in zip(letters, table[u], strict=True):
            rel = _relevant(row, k)
            for bits in range(1 << len(rel)):
                z = sum(1 << rel[i] for i in range(len(rel)) if (bits >> i) & 1)
                target, ops = row[z]
                if target == FAIL:
                    falls = True
                    continue
                key = (target if target < 0 else cls[target], ops)
                tests = [ir.GZero(counters[rel[i]], not (bits >> i) & 1, loc)
                         for i in range(len(rel))]
                groups.setdefault(key, []).append(_and([alpha.letter(x), *tests], loc))
        src = state_names[c]
        for (target, ops), guards in groups.items():
            dst = accept if target == ACCEPT else state_names[target]
            updates = tuple(ir.Update(counters[i], d, loc) for i, d in enumerate(ops) if d)
            out.append(ir.Transition(src, dst, _or(guards, loc), updates,
                                     reward if target == ACCEPT else None, loc, loc, loc))
        if alpha.read:
            out.append(ir.Transition(src, src, alpha.empty(), (), None, loc, loc, loc))
        if falls:
            out.append(ir.Transition(src, reject, None, (), None, loc, loc, loc))
    return out


def expand(pat: Pattern, propositions: Sequence[str], *, exclusive: bool = False,
           ignore: Sequence[str] = (), reward: ir.Term | None = None,
           taken: Sequence[str] = (), loc: Location | None = None) -> Expansion:
    """The machine of a pattern over the declared propositions (raises `PatternError`).

    `taken` are names already used in the spec (propositions, features), which the generated
    states and counters avoid; `loc` locates the generated rules (the pattern statement).
    """
    loc = loc or pat.loc
    validate(pat, propositions, ignore)
    nfa = _build_nfa(pat)
    letters = [p for p in propositions if p in {a.name for a in pat.atoms()}]
    sub = _Subsets(nfa, pat, letters)
    sub.run()
    cls, n = _minimise(sub.table)
    used = set(propositions) | set(taken)
    counters = _counter_names(nfa, pat, used)
    state_names = [_fresh(f"u{i}", used) for i in range(n)]
    accept = _fresh("done", used)
    reject = _fresh("fail", used)
    alpha = _Alphabet(tuple(propositions), exclusive, frozenset(ignore), loc)
    rules = _emit(sub.table, cls, n, counters, letters, alpha, (state_names, accept, reject),
                  reward if reward is not None else ir.TNum(1.0, loc), loc)
    has_reject = any(t.target == reject for t in rules)
    states = ([ir.StateDecl(s, "normal", loc) for s in state_names]
              + [ir.StateDecl(accept, "accept", loc)]
              + ([ir.StateDecl(reject, "reject", loc)] if has_reject else []))
    return Expansion(tuple(states), tuple(ir.CounterDecl(c, 0, loc) for c in counters),
                     tuple(rules), state_names[0], accept, reject if has_reject else None)


# ---------------------------------------------------------------------------- inside a spec


def _conflicts(spec: ir.Spec) -> list[Diagnostic]:
    """A spec with a pattern gets its states, counters and rules from it: nothing else may
    declare them, and one pattern is the limit."""
    diags = [Diagnostic("error", "only one 'pattern' per spec", p.loc, code="pattern",
                        notes=(("first pattern here", spec.patterns[0].loc),))
             for p in spec.patterns[1:]]
    first = spec.patterns[0].loc
    clashes: list[tuple[str, Location]] = []
    clashes += [(f"'{s.kind if s.kind != 'normal' else 'states'}' declaration", s.loc)
                for s in spec.states[:1]]
    clashes += [("'counters' declaration", c.loc) for c in spec.counters[:1]]
    clashes += [("transition", t.loc) for t in spec.transitions[:1]]
    clashes += [("'start' declaration", s.loc) for s in spec.settings if s.key == "start"][:1]
    for what, where in clashes:
        diags.append(Diagnostic("error", f"a spec with a 'pattern' gets its states, counters "
                                f"and transitions from the pattern; remove this {what}",
                                where, code="pattern", notes=(("the pattern", first),)))
    return diags


def expand_spec(spec: ir.Spec, text: str | None = None) -> ir.Spec:
    """The spec with its `pattern` statement expanded into ordinary declarations and rules
    (an ordinary spec: `patterns` is empty, so printing it prints the machine).

    Raises `CraError` (located diagnostics, rendered with `text`) when the pattern is refused.
    """
    if not spec.patterns:
        return spec
    sources = {spec.file: text} if text is not None else {}
    diags = _conflicts(spec) + _check_ignored(spec)
    if diags:
        raise CraError(diags, sources)
    decl = spec.patterns[0]
    try:
        pat = parse_pattern(decl.body, decl.body_loc)
        exp = expand(pat, [p.name for p in spec.propositions], exclusive=spec.exclusive,
                     ignore=[p.name for p in decl.ignore], reward=decl.reward,
                     taken=[f.name for f in spec.features], loc=decl.loc)
    except PatternError as err:
        raise CraError(list(err.diagnostics), sources) from None
    return replace(spec, start=exp.start, states=exp.states, counters=exp.counters,
                   transitions=exp.transitions, patterns=(),
                   settings=(*spec.settings, ir.Setting("start", exp.start, decl.loc)))


def _check_ignored(spec: ir.Spec) -> list[Diagnostic]:
    """Ignored names must be declared propositions."""
    known = {p.name for p in spec.propositions}
    return [Diagnostic("error", f"unknown proposition '{p.name}' in 'ignore'"
                       f"{did_you_mean(p.name, sorted(known))}", p.loc,
                       code="unknown-proposition")
            for d in spec.patterns for p in d.ignore if p.name not in known]


# ---------------------------------------------------------------------------- a whole spec

PATTERN_FILE = "<pattern>"
"""The file name of diagnostics about a pattern given on the command line."""


def pattern_spec(text: str, *, propositions: Sequence[str] | None = None,
                 exclusive: bool = False, ignore: Sequence[str] = (), name: str = "pattern",
                 horizon: int | None = None, reward: float = 1.0) -> tuple[ir.Spec, Expansion]:
    """A whole spec for a pattern (`cra from-pattern`); `propositions` default to the pattern's
    own, in order of first use, then the ignored ones.  Raises `CraError` located in the
    pattern text (file `<pattern>`)."""
    loc = Location(PATTERN_FILE, 1, 1)
    try:
        pat = parse_pattern(text, loc)
        if propositions is None:
            propositions = list(dict.fromkeys([a.name for a in pat.atoms()] + list(ignore)))
        exp = expand(pat, propositions, exclusive=exclusive, ignore=ignore,
                     reward=ir.TNum(float(reward), loc), loc=loc)
    except PatternError as err:
        raise CraError(list(err.diagnostics), {PATTERN_FILE: text}) from None
    spec = ir.Spec(file=PATTERN_FILE, name=name, horizon=horizon, start=exp.start,
                   exclusive=exclusive,
                   propositions=tuple(ir.PropositionDecl(p, loc) for p in propositions),
                   counters=exp.counters, features=(), states=exp.states,
                   transitions=exp.transitions, settings=(), loc=loc)
    return spec, exp


def header(text: str, pat_ignore: Sequence[str] = ()) -> str:
    """The comment at the top of a generated spec: the language and how it is read."""
    skipped = "no proposition" + (f" but {', '.join(pat_ignore)}" if pat_ignore else "")
    return (f"The language {text}, generated by `cra from-pattern` (docs/language.md, "
            f"\"Counting patterns\").\nExponent variables count from 1; the task completes on "
            f"the step that completes a word of the\nlanguage and fails as soon as no "
            f"continuation can; steps with {skipped} are skipped.")
