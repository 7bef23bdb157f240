"""Source locations and diagnostics.

Every IR node carries a `Location` so that any later stage (checks, compilation, analysis) can
point the user at the exact text that caused a problem, in the `FILE:LINE:COL: error: MESSAGE`
form that editors and CI logs understand.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Literal

Severity = Literal["error", "warning", "note"]


@dataclass(frozen=True)
class Location:
    """A span of source text; lines and columns are 1-based, the end is inclusive-exclusive."""

    file: str
    line: int
    column: int
    end_line: int | None = None
    end_column: int | None = None

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


UNKNOWN = Location("<unknown>", 1, 1)


@dataclass(frozen=True)
class Diagnostic:
    """One message about a spec, with optional secondary locations (notes)."""

    severity: Severity
    message: str
    location: Location
    notes: tuple[tuple[str, Location | None], ...] = field(default=())
    code: str = ""

    def to_json(self) -> dict[str, object]:
        return {
            "severity": self.severity,
            "code": self.code,
            "message": self.message,
            "file": self.location.file,
            "line": self.location.line,
            "column": self.location.column,
            "end_line": self.location.end_line,
            "end_column": self.location.end_column,
            "notes": [
                {
                    "message": msg,
                    "file": loc.file if loc else None,
                    "line": loc.line if loc else None,
                    "column": loc.column if loc else None,
                }
                for msg, loc in self.notes
            ],
        }


class CraError(Exception):
    """Raised when a spec cannot be used; carries every diagnostic found, not just the first."""

    def __init__(self, diagnostics: Sequence[Diagnostic], sources: dict[str, str] | None = None):
        self.diagnostics = tuple(diagnostics)
        self.sources = dict(sources or {})
        first = self.diagnostics[0] if self.diagnostics else None
        super().__init__(f"{first.location}: {first.message}" if first else "invalid spec")

    def render(self) -> str:
        return render_all(self.diagnostics, self.sources)


def _source_line(source: str | None, line: int) -> str | None:
    if source is None:
        return None
    lines = source.splitlines()
    if 1 <= line <= len(lines):
        return lines[line - 1].expandtabs(1)
    return None


def _caret(loc: Location, text: str) -> str:
    start = max(loc.column - 1, 0)
    if loc.end_line == loc.line and loc.end_column and loc.end_column > loc.column:
        width = loc.end_column - loc.column
    else:
        width = 1
    width = max(1, min(width, max(len(text) - start, 1)))
    return " " * start + "^" + "~" * (width - 1)


def render(diag: Diagnostic, sources: dict[str, str] | None = None) -> str:
    """Render like a compiler: location, severity, message, the source line and a caret."""
    sources = sources or {}
    out = [f"{diag.location}: {diag.severity}: {diag.message}"]
    text = _source_line(sources.get(diag.location.file), diag.location.line)
    if text is not None:
        out.append(f"    {text}")
        out.append(f"    {_caret(diag.location, text)}")
    for msg, loc in diag.notes:
        if loc is None:
            out.append(f"  note: {msg}")
            continue
        out.append(f"{loc}: note: {msg}")
        note_text = _source_line(sources.get(loc.file), loc.line)
        if note_text is not None:
            out.append(f"    {note_text}")
            out.append(f"    {_caret(loc, note_text)}")
    return "\n".join(out)


def render_all(diags: Iterable[Diagnostic], sources: dict[str, str] | None = None) -> str:
    return "\n".join(render(d, sources) for d in diags)


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """A ' (did you mean X?)' suffix, or '' when nothing is close."""
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else ""
