"""The small public API: load a spec (parse + check) and compile it to a Machine."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from cra_lang.lang import ir
from cra_lang.lang.diagnostics import CraError


def load(source: str | Path, *, file: str | None = None, strict: bool = True,
         params: Mapping[str, int] | None = None) -> ir.Spec:
    """Parse and check a spec from a path or from spec text; raise `CraError` on any error.

    A string containing a newline or ending in something other than `.cra` is treated as text.
    `params` override the values of the spec's `param` declarations.
    A composition (`import ... machine NAME = EXPR`) is compiled to its product spec, its
    imports read relative to the file (or the working directory for text without a file).
    """
    return load_with_report(source, file=file, strict=strict, params=params)[0]


def load_with_report(source: str | Path, *, file: str | None = None, strict: bool = True,
                     params: Mapping[str, int] | None = None):
    """`load`, and the composition's size report (`lang.compose.SizeReport`, None for a plain
    spec)."""
    from cra_lang.lang.check import check
    from cra_lang.lang.compose import compose, is_composition
    from cra_lang.lang.parser import parse, parse_file

    if isinstance(source, Path) or (
        isinstance(source, str) and "\n" not in source and source.endswith(".cra")
    ):
        spec, text = parse_file(source, params)
    else:
        text = str(source)
        spec = parse(text, file or "<string>", params)
    sources, report = {spec.file: text}, None
    if is_composition(spec):
        composed = compose(spec, text)
        spec, report = composed.spec, composed.report
        sources.update(composed.sources)
    diags = check(spec)
    errors = [d for d in diags if d.severity == "error"]
    if errors and strict:
        raise CraError(errors, sources)
    return spec, report


def compile(spec: ir.Spec):
    """Lower a checked spec to an executable `Machine`."""
    from cra_lang.machine.lower import lower

    return lower(spec)


def load_machine(source: str | Path, **kwargs):
    """`compile(load(source))`."""
    return compile(load(source, **kwargs))


__all__ = ["CraError", "compile", "load", "load_machine", "load_with_report"]
