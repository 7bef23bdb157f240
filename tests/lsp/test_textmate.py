"""editors/cra.tmLanguage.json: generated from the grammar, its keywords are exactly the Lark
grammar's, and its rules highlight a spec line as intended."""

from __future__ import annotations

import json
import re

from cra_lang.lang.parser import grammar_text
from cra_lang.lsp import textmate
from cra_lang.lsp.language import keywords


def _grammar_keywords() -> set[str]:
    """Word-shaped string literals of grammars/cra.lark, read from its text (comments cut)."""
    text = "\n".join(line.split("//", 1)[0] for line in grammar_text().splitlines())
    return set(re.findall(r'"([A-Za-z_][A-Za-z0-9_]*)"', text))


def test_the_file_is_generated_from_the_current_grammar():
    assert textmate.PATH.read_text(encoding="utf-8") == textmate.text(), (
        "editors/cra.tmLanguage.json is stale: run `python -m cra_lang.lsp.textmate --write`")


def test_keywords_match_the_lark_grammar():
    shipped = textmate.highlighted_keywords(json.loads(textmate.PATH.read_text()))
    assert shipped == _grammar_keywords() == set(keywords())


def _scopes(line: str) -> list[tuple[str, str]]:
    """A TextMate-style scan of one line: at each point the rule matching earliest wins, ties
    going to the first rule in order (the rules are plain enough for Python's `re`)."""
    repo = json.loads(textmate.PATH.read_text())["repository"]
    rules = []
    for inc in json.loads(textmate.PATH.read_text())["patterns"]:
        entry = repo[inc["include"][1:]]
        for r in entry.get("patterns", [entry]):
            rules.append((r["name"], re.compile(r["match"])))
    out, pos = [], 0
    while pos < len(line):
        hits = [(m.start(), i, m) for i, (_n, rx) in enumerate(rules)
                if (m := rx.search(line, pos)) and m.end() > m.start()]
        if not hits:
            break
        _start, i, m = min(hits, key=lambda h: (h[0], h[1]))
        out.append((m.group(), rules[i][0].split(".")[0] + "." + rules[i][0].split(".")[1]))
        pos = m.end()
    return out


def test_a_rule_is_highlighted_as_intended():
    got = dict(_scopes("u0 -> done on not B and n == 0 do n -= 1 reward -dist(a, b) # pay"))
    assert got["u0"] == "variable.other" and got["->"] == "keyword.operator"
    assert got["on"] == "keyword.control" and got["not"] == "keyword.operator"
    assert got["=="] == "keyword.operator" and got["0"] == "constant.numeric"
    assert got["dist"] == "support.function" and got["# pay"] == "comment.line"
    assert dict(_scopes("propositions A, B exclusive"))["exclusive"] == "storage.modifier"
    assert dict(_scopes("machine done_state"))["done_state"] == "variable.other"  # \b: whole


def test_the_vscode_manifest_points_at_the_grammar():
    folder = textmate.PATH.parent
    manifest = json.loads((folder / "package.json").read_text())
    (entry,) = manifest["contributes"]["grammars"]
    assert entry["scopeName"] == json.loads(textmate.PATH.read_text())["scopeName"]
    assert (folder / entry["path"]).resolve() == textmate.PATH
    config = manifest["contributes"]["languages"][0]["configuration"]
    assert json.loads((folder / config).read_text())["comments"]["lineComment"] == "#"
