"""The LALR(1) driver of the `.cra` parser: Lark's parse table and lexer as plain data, run by
one Python loop, without importing Lark.

Lark builds the tables (`python -m cra_lang.lang.parser --write-tables` stores them in
`cra_tables.FAST`, next to Lark's own serialisation); this module only reads them.  So a spec
that parses costs neither Lark's import (~0.1 s of every start-up) nor its per-token objects;
on any syntax error the parser runs Lark itself again, so the error and its diagnostic are
exactly Lark's.

Lexing.  Lark's contextual lexer matches, in each parser state, a master regex of the terminals
that state accepts; compiling the grammar's 37 of them costs ~0.1 s per process.  This driver
matches the one regex of all terminals (Lark's root lexer) and keeps its token when the state
accepts the token's type: the same token the state's own lexer gives, since that lexer tries a
subset of the same terminals in the same order (first match wins), keywords are retyped the
same way, and only the ignored terminals match white space or `#`.  Otherwise (a number where
the state wants an INT, not a SIGNED_NUMBER; a keyword where it wants a NAME) the state's
terminals are tried one by one, in its lexer's order: exactly what its master regex does.

Two shortcuts keep it to one small regex match per token.  The root regex is cut by the first
character: an ASCII character selects the alternation of just the terminals that can start
with it (in the root order, so the first alternative that matches is still the root lexer's;
which terminals those are is read off their automata when the tables are built), any other
character the whole root regex.  And each of these regexes ends in the blanks that may follow
a token (`_blanks`), so a blank between two tokens on a line costs no WS token of its own.

The data (see `tables_from_lark`):

* `lexer`: the root lexer's master regexes (pattern, flags), its terminals in order with the
  ASCII characters each can start with (None: any), the blanks that may end a token's regex,
  its ignored and newline-carrying terminal types, and per retyped terminal the
  keywords of Lark's `UnlessCallback` (a NAME that spells a keyword becomes that keyword);
* `terminals`: each terminal's own regex (pattern, flags);
* `contexts`: per distinct contextual lexer, its terminals in order and its keyword retyping
  (terminal -> keywords, in order); `state_context`: the contextual lexer of each state;
* `actions`: per parser state, terminal or rule name -> `s >= 0` (shift, or goto, state `s`)
  or `~r < 0` (reduce by rule `r`);
* `rules`: per rule (origin, length of its expansion, callback name, kept children as
  (index, inlined) pairs, whether it is a `?rule`, its `str` as Lark prints it).
"""

from __future__ import annotations

