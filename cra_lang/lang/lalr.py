"""The LALR(1) driver of the `.cra` parser: Lark's parse table and contextual lexer as plain data,
run by one Python loop, without importing Lark.

Lark builds the tables (`python -m cra_lang.lang.parser --write-tables` stores them in
`cra_tables.FAST`, next to Lark's own serialisation); this module only reads them.  So a spec
that parses costs neither Lark's import (~0.1 s of every start-up) nor its per-token objects;
on any syntax error the parser runs Lark itself again, so the error and its diagnostic are
exactly Lark's.

The data (see `tables_from_lark`):

* `scanners`: per distinct contextual lexer, its master regexes (pattern, flags), its ignored
  and newline-carrying terminal types, and per retyped terminal the keyword regexes of Lark's
  `UnlessCallback` (a NAME that spells a keyword becomes that keyword);
* `state_scanner`: the scanner of each parser state;
* `actions`: per parser state, terminal or rule name -> `s >= 0` (shift, or goto, state `s`)
  or `~r < 0` (reduce by rule `r`);
* `rules`: per rule (origin, length of its expansion, callback name, kept children as
  (index, inlined) pairs, whether it is a `?rule`, its `str` as Lark prints it).
"""

from __future__ import annotations

import re
from typing import Any


class Token(str):
    """A terminal: its text, its type and its span, field for field like Lark's `Token`."""

    __slots__ = ("column", "end_column", "end_line", "end_pos", "line", "start_pos", "type",
                 "value")

    def __repr__(self) -> str:
        return f"Token({self.type!r}, {self.value!r})"


FAILED = object()
"""What `drive` returns at the first syntax error (the caller lets Lark report it)."""


class Tables:
    """The shipped tables, with every scanner compiled on first use (a small spec meets a few of
    the grammar's contextual lexers, not all of them)."""

    def __init__(self, data: dict[str, Any]):
        self.actions: list[dict[str, int]] = [{}] * (max(data["actions"]) + 1)
        for state, row in data["actions"].items():
            self.actions[state] = row
        self.rules: list[tuple] = [tuple(r) for r in data["rules"]]
        self.sizes = [r[1] for r in self.rules]
        self.origins = [r[0] for r in self.rules]
        self.start: int = data["start"]
        self.end: int = data["end"]
        self._scanner_data = data["scanners"]
        self._compiled: dict[int, tuple] = {}
        self.state_scanner: list[int] = [0] * len(self.actions)
        for state, index in data["state_scanner"].items():
            self.state_scanner[state] = index

    def scanner(self, index: int) -> tuple:
        """(master regexes' `match`es, skipped types, newline types, retyping `fullmatch`es)."""
        try:
            return self._compiled[index]
        except KeyError:
            pass
        patterns, ignore, newlines, unless = self._scanner_data[index]
        callbacks = {t: [re.compile(p, f).fullmatch for p, f in pats]
                     for t, pats in unless.items()}
        out = ([re.compile(p, f).match for p, f in patterns],
               frozenset(ignore) - set(callbacks), frozenset(newlines), callbacks,
               frozenset(ignore))
        self._compiled[index] = out
        return out


def tables_from_lark(parser: Any) -> dict[str, Any]:
    """The driver's tables, read off a Lark LALR parser with a contextual lexer (plain data:
    dicts, lists, strings, numbers, so they can be written out as a Python literal)."""
    from lark.lexer import UnlessCallback
    from lark.parsers.lalr_analysis import Reduce

    table = parser.parser.parser.parser.parse_table
    rules = sorted({arg for row in table.states.values() for action, arg in row.values()
                    if action is Reduce}, key=str)
    index = {rule: i for i, rule in enumerate(rules)}
    actions = {state: {sym: (~index[arg] if action is Reduce else arg)
                       for sym, (action, arg) in row.items()}
               for state, row in table.states.items()}
    scanners: list[list] = []
    seen: dict[str, int] = {}
    state_scanner = {}
    for state, lexer in parser.parser.lexer.lexers.items():
        mres = lexer.scanner._mres  # built on first use, with `callback`
        unless = {}
        for t, cb in lexer.callback.items():
            if not isinstance(cb, UnlessCallback):
                raise ValueError(f"terminal {t}: a lexer callback the driver cannot run")
            unless[t] = [[m.pattern, m.flags] for m in cb.scanner._mres]
        entry = [[[m.pattern, m.flags] for m in mres],
                 sorted(lexer.ignore_types), sorted(lexer.newline_types), unless]
        key = repr(entry)
        if key not in seen:
            seen[key] = len(scanners)
            scanners.append(entry)
        state_scanner[state] = seen[key]
    return {"actions": actions, "rules": [_rule_entry(r) for r in rules],
            "scanners": scanners, "state_scanner": state_scanner,
            "start": table.start_states["start"], "end": table.end_states["start"]}


