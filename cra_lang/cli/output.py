"""Writing a generated spec: to standard output, or to a file with a one-line error."""

from __future__ import annotations

import sys
from pathlib import Path


def write_spec(text: str, output: str | None) -> int:
    """Write `text` to `output` (stdout when None); exit code 0, or 2 when it cannot be written."""
    if not output:
        sys.stdout.write(text)
        return 0
    try:
        Path(output).write_text(text, encoding="utf-8")
    except OSError as err:
        print(f"{output}: error: cannot write: {err.strerror or err}", file=sys.stderr)
        return 2
    return 0