import functools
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
    """The shipped tables; the root lexer is compiled on load, the regexes of single terminals
    on first use (a spec that parses with the root lexer's tokens needs none of them)."""

    def __init__(self, data: dict[str, Any]):
        self.actions: list[dict[str, int]] = [{}] * (max(data["actions"]) + 1)
        for state, row in data["actions"].items():
            self.actions[state] = row
        self.rules: list[tuple] = [tuple(r) for r in data["rules"]]
        self.sizes = [r[1] for r in self.rules]
        self.origins = [r[0] for r in self.rules]
        self.start: int = data["start"]
        self.end: int = data["end"]
        lexer = data["lexer"]
        self._patterns = lexer["patterns"]
        self._order: list[str] = lexer["order"]
        self._first: dict[str, str | None] = lexer["first"]
        self._blanks: str = lexer["blanks"]
        self._flags: int = lexer["flags"]
        # first character -> the `match` of its regex, compiled on first use (`matcher`)
        self.dispatch: dict[str, Any] = {}
        self._by_names: dict[tuple[str, ...], Any] = {}
        self.retype: dict[str, dict[str, str]] = lexer["keywords"]
        self.ignore = frozenset(lexer["ignore"])  # never retyped (`_unless`)
        self.newlines = frozenset(lexer["newlines"])
        self._terminals = data["terminals"]
        self._contexts = data["contexts"]
        self.state_context: list[int] = [0] * len(self.actions)
        for state, index in data["state_context"].items():
            self.state_context[state] = index
        self._compiled: dict[str, Any] = {}
        self.line_match, self.line_states = self._line_shortcut()

    def _line_shortcut(self) -> tuple[Any, frozenset[int]]:
        """The `match` of a rule line's tokens after its first (`-> NAME NAME [NAME]`, see
        `_line`) and the states where it is tried (those that shift `->`); (None, {})
        unless these tables lex such a line as the reasoning in `_line` assumes."""
        none: tuple[Any, frozenset[int]] = (None, frozenset())
        arrow = [t for t, (rx, _) in self._terminals.items() if rx == "\\->"]
        if (self._blanks != _LINE_BLANKS or self._terminals.get("NAME", [None])[0] != _LINE_NAME
                or len(arrow) != 1 or {"NAME", arrow[0]} & (self.newlines | self.ignore)
                or arrow[0] in self.retype or set(self.retype) - {"NAME"}):
            return none
        for c in _LINE_NAME_START:  # NAME is the first terminal tried at a name's first letter
            if next(t for t in self._order if self._first[t] is None or c in self._first[t]) \
                    != "NAME":
                return none
        before = tuple(t for t in self._order if self._first[t] is None or "-" in self._first[t])
        before = before[:before.index(arrow[0])] if arrow[0] in before else None
        if before is None or any(self._terminals[t][0] != _LINE_NOT_ARROW.get(t) for t in before):
            return none  # every terminal tried before `->` at a '-' cannot match "->"
        at_newline = [t for t in self._order if self._first[t] is None or "\n" in self._first[t]]
        if at_newline[:1] != ["WS"] or self._terminals["WS"][0] != WS or not (
                {"WS"} <= self.ignore & self.newlines):
            return none  # the new line after a rule line: one WS token, ignored (`_line`)
        self.arrow = arrow[0]
        states = frozenset(s for s, row in enumerate(self.actions) if row.get(arrow[0], -1) >= 0)
        n, b = "([A-Za-z_][A-Za-z0-9_]*+)", "[ \\t\\x0c\\r]*+"  # possessive: maximal munch
        return re.compile(
            f"(->){b}{n}{b}{n}{b}(?:{n}{b})?(\n[ \\t\\x0c\\r\\n]*+)?(?:{n}{b})?").match, states

    def matcher(self, char: str) -> Any:
        """`match(text, pos)` for a token that starts with `char`: the root lexer's regex cut
        down to the terminals that can start with it, followed by the blanks a token may be
        followed by (a match of the token's type as its `lastgroup`, or None); cached in
        `dispatch`."""
        if len(char) == 1 and char < "\x80":
            names = tuple(t for t in self._order
                          if self._first[t] is None or char in self._first[t])  # type: ignore[operator]
            match = self._by_names.get(names)
            if match is None:
                alternation = "|".join(f"(?P<{t}>{self._terminals[t][0]})" for t in names)
                match = self._by_names[names] = re.compile(
                    f"(?:{alternation}){self._blanks}" if names else "(?!)", self._flags).match
        else:  # the root lexer's own regexes, tried in turn (Lark splits long alternations)
            match = self._by_names.get(())
            if match is None:
                regexes = [re.compile(f"(?:{p}){self._blanks}", f).match
                           for p, f in self._patterns]
                match = self._by_names[()] = functools.partial(_first_match, regexes)
        self.dispatch[char] = match
        return match

    def _regex(self, name: str) -> Any:
        try:
            return self._compiled[name]
        except KeyError:
            pattern, flags = self._terminals[name]
            out = self._compiled[name] = re.compile(pattern, flags)
            return out

    def relex(self, state: int, text: str, pos: int) -> tuple[str, Any] | None:
        """(type, match) of the token at `pos` as the lexer of parser state `state` reads it:
        its terminals tried in its order, a NAME retyped to a keyword it accepts."""
        names, unless = self._contexts[self.state_context[state]]
        for name in names:
            m = self._regex(name).match(text, pos)
            if m:
                break
        else:
            return None
        for keyword in unless.get(name, ()):
            if self._regex(keyword).fullmatch(m.group()):
                return keyword, m
        return name, m


