"""`lang/fmt`: canonical formatting is idempotent, keeps the IR and keeps every comment where
it was (leading or trailing its statement), and refuses what it cannot print unchanged."""

from __future__ import annotations

import random
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cra_lang.lang import fmt, ir
from cra_lang.lang.diagnostics import CraError
from cra_lang.lang.parser import parse
from tests.fuzz.fuzzer import generate, mutate, tokens, untokenize

ROOT = Path(__file__).resolve().parents[2]
SPECS = sorted((ROOT / "specs").rglob("*.cra"))


def _same_ir(a: ir.Spec, b: ir.Spec) -> bool:
    """Equal up to locations and the order of settings (what `fmt` promises to keep)."""
    plain = [dataclasses_replace(s) for s in (a, b)]
    return fmt._same(*plain) is None


def dataclasses_replace(s: ir.Spec) -> ir.Spec:
    import dataclasses

    return dataclasses.replace(s, settings=tuple(sorted(s.settings, key=lambda x: x.key)))


@pytest.mark.parametrize("path", SPECS, ids=[str(p.relative_to(ROOT)) for p in SPECS])
def test_shipped_specs_are_formatted(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    assert fmt.format_text(text, str(path)) == text
    assert fmt.is_formatted(text)


def test_canonical_layout() -> None:
    text = ("start s0 states s0, s1 accept done reject fail\n"
            "machine  m horizon 10 propositions a,b exclusive counters n=2\n"
            "s0->s1 on a and(b or n!=0) do n-=1 reward 2*(1+1)\ns1 -> done otherwise\n"
            "s0 -> fail otherwise\n")
    assert fmt.format_text(text) == (
        "machine m\nhorizon 10\n\n"
        "propositions a, b exclusive\ncounters n = 2\n\n"
        "states s0, s1\nstart s0\naccept done\nreject fail\n\n"
        "s0 -> s1   on a and (b or n != 0) do n -= 1 reward 2 * (1 + 1)\n"
        "s1 -> done otherwise\n"
        "s0 -> fail otherwise\n")


COMMENTED = """\
# header, kept on top

# leads the propositions
propositions a, b  # trails the propositions
machine m # trails machine
states s0, s1
# leads accept
accept done
start s0
s0 -> s1 on a # trails the first rule
  and b  # and so does this one
s0 -> s0 otherwise

# a paragraph: the blank line above is kept
s1 -> done on b
s1 -> s1 otherwise  # trails the last rule

# footer
"""


def test_comments_stay_with_their_statements() -> None:
    out = fmt.format_text(COMMENTED)
    assert out == """\
# header, kept on top

machine m  # trails machine

# leads the propositions
propositions a, b  # trails the propositions

states s0, s1
start s0
# leads accept
accept done

s0 -> s1   on a and b  # trails the first rule  # and so does this one
s0 -> s0   otherwise

# a paragraph: the blank line above is kept
s1 -> done on b
s1 -> s1   otherwise  # trails the last rule

# footer
"""
    assert fmt.format_text(out) == out


def test_comment_after_a_keyword_trails_the_statement_it_opens() -> None:
    out = fmt.format_text("states   # the states\n  s0\nstart s0\naccept d\n")
    assert out.splitlines()[0] == "states s0  # the states"


def test_only_comments_and_empty_files() -> None:
    assert fmt.format_text("") == ""
    assert fmt.format_text("\n\n") == ""
    assert fmt.format_text("  # one   \n\n\n# two\n") == "# one\n\n# two\n"


def test_bom_and_crlf_are_normalised() -> None:
    out = fmt.format_text("\ufeffstates s0 # c\r\nstart s0\r\naccept d\r\n")
    assert out == "states s0  # c\nstart s0\naccept d\n"


def test_a_hash_inside_no_token_is_a_comment_only_where_the_lexer_says() -> None:
    # the lexer, not a regular expression, finds comments: '#' right after a name
    out = fmt.format_text("states s0#c\nstart s0\naccept d\n")
    assert out.startswith("states s0  #c\n")


@pytest.mark.parametrize(("text", "message", "where"), [
    ("machine a\nmachine b\n", "duplicate 'machine' declaration", "2:1"),
    ("states a\naccept d\nstates b\n", "would renumber the states (states[1].name)", "2:8"),
    ("features x in [0, 1]\nstates s\nstart s\naccept d\ns -> d on true reward abs(1e400)\n",
     "would read differently (transitions[0].reward.args[0]", "5:1"),
    ("features x in [0, 1e400]\n", "does not parse again", "1:1"),
])
def test_what_cannot_be_printed_unchanged_is_refused(text: str, message: str,
                                                     where: str) -> None:
    with pytest.raises(CraError) as err:
        fmt.format_text(text, "f.cra")
    first = err.value.diagnostics[0]
    assert message in first.message and first.message.startswith("cannot format: ")
    assert str(first.location) == f"f.cra:{where}"


def test_syntax_errors_are_located() -> None:
    with pytest.raises(CraError) as err:
        fmt.format_text("states s0\ns0 -> ] on a\n", "f.cra")
    assert str(err.value.diagnostics[0].location) == "f.cra:2:7"


def test_deep_guards_format_without_recursion() -> None:
    guard = "not " * 3000 + "a"
    text = f"propositions a\nstates s\nstart s\naccept d\ns -> d on {guard}\n"
    out = fmt.format_text(text)
    assert fmt.format_text(out) == out


# ---------------------------------------------------------------------------- properties


def _with_comments(rng: random.Random, text: str) -> tuple[str, dict[str, str]]:
    """`text` with unique comments inserted: above lines, after lines and inside statements
    (a line broken after a token); returns the text and each comment's kind."""
    kinds: dict[str, str] = {}
    out: list[str] = []
    for i, line in enumerate(text.split("\n")):
        if rng.random() < 0.3:
            kinds[f"# c{i}a"] = "leading"
            out.append(f"# c{i}a")
            if rng.random() < 0.3:
                out.append("")
        words = line.split(" ")
        if len(words) > 2 and rng.random() < 0.2:
            cut = rng.randrange(1, len(words))
            kinds[f"# c{i}m"] = "inside"
            line = " ".join(words[:cut]) + f" # c{i}m\n    " + " ".join(words[cut:])
        if line.strip() and rng.random() < 0.3:
            kinds[f"# c{i}t"] = "trailing"
            line += f"   # c{i}t"
        out.append(line)
        if rng.random() < 0.1:
            out.append("")
    return "\n".join(out), kinds


def _case(seed: int, mutations: int) -> str:
    rng = random.Random(seed)
    text = generate(rng)
    if mutations:
        toks = tokens(text)
        for _ in range(mutations):
            toks = mutate(rng, toks, 20)
        text = untokenize(toks)
    return _with_comments(rng, text)[0]


def _comments(text: str) -> list[str]:
    return re.findall(r"# c\d+[atm]", text)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**9), st.sampled_from([0, 0, 1, 2]))
