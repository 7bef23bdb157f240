"""What the editor server knows about a spec, without any protocol: diagnostics, the declared
names, hover text, definitions and completions, and `analyse` / `format_document`, the two
jobs the server runs in its worker processes.

Positions here are 1-based lines and columns in code points, as in `Location`; the server
converts them to the protocol's units.  Everything comes from the language core: the parser,
`check` (so diagnostics are exactly those of `cra check`), the printer (the rules shown on a
state's hover) and the grammar itself (the keywords).
"""

from __future__ import annotations

import functools
import itertools
import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal, NamedTuple

from cra_lang.lang import ir
from cra_lang.lang.check import check
from cra_lang.lang.compose import compose, is_composition, product_warnings
from cra_lang.lang.diagnostics import CraError, Diagnostic, Location
from cra_lang.lang.fmt import format_text
from cra_lang.lang.ltlf import OPERATORS
from cra_lang.lang.parser import lark_parser, parse
from cra_lang.lang.printer import format_number, transition_body, transition_head
from cra_lang.lang.terms import FUNCTIONS

Kind = Literal["proposition", "counter", "feature", "state", "keyword", "function"]

WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
TOKEN = re.compile(r"->|\+=|-=|==|!=|[A-Za-z_][A-Za-z0-9_]*|[0-9][0-9.eE+-]*|\S")
MAX_RULES_SHOWN = 40
"""Rules of a state its hover shows; "# ... and N more" says how many it leaves out."""
MAX_LINE = 160
"""Longest line a hover shows: rules and declarations past it are cut around the name."""
MAX_COMPLETIONS = 200
"""Completion items per answer (a 20,000-state spec would send 20,000 after `->`)."""


@functools.cache
def keywords() -> tuple[str, ...]:
    """The grammar's keywords (its word-shaped literal terminals), sorted."""
    return tuple(sorted(t.pattern.value for t in lark_parser().terminals
                        if t.pattern.type == "str" and WORD.fullmatch(t.pattern.value)))


def diagnostics(text: str, file: str) -> tuple[ir.Spec | None, list[Diagnostic]]:
    """The spec (None on a syntax error) and the diagnostics `cra check` reports for it."""
    try:
        spec = parse(text, file)
    except CraError as err:
        return None, list(err.diagnostics)
    if is_composition(spec):
        return spec, _composition_diagnostics(spec, text, file)
    return spec, check(spec)


def _composition_diagnostics(spec: ir.Spec, text: str, file: str) -> list[Diagnostic]:
    """What `cra check` reports for a composition (its product), each diagnostic located in
    this document: one in an imported file is shown at the import that brought it in."""
    try:
        composed = compose(spec, text)
    except CraError as err:
        diags = list(err.diagnostics)
    else:
        found = check(composed.spec)
        diags = ([d for d in found if d.severity == "error"] + product_warnings(found)
                 + composed.warnings)
    out = []
    for d in diags:
        if d.location.file != file:
            here = next((loc for _, loc in d.notes if loc is not None and loc.file == file),
                        None)
            if here is None:
                continue
            d = Diagnostic(d.severity, f"{d.location}: {d.message}", here, d.notes, d.code)
        out.append(d)
    return out


@dataclass(frozen=True)
class Diagnosed:
    """The first part of a check, as the server's worker sends it: the diagnostics of
    `cra check`, whether the text parsed (an `Index` follows if it did) and, if it did not,
    the names of its declaration lines."""

    diagnostics: list[Diagnostic]
    parsed: bool
    scanned: dict[str, Symbol]


def analyse(text: str, file: str) -> Iterator[Diagnosed | Index]:
    """Check a document, then index what parsed: all the work the server does off its loop.
    The diagnostics come first, so that they are published while the index (a quarter of
    the time on a big spec, with sending it) is still being built."""
    spec, diags = diagnostics(text, file)
    yield Diagnosed(diags, spec is not None, {} if spec is not None else scan_symbols(text))
    if spec is not None:
        yield index(spec)


