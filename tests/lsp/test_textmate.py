"""editors/cra.tmLanguage.json: generated from the grammar, its keywords are exactly the Lark
grammar's, and its rules scope a spec line as intended, tokenized by `tmengine` (TextMate's
rules in Python), which is checked against vscode-textmate itself where that is installed."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from cra_lang.lang.parser import grammar_text
from cra_lang.lsp import textmate
from cra_lang.lsp.language import keywords
from tests.lsp.tmengine import Grammar, tokens

ROOT = Path(__file__).resolve().parents[2]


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


def _grammar() -> Grammar:
    return Grammar(json.loads(textmate.PATH.read_text()))


def _scopes(line: str) -> list[tuple[str, str]]:
    """(text, innermost scope) of each token of one line (whitespace left out), the scope cut
    to its first two parts (`keyword.operator`) unless `full`."""
    (chars,) = _grammar().tokenize([line])
    return [(text, sc[-1] if sc else "") for text, sc in tokens(chars, line) if text.strip()]


def _short(line: str) -> dict[str, str]:
    return {t: ".".join(sc.split(".")[:2]) for t, sc in _scopes(line)}


def test_a_rule_is_highlighted_as_intended():
    got = _short("u0 -> done on not B and n == 0 do n -= 1 reward -dist(a, b) # pay")
    assert got["u0"] == "variable.other" and got["->"] == "keyword.operator"
    assert got["on"] == "keyword.control" and got["not"] == "keyword.operator"
    assert got["=="] == "keyword.operator" and got["0"] == "constant.numeric"
    assert got["dist"] == "support.function" and got["# pay"] == "comment.line"
    assert _short("propositions A, B exclusive")["exclusive"] == "storage.modifier"
    assert _short("machine done_state")["done_state"] == "variable.other"  # \b: whole words


def test_continuing_param_and_import_lines():
    assert _scopes("continuing success >= 2") == [
        ("continuing", "storage.type.declaration.cra"), ("success", "storage.modifier.cra"),
        (">=", "keyword.operator.comparison.cra"), ("2", "constant.numeric.cra")]
    assert _scopes("param N = 3 in 1..10") == [
        ("param", "storage.type.declaration.cra"), ("N", "variable.other.cra"),
        ("=", "keyword.operator.assignment.cra"), ("3", "constant.numeric.cra"),
        ("in", "storage.modifier.cra"), ("1", "constant.numeric.cra"),
        ("..", "keyword.operator.range.cra"), ("10", "constant.numeric.cra")]
    assert _scopes('import "coffee.cra" as coffee')[1] == ('"coffee.cra"',
                                                           "string.quoted.double.cra")
    assert _short("machine both = coffee then mail")["then"] == "keyword.operator"


def test_a_pattern_body_is_scoped_as_a_pattern():
    line = "pattern (a b){3} c^n | d* e+ f? ignore g, h reward 2 * x # then"
    (chars,) = _grammar().tokenize([line])
    cut = line.index(" ignore")
    assert all(sc[0] == "meta.pattern.cra" for sc in chars[:cut])
    assert all("meta.pattern.cra" not in sc for sc in chars[cut + 1:])  # the body ends
    body = {text: sc for text, sc in tokens(chars[:cut], line[:cut]) if text.strip()}
    rest = {text: sc[-1] for text, sc in tokens(chars[cut:], line[cut:]) if text.strip()}
    assert body["{"][1:] == ("keyword.operator.quantifier.cra",
                             "punctuation.definition.quantifier.begin.cra")
    assert body["3"][-1] == "constant.numeric.cra"
    assert body["}"][-1] == "punctuation.definition.quantifier.end.cra"
    assert body["^"][-1] == "keyword.operator.exponent.cra"
    assert body["n"][-1] == "variable.parameter.count.cra"
    assert body["|"][-1] == "keyword.operator.alternation.cra"
    assert {body[q][-1] for q in "*+?"} == {"keyword.operator.quantifier.cra"}
    assert rest["ignore"] == "storage.modifier.cra"
    assert rest["reward"] == "keyword.control.transition.cra"
    assert rest["*"] == "keyword.operator.arithmetic.cra"  # a product, outside the body
    assert rest["# then"] == "comment.line.number-sign.cra"
    (after,) = _grammar().tokenize(["pattern a^n b"])
    assert all(sc[0] == "meta.pattern.cra" for sc in after)


def test_an_ltlf_formula_is_scoped_as_ltlf():
    line = 'machine m = ltlf goal "F (f & X !g) U (a <-> WX b)" reward 1 and rounds'
    (chars,) = _grammar().tokenize([line])
    inner = {text: sc for text, sc in tokens(chars, line) if text.strip()}
    assert inner["ltlf"] == ("meta.formula.ltlf.cra", "keyword.other.ltlf.cra")
    assert inner["goal"][-1] == "keyword.other.ltlf.cra"
    quotes = [sc[-1] for text, sc in tokens(chars, line) if text == '"']
    assert quotes == ["punctuation.definition.string.begin.cra",
                      "punctuation.definition.string.end.cra"]
    assert {inner[op][-1] for op in ("F", "X", "U", "WX")} == {
        "keyword.operator.temporal.ltlf.cra"}
    assert {inner[op][-1] for op in ("&", "!", "<->")} == {"keyword.operator.logical.ltlf.cra"}
    assert inner["f"] == ("meta.formula.ltlf.cra", "variable.other.cra")
    after = line.index(" reward")
    assert all("meta.formula.ltlf.cra" not in sc for sc in chars[after:])
    assert inner["and"] == ("keyword.operator.logical.cra",) and inner["reward"] == (
        "keyword.control.transition.cra",)


def _corpus() -> list[str]:
    """Every line of every shipped spec, and lines that once were mis-scoped."""
    lines = [line for path in sorted((ROOT / "specs").rglob("*.cra"))
             for line in path.read_text(encoding="utf-8").split("\n")]
    return [*lines, "continuing success >= 2", "param N = 3 in 1..10",
            "pattern (a b){3} c^n | d* ignore e reward 1 # x", 'import "c.cra" as c',
            "features agent[2] in [-1.5, 2e3]", 'ltlf constraint "G (f -> X !e)" reward 2',
            'ltlf "F a', 'machine m = ltlf goal "F a" and ltlf constraint "G !n"',
            "u0 -> u1 on a reward -dist(agent, t1) ^ 2"]


def _vscode_textmate() -> bool:
    node = shutil.which("node")
    return node is not None and subprocess.run(
        [node, "-e", "require.resolve('vscode-textmate'); require.resolve('vscode-oniguruma')"],
        capture_output=True, check=False).returncode == 0


@pytest.mark.skipif(not _vscode_textmate(), reason="needs node with vscode-textmate and "
                    "vscode-oniguruma (npm install them; NODE_PATH=.../node_modules)")
def test_the_python_engine_agrees_with_vscode_textmate():
    lines = _corpus()
    got = subprocess.run(
        ["node", str(Path(__file__).with_name("vscode_tokenize.js"))], check=True,
        input=json.dumps({"grammar": json.loads(textmate.PATH.read_text()), "lines": lines}),
        capture_output=True, text=True, timeout=120).stdout
    theirs = [[tuple(sc) for sc in line] for line in json.loads(got)]
    ours = _grammar().tokenize(lines)
    for line, a, b in zip(lines, ours, theirs, strict=True):
        assert a == b, line


def test_the_vscode_manifest_points_at_the_grammar():
    folder = textmate.PATH.parent
    manifest = json.loads((folder / "package.json").read_text())
    (entry,) = manifest["contributes"]["grammars"]
    assert entry["scopeName"] == json.loads(textmate.PATH.read_text())["scopeName"]
    assert (folder / entry["path"]).resolve() == textmate.PATH
    config = manifest["contributes"]["languages"][0]["configuration"]
    assert json.loads((folder / config).read_text())["comments"]["lineComment"] == "#"
