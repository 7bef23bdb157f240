"""Lark syntax errors -> one `Diagnostic`, worded for people: the one copy for every grammar.

Both front ends (`.cra` specs in `parser.py`, reward_machines RM files in `rm_front.py`) parse
with LALR Lark grammars and report a syntax error the same way: where it is, what was found, and,
in words, what was expected.  Each grammar passes its own table of terminal names in words
(`human`), its diagnostic code, and, for text parsed out of a token (an RM formula inside its
quotes), the offsets that map the inner positions back into the file.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from lark import Lark
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from cra_lang.lang.diagnostics import Diagnostic, Location

_MAX_LISTED = 8  # longer "expected" lists end in ", ..."


@dataclass(frozen=True)
class Embedding:
    """Where parsed text sits in its file: an RM formula parsed on its own, inside quotes.

    `line_offset` is added to every line; `column_offset` to columns on the text's first line.
    `end_word` names the end of the text ("end of formula") in place of "end of file".
    """

    line_offset: int = 0
    column_offset: int = 0
    end_word: str = "end of file"


IN_FILE = Embedding()


def describe_terminal(parser: Lark, name: str, human: Mapping[str, str]) -> str:
    """A terminal in words: `human[name]`, else its literal in quotes, else its name."""
    if name in human:
        return human[name]
    for term in parser.terminals:
        if term.name == name:
            if term.pattern.type == "str":
                return f"'{term.pattern.value}'"
            break
    return name.lower()


def describe_expected(parser: Lark, names: Iterable[str], human: Mapping[str, str]) -> str:
    """`'a', 'b' or a name`: the expected terminals in words, sorted, at most eight listed."""
    words = sorted({describe_terminal(parser, n, human) for n in names})
    if not words:
        return "nothing"
    if len(words) == 1:
        return words[0]
    if len(words) > _MAX_LISTED:
        return ", ".join(words[:_MAX_LISTED]) + ", ..."
    return ", ".join(words[:-1]) + " or " + words[-1]


def _found(token_type: str, value: str) -> str:
    """The unexpected token in words, quoted so that a quote inside it stays readable."""
    if token_type == "_NL":
        return "a new line"
    return f'"{value}"' if "'" in value else f"'{value}'"


def _position(value: int | None) -> int:
    """Lark reports unknown positions as None or -1; those become 1."""
    return value if value not in (None, -1) and value > 0 else 1


def syntax_diagnostic(err: UnexpectedInput, file: str, parser: Lark, human: Mapping[str, str],
                      code: str = "syntax", embedding: Embedding = IN_FILE) -> Diagnostic:
    """Turn a Lark exception into one human diagnostic located in `file`."""

    def loc(line: int | None, col: int | None, width: int = 1) -> Location:
        line, col = _position(line), _position(col)
        if line == 1:
            col += embedding.column_offset
        line += embedding.line_offset
        return Location(file, line, col, line, col + max(width, 1))

    if isinstance(err, UnexpectedToken):
        tok = err.token
        expected = describe_expected(parser, err.expected, human)
        if tok.type == "$END":
            found, where = embedding.end_word, loc(err.line, err.column)
        else:
            value = str(tok.value)
            found, where = _found(tok.type, value), loc(tok.line, tok.column, len(value))
        return Diagnostic("error", f"syntax error: unexpected {found}; expected {expected}",
                          where, code=code)
    if isinstance(err, UnexpectedCharacters):
        return Diagnostic("error", f"syntax error: unexpected character {err.char!r}",
                          loc(err.line, err.column), code=code)
    if isinstance(err, UnexpectedEOF):
        expected = describe_expected(parser, err.expected, human)
        return Diagnostic("error", f"syntax error: unexpected {embedding.end_word}; expected "
                          f"{expected}", loc(1, 1), code=code)
    return Diagnostic("error", f"syntax error: {err}",
                      loc(getattr(err, "line", 1), getattr(err, "column", 1)), code=code)