def format_document(text: str, file: str) -> tuple[str | None, Diagnostic | None]:
    """`cra fmt`'s output for a document, or (None, the first reason it cannot be formatted)."""
    try:
        return format_text(text, file), None
    except CraError as err:
        return None, err.diagnostics[0]


# ---------------------------------------------------------------------------- names


class Symbol(NamedTuple):
    """A declared name: what it is, where it is declared and a one-line description.

    A tuple of plain values rather than a dataclass holding a `Location`: the worker sends one
    per declared name, and the server's loop is held while they are unpickled (20,000 of them:
    0.06 s as tuples, 0.23 s as dataclasses)."""

    name: str
    kind: Kind
    line: int
    column: int
    end_line: int | None
    end_column: int | None
    detail: str

    @classmethod
    def at(cls, name: str, kind: Kind, loc: Location, detail: str) -> Symbol:
        return cls(name, kind, loc.line, loc.column, loc.end_line, loc.end_column, detail)

    @property
    def loc(self) -> Location:
        """Where the name is declared (in the document; no file name)."""
        return Location("", self.line, self.column, self.end_line, self.end_column)


def _state_detail(spec: ir.Spec, s: ir.StateDecl) -> str:
    kind = {"normal": "state", "accept": "accepting state", "reject": "rejecting state"}[s.kind]
    return f"start {kind}" if s.name == spec.start else kind


def symbols(spec: ir.Spec) -> dict[str, Symbol]:
    """Every declared name (the first declaration of a name wins, as in `check`)."""
    out: dict[str, Symbol] = {}
    excl = " (exclusive)" if spec.exclusive else ""
    for p in spec.propositions:
        out.setdefault(p.name, Symbol.at(p.name, "proposition", p.loc, f"proposition{excl}"))
    for c in spec.counters:
        out.setdefault(c.name, Symbol.at(c.name, "counter", c.loc,
                                         f"counter, starts at {c.initial}"))
    for f in spec.features:
        shape = "" if f.dim is None else f"[{f.dim}]"
        out.setdefault(f.name, Symbol.at(
            f.name, "feature", f.loc,
            f"feature{shape} in [{format_number(f.low)}, {format_number(f.high)}]"))
    for s in spec.states:
        out.setdefault(s.name, Symbol.at(s.name, "state", s.loc, _state_detail(spec, s)))
    return out


_DECLARES: dict[str, Kind] = {"propositions": "proposition", "counters": "counter",
                              "features": "feature", "states": "state", "accept": "state",
                              "reject": "state"}


def scan_symbols(text: str) -> dict[str, Symbol]:
    """The names declared on declaration lines, found without parsing: what completion offers
    for a document that has never parsed (a name right after the keyword or a comma)."""
    out: dict[str, Symbol] = {}
    for i, line in enumerate(text.split("\n"), start=1):
        toks = list(TOKEN.finditer(line.split("#", 1)[0]))
        kind = _DECLARES.get(toks[0].group()) if toks else None
        if kind is None:
            continue
        for prev, tok in itertools.pairwise(toks):
            name = tok.group()
            if prev.group() in (toks[0].group(), ",") and WORD.fullmatch(name) \
                    and name not in keywords():
                loc = Location("", i, tok.start() + 1, i, tok.end() + 1)
                out.setdefault(name, Symbol.at(name, kind, loc, kind))
    return out


def word_at(text: str, line: int, column: int) -> tuple[str, Location] | None:
    """The name under (or just before) a position, outside comments, and its span."""
    return word_on_line(_line(text, line) if line >= 1 else "", line, column)


def word_on_line(src: str, line: int, column: int) -> tuple[str, Location] | None:
    """`word_at` given the text of the line (for callers that have the lines already)."""
    hash_at = src.find("#")
    for m in WORD.finditer(src):
        if m.start() <= column - 1 <= m.end() and (hash_at < 0 or m.start() < hash_at):
            return m.group(), Location("", line, m.start() + 1, line, m.end() + 1)
    return None