def _rule_entry(rule: Any) -> list:
    """(origin, size, callback name, kept children, `?rule`, str): Lark's tree shaping of one
    rule (anonymous tokens filtered, `_rule`s inlined, `?rule`s expanded) as data."""
    keep = [[i, not sym.is_term and sym.name.startswith("_")]
            for i, sym in enumerate(rule.expansion)
            if rule.options.keep_all_tokens or not (sym.is_term and sym.filter_out)]
    name = rule.alias or rule.options.template_source or rule.origin.name
    return [rule.origin.name, len(rule.expansion), str(name), keep,
            bool(rule.options.expand1 and not rule.alias), str(rule)]


_new_str = str.__new__


def drive(tables: Tables, text: str, callbacks: list) -> Any:
    """Lex and parse `text`: the loop of Lark's contextual lexer (`next_token`) and LALR parser
    (`feed_token`) fused, one iteration per token.  Same tables, regexes, tokens and positions as
    Lark; `callbacks[r](children)` reduces by rule `r` (None: a `?rule` of one child, whose
    value is the child's); returns the value of `start`, or `FAILED` at the first error."""
    actions, sizes, origins = tables.actions, tables.sizes, tables.origins
    state_scanner, scanner, end_state = tables.state_scanner, tables.scanner, tables.end
    state = tables.start
    state_stack, value_stack = [state], []
    pos, line, line_start, n = 0, 1, 0, len(text)
    last = None
    count = text.count
    while True:
        if pos < n:
            matchers, skip, newlines, retype, ignore = scanner(state_scanner[state])
            for match in matchers:
                m = match(text, pos)
                if m:
                    break
            else:
                return FAILED
            type_, end = m.lastgroup, m.end()
            if type_ in skip:
                if type_ in newlines:
                    nl = count("\n", pos, end)
                    if nl:
                        line, line_start = line + nl, text.rindex("\n", pos, end) + 1
                pos = end
                continue
            value = m.group()
            tok = _new_str(Token, value)
            tok.type, tok.value, tok.start_pos, tok.line = type_, value, pos, line
            tok.column = pos - line_start + 1
            if type_ in newlines:
                nl = count("\n", pos, end)
                if nl:
                    line, line_start = line + nl, text.rindex("\n", pos, end) + 1
            tok.end_line, tok.end_column, tok.end_pos = line, end - line_start + 1, end
            pos = end
            if type_ in retype:
                for full in retype[type_]:
                    k = full(value)
                    if k:
                        tok.type = k.lastgroup
                        break
                if type_ in ignore:  # the type as matched, as in Lark
                    continue
                type_ = tok.type
            last = tok
        else:
            type_ = "$END"
            tok = _end_token(last)
        while True:
            code = actions[state].get(type_)
            if code is None:
                return FAILED
            if code >= 0:  # shift
                if type_ == "$END":
                    return FAILED
                state = code
                state_stack.append(state)
                value_stack.append(tok)
                break
            rule = ~code
            size = sizes[rule]
            callback = callbacks[rule]
            if callback is None:  # `?a: b`: the value and its span stay as they are
                del state_stack[-1]
            elif size:
                children = value_stack[-size:]
                del state_stack[-size:]
                del value_stack[-size:]
                value_stack.append(callback(children))
            else:
                value_stack.append(callback([]))
            state = actions[state_stack[-1]][origins[rule]]
            state_stack.append(state)
            if type_ == "$END" and state == end_state:
                return value_stack[-1]


def _end_token(last: Token | None) -> Token:
    """`$END`, placed where the last token is (as Lark's `Token.new_borrow_pos`)."""
    tok = _new_str(Token, "")
    tok.type, tok.value = "$END", ""
    if last is None:
        tok.start_pos, tok.line, tok.column = 0, 1, 1
        tok.end_line = tok.end_column = tok.end_pos = None
    else:
        tok.start_pos, tok.line, tok.column = last.start_pos, last.line, last.column
        tok.end_line, tok.end_column, tok.end_pos = last.end_line, last.end_column, last.end_pos
    return tok
