"""`lang/printer`: the one printer of `.cra` text; precedence, layouts, comments, round trips."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from cra_lang.lang import ir
from cra_lang.lang.diagnostics import UNKNOWN
from cra_lang.lang.parser import parse
from cra_lang.lang.printer import (
    COMPACT,
    SECTIONS,
    Line,
    Verbatim,
    format_guard,
    format_number,
    format_spec,
    format_term,
)

ROOT = Path(__file__).resolve().parents[2]
SPECS = sorted((ROOT / "specs").rglob("*.cra"))


def _p(name: str) -> ir.GProp:
    return ir.GProp(name, UNKNOWN)


def _and(*args: ir.Guard) -> ir.GAnd:
    return ir.GAnd(args, UNKNOWN)


def _or(*args: ir.Guard) -> ir.GOr:
    return ir.GOr(args, UNKNOWN)


def _not(arg: ir.Guard) -> ir.GNot:
    return ir.GNot(arg, UNKNOWN)


def test_guards_by_precedence_and_grouped() -> None:
    g = _and(_or(_p("a"), _and(_p("b"), _not(_p("c")))), _not(_or(_p("d"), _p("e"))))
    assert format_guard(g) == "(a or b and not c) and not (d or e)"
    assert format_guard(g, grouped=True) == "(a or (b and not c)) and not (d or e)"
    # grouping never adds parentheses around a literal, a negation or a whole guard
    assert format_guard(_or(_p("a"), _not(_p("b"))), grouped=True) == "a or not b"
    assert format_guard(_and(_p("a"), _p("b")), grouped=True) == "a and b"
    assert format_guard(None) == "otherwise"


@pytest.mark.parametrize(("value", "text"), [
    (1.0, "1"), (-1, "-1"), (0.5, "0.5"), (1e15, "1000000000000000.0"),
    (2.0 ** 60, "1.152921504606847e+18"), (-0.1, "-0.1"), (123456789.0, "123456789"),
])
def test_numbers(value: float, text: str) -> None:
    assert format_number(value) == text
    assert float(text) == value


def test_verbatim_leaves_are_printed_as_given() -> None:
    assert format_guard(Verbatim("a or b")) == "a or b"
    assert format_guard(_and(Verbatim("a or b"), _p("c"))) == "(a or b) and c"  # type: ignore
    assert format_guard(_and(Verbatim("a"), _p("c"))) == "a and c"  # type: ignore[arg-type]
    assert format_term(Verbatim("-2.5")) == "-2.5"


def _strip_locations(spec: ir.Spec) -> ir.Spec:
    """The IR with every location replaced, so that two parses of different text compare."""
    def strip(node: object) -> object:
        if isinstance(node, tuple):
            return tuple(strip(x) for x in node)
        if hasattr(node, "__dataclass_fields__"):
            changes = {f: UNKNOWN if f.endswith("loc") else strip(getattr(node, f))
                       for f in node.__dataclass_fields__}  # type: ignore[attr-defined]
            return replace(node, **changes)  # type: ignore[type-var]
        return node

    return replace(strip(spec), file="", settings=())  # type: ignore[type-var]


@pytest.mark.parametrize("layout", [COMPACT, SECTIONS, replace(COMPACT, align="none")],
                         ids=["compact", "sections", "unaligned"])
@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_every_shipped_spec_round_trips(path: Path, layout) -> None:
    spec = parse(path.read_text(encoding="utf-8"), str(path))
    text = format_spec(spec, "a header\nof two lines", layout=layout)
    again = parse(text, "<printed>")
    assert _strip_locations(again) == _strip_locations(spec)
    assert format_spec(again, "a header\nof two lines", layout=layout) == text  # idempotent


def _tiny() -> ir.Spec:
    t = parse("machine m\nhorizon 5\npropositions a, b exclusive\ncounters n = 2\n"
              "states u\naccept ok\nreject bad\nstart u\n"
              "u -> ok on a and n != 0 do n -= 1 reward 1.5\nu -> u on b\nu -> bad otherwise\n")
    return t


def test_compact_layout() -> None:
    assert format_spec(_tiny(), "hello") == (
        "# hello\nmachine m\nhorizon 5\npropositions a, b exclusive\ncounters n = 2\n"
        "states u\naccept ok\nreject bad\nstart u\n\n"
        "u -> ok  on a and n != 0 do n -= 1 reward 1.5\nu -> u   on b\nu -> bad otherwise\n")


def test_sections_layout_with_comments() -> None:
    spec = _tiny()
    t = spec.transitions
    lines = [Line(t[0], "first"), Line(None, "a remark between rules"), Line(t[1]),
             Line(t[2], "last")]
    assert format_spec(spec, "hello", layout=SECTIONS, lines=lines, remarks=["left out"]) == (
        "# hello\n\nmachine m\nhorizon 5\n\npropositions a, b exclusive\ncounters n = 2\n\n"
        "states u\nstart u\naccept ok\nreject bad\n# left out\n\n"
        "u -> ok  on a and n != 0 do n -= 1 reward 1.5  # first\n"
        "# a remark between rules\n"
        "u -> u   on b\n"
        "u -> bad otherwise                             # last\n")


def test_sections_layout_skips_empty_parts() -> None:
    spec = parse("states u\naccept ok\nstart u\nu -> ok on true\n")
    assert format_spec(spec, layout=SECTIONS) == "states u\nstart u\naccept ok\n\nu -> ok on true\n"