def still_declared(text: str, sym: Symbol) -> bool:
    """Whether the declaration of `sym` (from an older parse) is still where it was."""
    found = word_at(text, sym.loc.line, sym.loc.column)
    return found is not None and found[0] == sym.name and found[1].column == sym.loc.column


# ---------------------------------------------------------------------------- hover


@dataclass(frozen=True)
class Index:
    """What hover, definition and completion need of a spec that parsed: its names, each
    counter's uses and each state's rules as a hover prints them.  It is built where the spec
    was checked (the server's worker process) and is a small fraction of the spec's size
    (20,000 states: 2.2 MB pickled, 0.04 s to unpickle, against 10 MB and 2.3 s for the spec),
    so the server never holds a spec, only this."""

    symbols: dict[str, Symbol]
    uses: dict[str, str]
    """counter -> "updated by U rule(s), tested by T"."""
    rules: dict[str, tuple[int, tuple[str, ...]]]
    """state -> (how many rules it has, the first MAX_RULES_SHOWN printed as `cra fmt` does)."""


def index(spec: ir.Spec) -> Index:
    """The hover facts of every name, in one pass over the rules (a 20,000-state spec has
    40,000 rules: one pass per state would be quadratic)."""
    updated: dict[str, int] = {}
    tested: dict[str, int] = {}
    by_state: dict[str, list[ir.Transition]] = {}
    for t in spec.transitions:
        by_state.setdefault(t.source, []).append(t)
        for c in {u.counter for u in t.updates}:
            updated[c] = updated.get(c, 0) + 1
        zero = {n.counter for n in ir.walk(t.guard) if isinstance(n, ir.GZero)} \
            if t.guard is not None else set()
        for c in zero:
            tested[c] = tested.get(c, 0) + 1
    uses = {c.name: f"updated by {updated.get(c.name, 0)} rule(s), tested by "
                    f"{tested.get(c.name, 0)}" for c in spec.counters}
    return Index(symbols(spec), uses, {s: (len(rules), _rules(rules))
                                       for s, rules in by_state.items()})


def _rules(rules: list[ir.Transition]) -> tuple[str, ...]:
    width = max((len(transition_head(t)) for t in rules), default=0)
    shown = [_clip(f"{transition_head(t).ljust(width)} {transition_body(t, grouped=True)}")
             for t in rules[:MAX_RULES_SHOWN]]
    if len(rules) > MAX_RULES_SHOWN:
        shown.append(f"# ... and {len(rules) - MAX_RULES_SHOWN} more")
    return tuple(shown)


