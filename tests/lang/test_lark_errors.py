"""`lang/lark_errors`: one wording of Lark syntax errors for the `.cra` and RM grammars."""

from __future__ import annotations

import pytest
from lark import Lark
from lark.exceptions import UnexpectedInput

from cra_lang.lang.lark_errors import Embedding, describe_expected, syntax_diagnostic

GRAMMAR = r"""
start: "(" NAME ("," NAME)* ")" _NL?
NAME: /[a-z']+/
_NL: /\n/
%ignore " "
"""


@pytest.fixture(scope="module")
def parser() -> Lark:
    return Lark(GRAMMAR, parser="lalr")


def _diag(parser: Lark, text: str, **kwargs):
    with pytest.raises(UnexpectedInput) as info:
        parser.parse(text)
    return syntax_diagnostic(info.value, "f.txt", parser, {"NAME": "a name"}, **kwargs)


def test_unexpected_token_in_words(parser: Lark) -> None:
    d = _diag(parser, "(a b)")
    assert d.message == "syntax error: unexpected 'b'; expected ')' or ','"
    assert (d.location.line, d.location.column, d.location.end_column) == (1, 4, 5)
    assert d.code == "syntax"


def test_quotes_and_newlines_stay_readable(parser: Lark) -> None:
    assert "unexpected \"it's\"" in _diag(parser, "(a it's)").message
    assert "unexpected a new line" in _diag(parser, "(a\n").message


def test_end_and_characters(parser: Lark) -> None:
    d = _diag(parser, "(a,")
    assert d.message == "syntax error: unexpected end of file; expected a name"
    assert _diag(parser, "(a%)").message == "syntax error: unexpected character '%'"


def test_embedding_maps_positions_into_the_file(parser: Lark) -> None:
    inside = Embedding(line_offset=2, column_offset=6, end_word="end of formula")
    d = _diag(parser, "(a b)", code="rm-syntax", embedding=inside)
    assert (d.location.line, d.location.column) == (3, 10)
    assert d.code == "rm-syntax"
    assert "unexpected end of formula" in _diag(parser, "(a,", embedding=inside).message


def test_long_expected_lists_are_cut(parser: Lark) -> None:
    names = [f"T{i}" for i in range(12)]
    human = {n: f"'{n.lower()}'" for n in names}
    text = describe_expected(parser, names, human)
    assert text.endswith(", ...") and text.count(",") == 8
    assert describe_expected(parser, [], {}) == "nothing"
    assert describe_expected(parser, ["NAME", "RPAR"], {"NAME": "a name"}) == "')' or a name"
