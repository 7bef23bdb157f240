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

WINDOW = 120
"""Longest source excerpt shown under a diagnostic; a longer line is cut around the caret."""
MAX_MESSAGE = 1000


def clip(text: str, limit: int = 60) -> str:
    """User text quoted inside a message, shortened with an ellipsis when long."""
    return text if len(text) <= limit else text[:limit - 3] + "..."


@dataclass(frozen=True)
class Diagnostic:
    """One message about a spec, with optional secondary locations (notes)."""

    severity: Severity
    message: str
    location: Location
    notes: tuple[tuple[str, Location | None], ...] = field(default=())
    code: str = ""

    def __post_init__(self) -> None:
        # messages quote user text (a token, a name): a 5 MB token must not become 5 MB of output
        if len(self.message) > MAX_MESSAGE:
            object.__setattr__(self, "message", clip(self.message, MAX_MESSAGE))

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
    if source is None or line < 1:
        return None
    start = 0
    for _ in range(line - 1):  # find the line without splitting a 5 MB file into a list
        start = source.find("\n", start) + 1
        if start == 0:
            return None
    end = source.find("\n", start)
    text = source[start:] if end < 0 else source[start:end]
    if end < 0 and not text and line > 1:
        return None
    return text.rstrip("\r").expandtabs(1)


def _caret(loc: Location, text: str, start: int | None = None) -> str:
    start = max(loc.column - 1, 0) if start is None else start
    if loc.end_line == loc.line and loc.end_column and loc.end_column > loc.column:
        width = loc.end_column - loc.column
    else:
        width = 1
    width = max(1, min(width, max(len(text) - start, 1)))
    return " " * start + "^" + "~" * (width - 1)


def _excerpt(loc: Location, text: str) -> list[str]:
    """The source line and its caret; a line longer than WINDOW is shown as a window around the
    caret with '...' on the cut sides, so a 5 MB line does not flood the terminal."""
    col = max(loc.column - 1, 0)
    if len(text) <= WINDOW:
        return [f"    {text}", f"    {_caret(loc, text)}"]
    lo = max(0, min(col - WINDOW // 2, len(text) - WINDOW))
    hi = lo + WINDOW
    head = "..." if lo > 0 else ""
    tail = "..." if hi < len(text) else ""
    shown = head + text[lo:hi] + tail
    caret = _caret(loc, text[lo:hi], col - lo + len(head))
    return [f"    {shown}", f"    {caret[:len(shown)]}"]


def render(diag: Diagnostic, sources: dict[str, str] | None = None) -> str:
    """Render like a compiler: location, severity, message, the source line and a caret."""
    sources = sources or {}
    out = [f"{diag.location}: {diag.severity}: {diag.message}"]
    text = _source_line(sources.get(diag.location.file), diag.location.line)
    if text is not None:
        out.extend(_excerpt(diag.location, text))
    for msg, loc in diag.notes:
        if loc is None:
            out.append(f"  note: {clip(msg, MAX_MESSAGE)}")
            continue
        out.append(f"{loc}: note: {clip(msg, MAX_MESSAGE)}")
        note_text = _source_line(sources.get(loc.file), loc.line)
        if note_text is not None:
            out.extend(_excerpt(loc, note_text))
    return "\n".join(out)


def render_all(diags: Iterable[Diagnostic], sources: dict[str, str] | None = None) -> str:
    return "\n".join(render(d, sources) for d in diags)


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """A ' (did you mean X?)' suffix, or '' when nothing is close."""
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else ""
