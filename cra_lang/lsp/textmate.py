"""The TextMate grammar of `.cra` (syntax highlighting in VS Code, Sublime Text, TextMate, Zed,
GitHub's linguist, ...), generated from the Lark grammar so that their keywords cannot drift:
`python -m cra_lang.lsp.textmate --write` rewrites `editors/cra.tmLanguage.json`, and a test
fails when the file is not what this module generates from the current grammar.

Keywords are grouped by role for colour themes; a keyword of the grammar that no group names
(one a later grammar adds) is still highlighted, as `keyword.other.cra`.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

from cra_lang.lang.terms import FUNCTIONS
from cra_lang.lsp.language import keywords

PATH = Path(__file__).resolve().parents[2] / "editors" / "cra.tmLanguage.json"

GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("storage.type.declaration.cra", ("machine", "horizon", "propositions", "counters",
                                      "features", "states", "start", "accept", "reject",
                                      "continuing", "param", "pattern", "import")),
    ("keyword.control.transition.cra", ("on", "otherwise", "do", "reward")),
    ("keyword.operator.logical.cra", ("and", "or", "not", "then")),
    ("constant.language.boolean.cra", ("true", "false")),
    ("storage.modifier.cra", ("exclusive", "in", "success", "as", "ignore")),
    ("keyword.other.ltlf.cra", ("ltlf", "goal", "constraint")),
)
"""(scope, keywords) for the keywords this grammar knows today."""


def _words(scope: str, words: list[str]) -> dict[str, str]:
    return {"name": scope, "match": r"\b(" + "|".join(sorted(words)) + r")\b"}


def keyword_patterns() -> list[dict[str, str]]:
    """One match rule per group, only for keywords the grammar has, plus the rest."""
    known = set(keywords())
    rules = [_words(scope, [w for w in words if w in known]) for scope, words in GROUPS
             if any(w in known for w in words)]
    grouped = {w for _scope, words in GROUPS for w in words}
    rest = sorted(known - grouped)
    return rules + ([_words("keyword.other.cra", rest)] if rest else [])


NAME = r"[A-Za-z_][A-Za-z0-9_]*"


def pattern_statement() -> dict:
    """`pattern BODY [ignore ...] [reward ...]`: the body is a regular expression over
    propositions (lang/pattern.py), so `{3}`, `*`, `+`, `?`, `|` and `^n` are scoped as its
    operators there, and only there (elsewhere `*` multiplies).  The body ends where the
    grammar's PATTERN_BODY does: at `ignore`, `reward`, a comment or the end of the line."""
    return {
        "name": "meta.pattern.cra",
        "begin": r"\b(pattern)\b",
        "beginCaptures": {"1": {"name": "storage.type.declaration.cra"}},
        "end": r"(?=#|\b(?:ignore|reward)\b)|$",
        "patterns": [
            {"name": "keyword.operator.quantifier.cra", "match": r"(\{)\s*([0-9]+)\s*(\})",
             "captures": {"1": {"name": "punctuation.definition.quantifier.begin.cra"},
                          "2": {"name": "constant.numeric.cra"},
                          "3": {"name": "punctuation.definition.quantifier.end.cra"}}},
            {"name": "keyword.operator.quantifier.cra", "match": r"[*+?]"},
            {"match": r"(\^)\s*(" + NAME + ")",
             "captures": {"1": {"name": "keyword.operator.exponent.cra"},
                          "2": {"name": "variable.parameter.count.cra"}}},
            {"name": "keyword.operator.alternation.cra", "match": r"\|"},
            {"name": "punctuation.section.group.cra", "match": r"[()]"},
            {"name": "variable.other.cra", "match": r"\b" + NAME + r"\b"},
        ],
    }


def ltlf_formula() -> dict:
    """`ltlf [goal|constraint] "FORMULA"`: the formula is LTLf (lang/ltlf.py) written inside a
    string, so its operators are scoped as such there (X WX F G U R temporal, ! & | -> <->
    logical), and the quotes as a string's."""
    return {
        "name": "meta.formula.ltlf.cra",
        "begin": r'\b(ltlf)\s+(?:(goal|constraint)\s+)?(")',
        "beginCaptures": {"1": {"name": "keyword.other.ltlf.cra"},
                          "2": {"name": "keyword.other.ltlf.cra"},
                          "3": {"name": "punctuation.definition.string.begin.cra"}},
        "end": r'(")|$',
        "endCaptures": {"1": {"name": "punctuation.definition.string.end.cra"}},
        "patterns": [
            {"name": "keyword.operator.temporal.ltlf.cra", "match": r"\b(?:WX|X|F|G|U|R)\b"},
            {"name": "keyword.operator.logical.ltlf.cra", "match": r"<->|->|[!&|]"},
            {"name": "constant.language.boolean.cra", "match": r"\b(?:true|false)\b"},
            {"name": "punctuation.section.parens.cra", "match": r"[()]"},
            {"name": "variable.other.cra", "match": r"\b" + NAME + r"\b"},
        ],
    }


def grammar() -> dict:
    """The TextMate grammar as JSON-ready data.  At each point of a line the rule whose match
    starts first wins, ties going to the earlier rule, so two-character operators (`>=`, `..`,
    `->`) come before the one-character ones they begin with."""
    return {
        "name": "CRA",
        "scopeName": "source.cra",
        "fileTypes": ["cra"],
        "comment": "Generated by `python -m cra_lang.lsp.textmate --write`; do not edit.",
        "patterns": [{"include": f"#{k}"} for k in
                     ("comment", "ltlf", "string", "pattern", "keywords", "functions",
                      "operators",
                      "numbers", "punctuation", "names")],
        "repository": {
            "comment": {"name": "comment.line.number-sign.cra", "match": "#.*$"},
            "string": {"name": "string.quoted.double.cra", "match": r'"[^"]*"'},
            "ltlf": ltlf_formula(),
            "pattern": pattern_statement(),
            "keywords": {"patterns": keyword_patterns()},
            "functions": {"name": "support.function.cra",
                          "match": r"\b(" + "|".join(sorted(FUNCTIONS)) + r")\b(?=\s*\()"},
            "operators": {"patterns": [
                {"name": "keyword.operator.arrow.cra", "match": "->"},
                {"name": "keyword.operator.comparison.cra", "match": ">=|==|!="},
                {"name": "keyword.operator.range.cra", "match": r"\.\."},
                {"name": "keyword.operator.assignment.cra", "match": r"\+=|-=|="},
                {"name": "keyword.operator.arithmetic.cra", "match": r"[-+*/^]"},
            ]},
            "numbers": {"name": "constant.numeric.cra",
                        "match": r"\b[0-9]+(\.[0-9]+)?([eE][+-]?[0-9]+)?\b"},
            "punctuation": {"patterns": [
                {"name": "punctuation.separator.comma.cra", "match": ","},
                {"name": "punctuation.section.brackets.cra", "match": r"[\[\]]"},
                {"name": "punctuation.section.parens.cra", "match": r"[()]"},
            ]},
            "names": {"name": "variable.other.cra", "match": r"\b" + NAME + r"\b"},
        },
    }


def text() -> str:
    return json.dumps(grammar(), indent=2) + "\n"


def highlighted_keywords(data: dict) -> set[str]:
    """The keywords a TextMate grammar (as loaded JSON) highlights as keywords."""
    out: set[str] = set()
    for rule in data["repository"]["keywords"]["patterns"]:
        m = re.fullmatch(r"\\b\((.*)\)\\b", rule["match"])
        if m:
            out.update(m.group(1).split("|"))
    return out


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    PATH.write_text(text(), encoding="utf-8")
