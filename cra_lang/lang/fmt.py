"""Canonical `.cra` formatting (`cra fmt`, the editor server's "format document").

The text comes from the one printer (`printer.format_spec`), so a formatted spec is exactly how
the tools print specs.  The IR keeps no comments, so they are collected here, separately, from
the Lark lexer (the same tokens the parser sees; `parse` itself is not changed) and attached to
the nearest statement by location:

- a comment with a token before it on its line *trails* the statement that token belongs to
  (the last statement spanning that line), and is printed at the end of that statement's line;
- a comment alone on its line *leads* the next statement, and is printed above it;
- comments before the first statement, up to the last blank line among them, are the file's
  header (kept on top); comments after the last statement are its footer (kept at the bottom).

Statements are matched to their printed lines without knowing the kinds of statement: the
printed text is parsed again and every located element of the IR (a transition, a declared
name, a setting) is paired with its counterpart, by field and position (settings by key).  A
grammar extension whose IR nodes carry locations and whose printer keeps their order is
therefore formatted, comments and all, without changes here.

Before anything is returned, the printed text is parsed and compared with the input's IR
(locations aside): a spec the printer cannot reproduce exactly (a duplicate `machine`
declaration, state kinds declared interleaved, which canonical order would renumber) is refused
with a located error instead of being changed.

Layout: header, `machine`/`horizon`, the alphabet, the states, the transitions, with one blank
line between these parts; transition heads are padded to one width; a blank line the author put
between two transitions (a paragraph) is kept, runs of blank lines become one; trailing comments
line up two spaces after the longest commented line of their paragraph.
"""

from __future__ import annotations

import bisect
import dataclasses
import re
from collections.abc import Iterator
from dataclasses import dataclass, field

from lark.exceptions import UnexpectedInput

from cra_lang.lang import ir
from cra_lang.lang.diagnostics import CraError, Diagnostic, Location
from cra_lang.lang.parser import BOM, lark_parser, parse
from cra_lang.lang.printer import Layout, format_spec

LAYOUT = Layout(sections=True, start_first=True, align="head", grouped=True, pad_source=True)
"""The printer layout of formatted specs (blank lines between parts, `start` after `states`)."""

COMMENT_GAP = 2
"""Spaces between the longest commented line of a paragraph and its trailing comments."""


@dataclass(frozen=True)
class Comment:
    """A `#` comment of the source: its text (trailing whitespace removed) and its position."""

    text: str
    line: int
    column: int
    trailing: bool  # some other token precedes it on its line


@dataclass
class Element:
    """One located element of the IR (a statement or a declared name) and what it carries."""

    path: str  # e.g. "transitions[3]" or "settings[start]"
    loc: Location
    paragraph: bool  # a paragraph break may be kept before it (transitions only)
    leading: list[Comment] = field(default_factory=list)
    trailing: list[Comment] = field(default_factory=list)

    @property
    def start(self) -> tuple[int, int]:
        return self.loc.line, self.loc.column

    @property
    def end_line(self) -> int:
        return self.loc.end_line or self.loc.line


# ---------------------------------------------------------------------------- elements


def elements(spec: ir.Spec) -> dict[str, Element]:
    """Every located element of a spec by its path, in field order.

    Any field of `Spec` holding a node with a `loc` (or a tuple of such nodes) contributes, so
    new kinds of statement are covered; settings are keyed by their key (the printer reorders
    them), the first of each key only (duplicates are refused before this is used).
    """
    out: dict[str, Element] = {}
    for f in dataclasses.fields(spec):
        value = getattr(spec, f.name)
        items = value if isinstance(value, tuple) else (value,)
        for i, item in enumerate(items):
            loc = getattr(item, "loc", None)
            if not isinstance(loc, Location) or not dataclasses.is_dataclass(item):
                continue
            key = f"{f.name}[{item.key}]" if isinstance(item, ir.Setting) else f"{f.name}[{i}]"
            out.setdefault(key, Element(key, loc, paragraph=f.name == "transitions"))
    return out


# ---------------------------------------------------------------------------- comments


def comments(text: str) -> list[Comment]:
    """The comments of `text`, in order, from the grammar's own lexer (so a `#` is a comment
    exactly where the parser ignores one)."""
    out: list[Comment] = []
    last_code_line = 0
    for tok in lark_parser().lex(text, dont_ignore=True):
        if tok.type == "COMMENT":
            out.append(Comment(tok.value.rstrip(), tok.line, tok.column,
                               trailing=last_code_line == tok.line))
        elif tok.type != "WS":
            last_code_line = tok.end_line or tok.line
    return out


