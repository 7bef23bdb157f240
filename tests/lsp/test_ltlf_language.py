"""The editor server's language layer on LTLf: diagnostics located inside the formula (as
`cra check` reports them), completion of propositions and operators inside a formula, the
readings after `ltlf`, and hover on a proposition the formula uses."""

from __future__ import annotations

from cra_lang.lsp import language

TEXT = ('machine t\npropositions coffee, office, decoration exclusive\n'
        'ltlf goal "F (coffee & F office) & G !decoraton"\n')


def test_diagnostics_are_inside_the_formula():
    spec, diags = language.diagnostics(TEXT, "t.cra")
    assert spec is None
    (d,) = diags
    assert (d.location.line, d.location.column) == (3, 39)
    assert "did you mean 'decoration'?" in d.message


def test_a_good_formula_has_no_diagnostics_and_hovers():
    text = TEXT.replace("decoraton", "decoration")
    spec, diags = language.diagnostics(text, "t.cra")
    assert diags == [] and spec is not None
    assert "**proposition** `office`" in language.hover(language.index(spec), text, "office")


def test_completion_inside_a_formula_and_after_ltlf():
    spec, _ = language.diagnostics(TEXT.replace("decoraton", "decoration"), "t.cra")
    syms = language.symbols(spec)
    inside = [c.label for c in language.completions('ltlf goal "F (cof', 1, 18, syms)]
    assert {"coffee", "office", "decoration", "X", "WX", "U"} <= set(inside)
    assert "states" not in inside
    after = [c.label for c in language.completions("ltlf ", 1, 6, syms)]
    assert after == ["goal", "constraint"]