def tables_from_lark(parser: Any) -> dict[str, Any]:
    """The driver's tables, read off a Lark LALR parser with a contextual lexer (plain data:
    dicts, lists, strings, numbers, so they can be written out as a Python literal)."""
    from lark.parsers.lalr_analysis import Reduce

    table = parser.parser.parser.parser.parse_table
    rules = sorted({arg for row in table.states.values() for action, arg in row.values()
                    if action is Reduce}, key=str)
    index = {rule: i for i, rule in enumerate(rules)}
    actions = {state: {sym: (~index[arg] if action is Reduce else arg)
                       for sym, (action, arg) in row.items()}
               for state, row in table.states.items()}
    contextual = parser.parser.lexer
    root = contextual.root_lexer
    mres = root.scanner._mres  # built on first use, with `callback`
    flags = root.scanner.g_regex_flags
    lexer = {"patterns": [[m.pattern, m.flags] for m in mres],
             "order": [t.name for t in root.scanner.terminals],
             "first": {t.name: _first_chars(t.pattern.to_regexp())
                       for t in root.scanner.terminals},
             "blanks": _blanks(root), "flags": flags,
             "ignore": sorted(root.ignore_types), "newlines": sorted(root.newline_types),
             "keywords": {t: _keywords(cb) for t, cb in _unless(root).items()}}
    terminals = {t.name: [t.pattern.to_regexp(), flags] for t in root.terminals}
    contexts: list[list] = []
    seen: dict[str, int] = {}
    state_context = {}
    for state, sub in contextual.lexers.items():
        sub.scanner  # noqa: B018 (builds `scanner.terminals` and `callback`)
        entry = [[t.name for t in sub.scanner.terminals],
                 {t: [k.name for k in cb.scanner.terminals] for t, cb in _unless(sub).items()}]
        key = repr(entry)
        if key not in seen:
            seen[key] = len(contexts)
            contexts.append(entry)
        state_context[state] = seen[key]
    return {"actions": actions, "rules": [_rule_entry(r) for r in rules], "lexer": lexer,
            "terminals": terminals, "contexts": contexts, "state_context": state_context,
            "start": table.start_states["start"], "end": table.end_states["start"]}


_LINE_NAME = "[A-Za-z_][A-Za-z0-9_]*"
_LINE_NAME_START = "ABCDEFGHIJKLMNOPQRSTUVWXYZ_abcdefghijklmnopqrstuvwxyz"
_LINE_BLANKS = "[ \\t\\x0c\\r]*"
_LINE_NOT_ARROW = {"SIGNED_NUMBER": "[+-]?[0-9]+(\\.[0-9]+)?([eE][+-]?[0-9]+)?",
                   "SIGNED_INT": "[+-]?[0-9]+", "ADD_OP": "(?:\\+=|\\-=)"}
"""The terminals the '-' regex tries before `->` and their regexes, none of which matches a
text that starts with "->" (a digit or '=' must follow the '-'): `Tables._line_shortcut`
enables the line shortcut only for tables whose terminals are exactly these."""

WS = "(?:[ \t\x0c\r\n])+"
"""Lark's `common.WS`."""


def _blanks(root: Any) -> str:
    """The regex the driver's token regexes end with: blanks other than new lines, when the
    grammar ignores white space (`%ignore WS`) and no other terminal can start with a blank
    (decided on the regexes' automata), so that the blanks between two tokens on a line cost
    no WS token (and no loop iteration).  A new line is still a WS token of its own."""
    import interegular  # Lark's own dependency, used to build the tables

    ws = [t for t in root.terminals if t.name in root.ignore_types and t.pattern.to_regexp() == WS]
    if not ws:
        return ""
    blank_start = interegular.parse_pattern("[ \\t\\x0c\\r][\\s\\S]*").to_fsm()
    for t in root.terminals:
        if t is ws[0]:
            continue
        try:
            fsm = interegular.parse_pattern(_without_lookaheads(t.pattern.to_regexp())).to_fsm()
            if not (blank_start & fsm).empty():
                return ""
        except Exception:  # a regex the automata do not cover: no shortcut
            return ""
    return "[ \\t\\x0c\\r]*"


def _first_chars(rx: str) -> str | None:
    """The ASCII characters a match of `rx` can start with, read off its automaton (with the
    lookaheads left out: more strings, so never a character too few); None when it may start
    with any character or the automaton is out of reach (the terminal is then tried at every
    character)."""
    import interegular

    try:
        fsm = interegular.parse_pattern(_without_lookaheads(rx)).to_fsm()
    except Exception:  # a regex the automata do not cover
        return None
    live = set(fsm.finals)  # the states from which a final one can be reached
    grew = True
    while grew:
        grew = False
        for state, row in fsm.map.items():
            if state not in live and any(nxt in live for nxt in row.values()):
                live.add(state)
                grew = True
    row = fsm.map.get(fsm.initial, {})
    if row.get(fsm.alphabet[interegular.fsm.anything_else]) in live:
        return None
    return "".join(c for c in map(chr, range(128)) if row.get(fsm.alphabet[c]) in live)