class _ByPosition:
    """The elements sorted by where they start, for finding a comment's statement by bisection
    (a spec of 20,000 rules with a comment on each line stays linear-time)."""

    def __init__(self, elems: list[Element]):
        self.elems = sorted(elems, key=lambda e: e.start)
        self.starts = [e.start for e in self.elems]
        self.span = max((e.end_line - e.loc.line for e in self.elems), default=0)

    def next_after(self, c: Comment) -> Element | None:
        i = bisect.bisect_right(self.starts, (c.line, c.column))
        return self.elems[i] if i < len(self.elems) else None

    def trailed_by(self, c: Comment) -> Element | None:
        """The last element that starts before the comment and spans its line, else the next
        one (a comment after a keyword whose names follow on the next lines)."""
        i = bisect.bisect_left(self.starts, (c.line, c.column)) - 1
        while i >= 0 and self.elems[i].loc.line >= c.line - self.span:
            if self.elems[i].end_line >= c.line:
                return self.elems[i]
            i -= 1
        return self.next_after(c)


def attach(cs: list[Comment], elems: list[Element]) -> list[Comment]:
    """Attach each comment to an element (filling `leading`/`trailing`); returns the footer."""
    index = _ByPosition(elems)
    footer: list[Comment] = []
    for c in cs:
        target = index.trailed_by(c) if c.trailing else index.next_after(c)
        if target is None:
            footer.append(c)
        elif c.trailing:
            target.trailing.append(c)
        else:
            target.leading.append(c)
    return footer


# ---------------------------------------------------------------------------- blank lines


class _Blanks:
    """Which source lines are blank, to keep the author's paragraph breaks."""

    def __init__(self, text: str):
        self.blank = [not line.strip() for line in text.split("\n")]

    def between(self, a: int, b: int) -> bool:
        """Whether some line strictly between lines `a` and `b` (1-based) is blank."""
        return any(self.blank[i - 1] for i in range(a + 1, b) if 0 < i <= len(self.blank))


def _block(e: Element, blanks: _Blanks) -> list[str]:
    """The leading comments of an element as lines, a blank line where the source had one."""
    out: list[str] = []
    prev = None
    for c in e.leading:
        if prev is not None and blanks.between(prev, c.line):
            out.append("")
        out.append(c.text)
        prev = c.line
    if prev is not None and blanks.between(prev, e.loc.line):
        out.append("")
    return out


def _split_header(block: list[str]) -> tuple[list[str], list[str]]:
    """(header, rest): the leading block of the first statement, cut at its last blank line."""
    if "" not in block:
        return [], block
    cut = len(block) - 1 - block[::-1].index("")
    return block[:cut], block[cut + 1:]


def _comment_lines(cs: list[Comment], blanks: _Blanks) -> list[str]:
    out: list[str] = []
    for i, c in enumerate(cs):
        if i and blanks.between(cs[i - 1].line, c.line):
            out.append("")
        out.append(c.text)
    return out


# ---------------------------------------------------------------------------- assembly


@dataclass
class _Row:
    """One output line: code with its trailing comments, or a plain (comment or blank) line."""

    text: str
    trailing: list[str] = field(default_factory=list)


def _paragraphs(rows: list[_Row]) -> Iterator[list[_Row]]:
    run: list[_Row] = []
    for r in rows:
        if r.text == "" and not r.trailing:
            yield run
            run = []
        else:
            run.append(r)
    yield run


def _render(rows: list[_Row]) -> str:
    """Rows as text: blank runs collapsed, trailing comments in one column per paragraph."""
    tidy: list[_Row] = []
    for r in rows:
        if r.text == "" and (not tidy or tidy[-1].text == ""):
            continue
        tidy.append(r)
    while tidy and tidy[-1].text == "":
        tidy.pop()
    for para in _paragraphs(tidy):
        width = max((len(r.text) for r in para if r.trailing), default=0) + COMMENT_GAP
        for r in para:
            if r.trailing:
                r.text = r.text.ljust(width) + "  ".join(r.trailing)
    return "".join(r.text + "\n" for r in tidy)


def _rows(printed: str, elems: dict[str, Element], again: dict[str, Element],
          blanks: _Blanks) -> list[_Row]:
    """The printed lines, each with the comments of the elements printed on it."""
    lines = printed.rstrip("\n").split("\n")
    leading: dict[int, list[str]] = {}
    trailing: dict[int, list[str]] = {}
    breaks: set[int] = set()
    first = min(elems.values(), key=lambda e: e.start)
    content = _Content(elems)
    header: list[str] = []
    for e in sorted(elems.values(), key=lambda e: e.start):
        row = again[e.path].loc.line - 1
        block = _block(e, blanks)
        if e is first:
            header, block = _split_header(block)
        leading.setdefault(row, []).extend(block)
        trailing.setdefault(row, []).extend(c.text for c in e.trailing)
        top = e.leading[0].line if e.leading else e.loc.line
        if e.paragraph and e is not first and blanks.between(content.before(top), top):
            breaks.add(row)
    rows = [_Row(h) for h in header] + ([_Row("")] if header else [])
    for i, text in enumerate(lines):
        if i in breaks:
            rows.append(_Row(""))
        rows.extend(_Row(t) for t in leading.get(i, []))
        rows.append(_Row(text, trailing.get(i, [])))
    return rows