def _clip(line: str, column: int = 1) -> str:
    """A line of at most MAX_LINE characters: a longer one is cut to a window around `column`
    (1-based) with "..." on the cut sides (a 20,000-name `states` line is 150 KB)."""
    if len(line) <= MAX_LINE:
        return line
    lo = max(0, min(column - 1 - MAX_LINE // 2, len(line) - MAX_LINE))
    hi = lo + MAX_LINE
    return ("..." if lo else "") + line[lo:hi] + ("..." if hi < len(line) else "")


def _line(text: str, line: int) -> str:
    """Line `line` (1-based) of `text`, found without splitting a 1.5 MB text into a list."""
    start = 0
    for _ in range(line - 1):
        start = text.find("\n", start) + 1
        if start == 0:
            return ""
    end = text.find("\n", start)
    return text[start:] if end < 0 else text[start:end]


def hover(idx: Index, text: str, name: str) -> str | None:
    """Markdown for a declared name: its declaration (and, for a state, its rules), at most
    MAX_RULES_SHOWN rules of MAX_LINE characters each."""
    sym = idx.symbols.get(name)
    if sym is None:
        if name in keywords():
            return f"`{name}`: keyword of the `.cra` language (docs/language.md)"
        if name in FUNCTIONS:
            return f"`{name}(...)`: reward-term function"
        return None
    out = [f"**{sym.kind}** `{name}`: {sym.detail}", "",
           f"declared on line {sym.loc.line}:", "```cra",
           _clip(_line(text, sym.loc.line), sym.loc.column).strip(), "```"]
    if sym.kind == "counter":
        out.insert(1, idx.uses.get(name, "updated by 0 rule(s), tested by 0"))
    if sym.kind == "state":
        count, rules = idx.rules.get(name, (0, ()))
        out += ["", f"rules ({count}):"]
        out += ["```cra", *rules, "```"] if rules else ["none (a terminal state absorbs)"]
    return "\n".join(out)


# ---------------------------------------------------------------------------- completion


@dataclass(frozen=True)
class Completion:
    label: str
    kind: Kind
    detail: str


_STATEMENT = ("machine", "horizon", "propositions", "counters", "features", "states", "start",
              "accept", "reject")
_DECLARING = {"machine", "horizon", "propositions", "counters", "features", "states", "accept",
              "reject"}
_GUARD_OPEN = {"on", "and", "or", "not", "("}
_IN_FORMULA = re.compile(r'\bltlf\s+(?:goal\s+|constraint\s+)?"[^"]*$')


def _of(syms: dict[str, Symbol], *kinds: Kind) -> list[Completion]:
    return [Completion(s.name, s.kind, s.detail) for s in syms.values() if s.kind in kinds]


def _kw(*words: str) -> list[Completion]:
    return [Completion(w, "keyword", "keyword") for w in words if w in keywords()]


def _in_guard(last: str, syms: dict[str, Symbol]) -> list[Completion]:
    if last in _GUARD_OPEN:
        return _of(syms, "proposition", "counter") + _kw("not", "true", "false")
    return _kw("and", "or", "do", "reward")


def completions(text: str, line: int, column: int,
                syms: dict[str, Symbol]) -> list[Completion]:
    """What may be typed at a position: names of the right kind and keywords, chosen from the
    statement so far on that line (anything, when the context says nothing)."""
    prefix = _line(text, line)[:column - 1] if line >= 1 else ""
    if "#" in prefix:
        return []
    if _IN_FORMULA.search(prefix):  # inside the quotes of an `ltlf` formula
        return _of(syms, "proposition") + [Completion(w, "keyword", "LTLf operator")
                                             for w in OPERATORS]
    toks = TOKEN.findall(prefix)
    if toks and WORD.fullmatch(toks[-1]) and not prefix[-1:].isspace():
        toks = toks[:-1]  # the word being typed
    if not toks:
        return _kw(*_STATEMENT) + _of(syms, "state") + [
            Completion(k, "keyword", "keyword") for k in keywords() if k not in _STATEMENT]
    last = toks[-1]
    if last == "ltlf":
        return _kw("goal", "constraint")
    context = next((t for t in reversed(toks) if t in keywords() or t == "->"), None)
    if last == "->" or context == "start":
        return _of(syms, "state")
    if context in _DECLARING:
        return _kw("exclusive") if context == "propositions" and last != "," else []
    if context in ("on", "and", "or", "not"):
        return _in_guard(last, syms)
    if context == "do":
        return _of(syms, "counter") if last in ("do", ",") else _kw("reward")
    if context == "reward":
        funcs = [Completion(f, "function", "reward-term function") for f in FUNCTIONS]
        return _of(syms, "feature") + funcs
    if context == "->" and last not in keywords():
        return _kw("on", "otherwise")
    if context == "otherwise":
        return _kw("do", "reward")
    return [*_of(syms, "proposition", "counter", "feature", "state"),
            *(Completion(k, "keyword", "keyword") for k in keywords())]


def bounded(items: list[Completion], text: str, line: int, column: int
            ) -> tuple[list[Completion], bool]:
    """At most MAX_COMPLETIONS of `items`, those starting with the word being typed at the
    position, and whether some were left out (a client then asks again as the word grows): a
    20,000-state spec would otherwise send 20,000 states after every `->`."""
    before = _line(text, line)[:max(column - 1, 0)] if line >= 1 else ""
    typed = m.group() if (m := re.search(r"[A-Za-z_][A-Za-z0-9_]*\Z", before)) else ""
    fits = [c for c in items if c.label.startswith(typed)]
    return fits[:MAX_COMPLETIONS], len(fits) > MAX_COMPLETIONS
