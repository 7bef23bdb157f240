"""A TextMate tokenizer in Python, for the features editors/cra.tmLanguage.json uses: `match`
rules with `captures`, `begin`/`end` rules with their captures and inner `patterns`, and
`include` of repository entries.  It applies the rules as TextMate engines do: at each point
the rule whose match starts first wins, ties going to the earlier rule (an open region's `end`
before its inner patterns); text no rule matches keeps the enclosing scopes.  The grammar's
regexes keep to what Python's `re` and Oniguruma read alike, and `test_textmate` checks this
engine against vscode-textmate (VS Code's) where node and that package are installed.

A line's result is its characters' scope lists (the root scope left out), so two engines that
split tokens differently still compare equal."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

Scopes = tuple[str, ...]


@dataclass
class _Rule:
    name: str | None
    match: re.Pattern[str] | None = None
    captures: dict[int, str] = field(default_factory=dict)
    begin: re.Pattern[str] | None = None
    end: re.Pattern[str] | None = None
    begin_captures: dict[int, str] = field(default_factory=dict)
    end_captures: dict[int, str] = field(default_factory=dict)
    patterns: list[_Rule] = field(default_factory=list)


def _captures(raw: dict[str, Any] | None) -> dict[int, str]:
    return {int(k): v["name"] for k, v in (raw or {}).items() if "name" in v}


class Grammar:
    def __init__(self, data: dict[str, Any]):
        self.repo = data.get("repository", {})
        self.patterns = self._rules(data["patterns"])

    def _rules(self, entries: list[dict[str, Any]]) -> list[_Rule]:
        out: list[_Rule] = []
        for e in entries:
            if "include" in e:
                out += self._rules([self.repo[e["include"].removeprefix("#")]])
            elif "match" in e:
                out.append(_Rule(e.get("name"), re.compile(e["match"]),
                                 _captures(e.get("captures"))))
            elif "begin" in e:
                out.append(_Rule(e.get("name"), begin=re.compile(e["begin"]),
                                 end=re.compile(e["end"]),
                                 begin_captures=_captures(e.get("beginCaptures")
                                                          or e.get("captures")),
                                 end_captures=_captures(e.get("endCaptures")
                                                        or e.get("captures")),
                                 patterns=self._rules(e.get("patterns", []))))
            else:  # a repository entry that only groups patterns
                out += self._rules(e["patterns"])
        return out

    def tokenize(self, lines: list[str]) -> list[list[Scopes]]:
        """Every line's characters' scopes; regions carry over from line to line."""
        stack: list[_Rule] = []
        return [self._line(line, stack) for line in lines]

    def _line(self, line: str, stack: list[_Rule]) -> list[Scopes]:
        out: list[Scopes] = [() for _ in line]

        def outer() -> Scopes:
            return tuple(r.name for r in stack if r.name)

        def paint(m: re.Match[str], name: str | None, caps: dict[int, str],
                  base: Scopes) -> None:
            whole = (*base, name) if name else base
            for i in range(m.start(), m.end()):
                out[i] = whole
            for group, cap in sorted(caps.items()):
                for i in range(*m.span(group)) if m.start(group) >= 0 else ():
                    out[i] = (*whole, cap)

        pos = 0
        while True:  # each step consumes text or closes a region, so it ends
            inner = stack[-1].patterns if stack else self.patterns
            hits: list[tuple[int, int, re.Match[str], _Rule | None]] = []
            if stack and stack[-1].end is not None and (m := stack[-1].end.search(line, pos)):
                hits.append((m.start(), -1, m, None))
            for order, rule in enumerate(inner):
                rx = rule.match or rule.begin
                assert rx is not None
                if (m := rx.search(line, pos)) and m.end() > m.start():
                    hits.append((m.start(), order, m, rule))
            if not hits:
                break
            start, _order, m, rule = min(hits, key=lambda h: (h[0], h[1]))
            for i in range(pos, start):
                out[i] = outer()
            if rule is None:  # the open region ends
                region = stack.pop()
                paint(m, region.name, region.end_captures, outer())
            elif rule.begin is not None:
                paint(m, rule.name, rule.begin_captures, outer())
                stack.append(rule)
            else:
                paint(m, rule.name, rule.captures, outer())
            pos = m.end()
        for i in range(pos, len(line)):
            out[i] = outer()
        return out


def tokens(scopes: list[Scopes], line: str) -> list[tuple[str, Scopes]]:
    """A line's characters grouped into runs of equal scopes: (text, scopes)."""
    out: list[tuple[str, Scopes]] = []
    for ch, sc in zip(line, scopes, strict=True):
        if out and out[-1][1] == sc:
            out[-1] = (out[-1][0] + ch, sc)
        else:
            out.append((ch, sc))
    return out