class _Content:
    """The source lines that hold an element's end or a comment, to find what precedes a line."""

    def __init__(self, elems: dict[str, Element]):
        self.lines = sorted({x for e in elems.values()
                             for x in (e.end_line, *(c.line for c in e.leading + e.trailing))})

    def before(self, line: int) -> int:
        """The last such line before `line` (0 when none)."""
        i = bisect.bisect_left(self.lines, line)
        return self.lines[i - 1] if i else 0


# ---------------------------------------------------------------------------- the check


def _same(a: object, b: object) -> str | None:
    """The path of the first difference between two IR values, locations ignored (None when
    equal).  Iterative: guards nest 10,000 deep."""
    stack: list[tuple[object, object, str]] = [(a, b, "")]
    while stack:
        x, y, path = stack.pop()
        if isinstance(x, Location) and isinstance(y, Location):
            continue
        if type(x) is not type(y):
            return path
        if isinstance(x, tuple):
            if len(x) != len(y):  # type: ignore[arg-type]
                return path
            pairs = list(enumerate(zip(x, y, strict=True)))  # type: ignore[call-overload]
            stack.extend((u, v, f"{path}[{i}]") for i, (u, v) in reversed(pairs))
        elif dataclasses.is_dataclass(x):
            stack.extend((getattr(x, f.name), getattr(y, f.name), f"{path}.{f.name}")
                         for f in reversed(dataclasses.fields(x)))
        elif x != y:
            return path
    return None


def _refuse(spec: ir.Spec, text: str, message: str, loc: Location | None = None) -> CraError:
    return CraError([Diagnostic("error", f"cannot format: {message}", loc or spec.loc,
                                code="fmt")], {spec.file: text})


def _check_settings(spec: ir.Spec, text: str) -> None:
    seen: set[str] = set()
    for s in spec.settings:
        if s.key in seen:
            raise _refuse(spec, text, f"duplicate '{s.key}' declaration (the formatted spec "
                          "would keep only the first; remove one)", s.loc)
        seen.add(s.key)


def _reparse(spec: ir.Spec, text: str, printed: str) -> ir.Spec:
    """The printed text parsed again and compared with the input's IR."""
    try:
        again = parse(printed, spec.file, resolve=False, expand_patterns=False)
    except CraError as err:
        raise _refuse(spec, text, "the printed spec does not parse again "
                      f"({err.diagnostics[0].message})") from None
    plain = dataclasses.replace(spec, settings=tuple(sorted(spec.settings, key=_key)))
    plain_again = dataclasses.replace(again, settings=tuple(sorted(again.settings, key=_key)))
    path = _same(plain, plain_again)
    if path is not None:
        where = path.lstrip(".")
        why = ("printing the declarations in canonical order would renumber the states "
               f"({where}); declare the normal states first, then accept, then reject"
               if where.startswith("states") else
               f"the printed spec would read differently ({where}; a number out of range?)")
        element = elements(spec).get(re.sub(r"^([a-z_]+\[[^\]]*\]).*", r"\1", where))
        raise _refuse(spec, text, why, element.loc if element else None)
    return again


def _blank_patterns(text: str, spec: ir.Spec) -> str:
    """`text` with each pattern body replaced by spaces: the body has its own syntax (`|`,
    `*`, ...) that only the parser's contextual lexer reads, and it holds no comment."""
    lines = text.split("\n")
    for p in spec.patterns:
        i, col = p.body_loc.line - 1, p.body_loc.column - 1
        body = p.body.rstrip()
        lines[i] = lines[i][:col] + " " * len(body) + lines[i][col + len(body):]
    return "\n".join(lines)


def _key(s: ir.Setting) -> tuple[str, str]:
    return s.key, s.value


# ---------------------------------------------------------------------------- the entry point


def format_text(text: str, file: str = "<string>") -> str:
    """The canonical form of spec text; raises `CraError` (located) on a syntax error or when
    the spec cannot be printed without changing it.  `format_text(format_text(t)) ==
    format_text(t)`."""
    if text.startswith(BOM):
        text = text[len(BOM):]
    spec = parse(text, file, resolve=False, expand_patterns=False)
    try:
        cs = comments(_blank_patterns(text, spec))
    except UnexpectedInput:  # the parser's own lexer accepted it; kept as a located error
        raise _refuse(spec, text, "the comments of this spec could not be located") from None
    blanks = _Blanks(text)
    elems = elements(spec)
    if not elems:  # only comments (or nothing)
        return "".join(line + "\n" for line in _comment_lines(cs, blanks))
    _check_settings(spec, text)
    printed = format_spec(spec, layout=LAYOUT)
    again = elements(_reparse(spec, text, printed))
    footer = attach(cs, list(elems.values()))
    rows = _rows(printed, elems, again, blanks)
    if footer:
        if blanks.between(_Content(elems).before(footer[0].line), footer[0].line):
            rows.append(_Row(""))
        rows.extend(_Row(t) for t in _comment_lines(footer, blanks))
    return _render(rows)


def is_formatted(text: str, file: str = "<string>") -> bool:
    """Whether `text` is already in canonical form (raises like `format_text`)."""
    return format_text(text, file) == text