def _without_lookaheads(rx: str) -> str:
    """`rx` without its negative lookaheads `(?!...)`: a regex of more strings (a lookahead
    only excludes), so one that cannot start with a blank proves the same of `rx`."""
    out, i = [], 0
    while i < len(rx):
        if rx.startswith("(?!", i):
            depth, i = 1, i + 3
            while depth:
                if rx[i] == "\\":
                    i += 1
                elif rx[i] == "(":
                    depth += 1
                elif rx[i] == ")":
                    depth -= 1
                i += 1
            continue
        if rx[i] == "\\":
            out.append(rx[i:i + 2])
            i += 2
            continue
        out.append(rx[i])
        i += 1
    return "".join(out)


def _keywords(cb: Any) -> dict[str, str]:
    """An `UnlessCallback`'s keywords as text -> terminal (its regexes are literal strings, so
    a fullmatch is an equality); ValueError for any other kind."""
    out = {}
    for t in cb.scanner.terminals:
        if t.pattern.type != "str" or t.pattern.flags:
            raise ValueError(f"keyword {t.name}: not a literal string")
        out[t.pattern.value] = t.name
    return out


def _unless(lexer: Any) -> dict[str, Any]:
    """A Lark lexer's token callbacks: only keyword retyping (`UnlessCallback`) is supported."""
    from lark.lexer import UnlessCallback

    for t, cb in lexer.callback.items():
        if not isinstance(cb, UnlessCallback) or t in lexer.ignore_types:
            raise ValueError(f"terminal {t}: a lexer callback the driver cannot run")
    return dict(lexer.callback)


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
    (`feed_token`) fused, one iteration per token.  Same tables, tokens and positions as Lark;
    `callbacks[r](children)` reduces by rule `r` (None: a `?rule` of one child, whose value is
    the child's); returns the value of `start`, or `FAILED` at the first error."""
    actions, sizes, origins, end_state = tables.actions, tables.sizes, tables.origins, tables.end
    dispatch, retype, ignore = tables.dispatch, tables.retype, tables.ignore
    newlines, relex = tables.newlines, tables.relex
    line_match, line_states = tables.line_match, tables.line_states
    units: dict[tuple[int, int, str], tuple[int, int | None]] = {}
    state = tables.start
    state_stack, value_stack = [state], []
    pos, line, line_start, n = 0, 1, 0, len(text)
    last = pending = None
    count = text.count
    while True:
        if pos < n and state in line_states:
            lm = line_match(text, pos)
            if lm is not None:  # a rule line's first tokens at once (`_line`)
                state, pos, last, line, line_start, pending = _line(
                    tables, lm, state, state_stack, value_stack, line, line_start, last)
        if pos < n:
            if pending is not None:  # the next line's first name, matched by `_line`
                type_ = "NAME"
                end, after = pending
                pending = None
            else:
                c = text[pos]
                match = dispatch.get(c)
                m = (match or tables.matcher(c))(text, pos)
                if m is None:
                    return FAILED
                type_ = m.lastgroup
                if type_ in ignore:
                    end = m.end()
                    if type_ in newlines:
                        nl = count("\n", pos, end)
                        if nl:
                            line, line_start = line + nl, text.rindex("\n", pos, end) + 1
                    pos = end
                    continue
                end, after = m.end(type_), m.end()  # the token; the blanks after it
            value = text[pos:end]
            if type_ in retype:
                type_ = retype[type_].get(value, type_)
            code = actions[state].get(type_)
            if code is None:  # what this state's own lexer reads here (see the module doc)
                found = relex(state, text, pos)
                if found is None or found[0] in ignore:
                    return FAILED
                type_, m = found
                value = m.group()
                end = after = m.end()
                code = actions[state][type_]
            tok = _new_str(Token, value)
            tok.type, tok.value, tok.start_pos, tok.line = type_, value, pos, line
            tok.column = pos - line_start + 1
            if type_ in newlines:
                nl = count("\n", pos, end)
                if nl:
                    line, line_start = line + nl, text.rindex("\n", pos, end) + 1
            tok.end_line, tok.end_column, tok.end_pos = line, end - line_start + 1, end
            pos = after
            last = tok
        else:
            type_ = "$END"
            tok = _end_token(last)
            code = actions[state].get(type_)
            if code is None:
                return FAILED
        while code < 0:  # reduce by rule ~code, then look `type_` up in the new state
            rule = ~code
            callback = callbacks[rule]
            if callback is None:  # `?a: b`: the value and its span stay; only the state moves
                below = state_stack[-2]
                if type_ != "$END":  # a run of them at once (`_units`), memoised per parse
                    key = (below, rule, type_)
                    hit = units.get(key)
                    if hit is None:
                        hit = units[key] = _units(actions, callbacks, origins, below, rule, type_)
                    state, code = hit
                    state_stack[-1] = state
                    if code is None:
                        return FAILED
                    continue
                state = state_stack[-1] = actions[below][origins[rule]]
            else:
                size = sizes[rule]
                if size:
                    value_stack[-size:] = (callback(value_stack[-size:]),)
                    del state_stack[-size:]
                else:
                    value_stack.append(callback([]))
                state = actions[state_stack[-1]][origins[rule]]
                state_stack.append(state)
            if state == end_state and type_ == "$END":
                return value_stack[-1]
            code = actions[state].get(type_)
            if code is None:
                return FAILED
        if type_ == "$END":  # shift
            return FAILED
        state = code
        state_stack.append(state)
        value_stack.append(tok)


def _units(actions: list, callbacks: list, origins: list, below: int, rule: int,
           type_: str) -> tuple[int, int | None]:
    """(state, action on `type_`) after reducing by the `?a: b` rule `rule` and every such rule
    that follows it with `type_` next, above the state `below`: what `drive`'s loop computes
    one of them at a time (each moves only the top state; `below` stays under it)."""
    while True:
        state = actions[below][origins[rule]]
        code = actions[state].get(type_)
        if code is None or code >= 0 or callbacks[~code] is not None:
            return state, code
        rule = ~code


def _line(tables: Tables, lm: Any, state: int, state_stack: list, value_stack: list, line: int,
          line_start: int, last: Any) -> tuple[int, int, Any, int, int, Any]:
    """Shift the tokens of a rule line after its first name (`-> NAME NAME [NAME]`, matched by
    `tables.line_match` where `->` is next) as `drive`'s loop would, one regex match for all of
    them (the first name is read by the loop: before it, the previous line's rule is reduced
    with that name as the lookahead); returns the new state, the position after the last token
    shifted (and its blanks), that token, the line and its start there, and the span of the
    next token when it is a name (its end, and the end of its blanks), or None.  When every
    token matched is shifted, the new line after them is skipped too (the loop reads it as one
    WS token, the first terminal tried at a new line, `(?:[ \\t\\x0c\\r\\n])+`, and ignores
    it), and a name after that is matched for the loop, which takes it as the NAME its own
    regex would match there (the same maximal run and blanks) and goes on as usual: retyped,
    looked up, re-read by the state's lexer if need be.

    The tokens are the loop's: at a name's first letter the loop's regex tries NAME first,
    whose match is maximal (no later part of that regex can fail), as the possessive groups
    here are; at "->" every terminal tried before `->` needs a digit or '=' after the '-'
    (`Tables._line_shortcut` checks both on the tables); blanks after a token are the same
    `[ \\t\\x0c\\r]*`; a NAME is retyped by the same keywords.  The first token that the
    current state does not shift outright (no action: the state's own lexer may read it
    otherwise; or a reduction first) and everything after it is left to the loop, which lexes
    it again from its first character, as it would have."""
    actions, keywords, arrow = tables.actions, tables.retype["NAME"], tables.arrow
    regs, values, column = lm.regs, lm.groups(), 1 - line_start
    for group in (1, 2, 3, 4):
        value = values[group - 1]
        if value is None:  # the optional last name is absent
            break
        start, end = regs[group]
        type_ = arrow if group == 1 else keywords.get(value, "NAME")
        code = actions[state].get(type_)
        if code is None or code < 0:
            return state, start, last, line, line_start, None
        tok = _new_str(Token, value)
        tok.type, tok.value, tok.start_pos, tok.line = type_, value, start, line
        tok.column, tok.end_line = start + column, line
        tok.end_column, tok.end_pos = end + column, end
        state = code
        state_stack.append(state)
        value_stack.append(tok)
        last = tok
    start, end = regs[5]
    if start >= 0:  # the new line(s) after the rule
        text = lm.string
        line, line_start = line + text.count("\n", start, end), text.rindex("\n", 0, end) + 1
    start, end = regs[6]
    if start < 0:
        return state, regs[0][1], last, line, line_start, None
    return state, start, last, line, line_start, (end, regs[0][1])


def _first_match(matches: list, text: str, pos: int) -> Any:
    """The first of several regexes' matches at `pos` (None if none matches)."""
    for match in matches:
        m = match(text, pos)
        if m:
            return m
    return None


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
