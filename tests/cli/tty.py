"""A stderr stand-in that says it is a terminal, to see the progress line."""

from __future__ import annotations

import io


class TTY(io.StringIO):
    def isatty(self) -> bool:
        return True