def test_formatting_is_idempotent_and_keeps_the_spec_and_its_comments(seed: int,
                                                                      mutations: int) -> None:
    text = _case(seed, mutations)
    try:
        out = fmt.format_text(text, "case.cra")
    except CraError as err:  # a syntax error or a refusal: located, never another exception
        assert all(d.location.file == "case.cra" for d in err.diagnostics)
        return
    assert fmt.format_text(out, "case.cra") == out
    assert _same_ir(parse(text, "case.cra"), parse(out, "case.cra"))
    assert sorted(_comments(out)) == sorted(_comments(text))


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**9))
def test_comments_stay_on_or_above_their_transition(seed: int) -> None:
    """A comment after a rule (or inside it) ends on that rule's line; one above a rule stays
    above it, with only comments and blank lines between."""
    rng = random.Random(seed)
    text, kinds = _with_comments(rng, generate(rng))
    try:
        out = fmt.format_text(text)
    except CraError:  # generated numbers may be out of range for the printer's round trip
        return
    before, after = parse(text), parse(out)
    src_lines, out_lines = text.split("\n"), out.split("\n")
    for i, t in enumerate(before.transitions):
        rule_out = after.transitions[i].loc.line
        span = src_lines[t.loc.line - 1:(t.loc.end_line or t.loc.line)]
        for c in re.findall(r"# c\d+[tm]", "\n".join(span)):
            assert c in out_lines[rule_out - 1], (c, out)
        above = src_lines[t.loc.line - 2] if t.loc.line > 1 else ""
        for c in re.findall(r"# c\d+a", above) if kinds.get(above) == "leading" else []:
            j = next(k for k, line in enumerate(out_lines) if c in line)
            between = out_lines[j + 1:rule_out - 1]
            assert j < rule_out - 1 and all(b == "" or b.startswith("#") for b in between)


def test_params_and_patterns_print_as_written() -> None:
    """fmt keeps `param` references and `pattern` statements (it parses unresolved and
    unexpanded); a pattern body's own syntax (`|`) does not confuse the comment pass."""
    root = Path(__file__).resolve().parents[2] / "specs"
    for name in ("letterworld/anbcn_param.cra", "patterns/ab_c_d.cra"):
        text = (root / name).read_text()
        out = fmt.format_text(text, name)
        assert out == text  # shipped specs are formatted
    text = ("# top\nmachine m\nparam N = 2 in 1..5\nhorizon N\npropositions a, b  # ab\n"
            "pattern (a|b)^n a{2}   reward N  # the task\n")
    out = fmt.format_text(text)
    assert "param N = 2 in 1..5" in out and "horizon N" in out
    assert "pattern (a|b)^n a{2} reward N  # the task" in out
    assert fmt.format_text(out) == out
