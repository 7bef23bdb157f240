"""A progress line on stderr for long commands, shown only when stderr is a terminal.

The layers below report progress through callbacks (a message, or rounds done of a total); this
module decides where it goes, so that piped or captured output stays clean.
"""

from __future__ import annotations

import sys
from typing import TextIO


class ProgressLine:
    """One line on stderr, rewritten in place with `\\r`; cleared by `close` (or `with`)."""

    def __init__(self, prefix: str, stream: TextIO | None = None,
                 enabled: bool | None = None) -> None:
        self.prefix = prefix
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(isatty and isatty()) if enabled is None else enabled
        self._width = 0

    def say(self, message: str) -> None:
        """Show `message` after the prefix, replacing what the line showed before."""
        if not self.enabled:
            return
        text = f"{self.prefix}: {message}"
        self.stream.write("\r" + text.ljust(self._width))
        self.stream.flush()
        self._width = len(text)

    def count(self, done: int, total: int) -> None:
        """Show `done/total` (a callback for rounds of timing or rows of a sweep)."""
        self.say(f"{done}/{total}")

    def close(self) -> None:
        """Erase the line, so that what is printed next starts on a clean line."""
        if self.enabled and self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
        self._width = 0

    def __enter__(self) -> ProgressLine:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
