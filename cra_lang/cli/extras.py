"""Optional extras: a command that needs one names it with its pip line and exits 2.

With only the base install, `import matplotlib` deep inside a command would surface as an
internal error.  Each command instead calls `require_extra` first, which looks the modules up
without importing them (cheap, and nothing heavy on the path of a command that fails here).
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Sequence

EXIT_USAGE = 2
# extras whose install line is more than `pip install 'cra-lang[extra]'`
INSTALL = {"deep": "pip install torch==2.13.0 && pip install 'cra-lang[deep]'"}


def install_line(extra: str) -> str:
    """The pip command that installs `extra`."""
    return INSTALL.get(extra, f"pip install 'cra-lang[{extra}]'")


def is_available(module: str) -> bool:
    """Whether top-level `module` can be imported (a None entry in sys.modules means no)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # ValueError: in sys.modules as None or without a spec
        return False


def missing_extra(modules: Sequence[str], extra: str, command: str) -> str | None:
    """The one-line message naming the missing modules and the pip line, or None if all there."""
    missing = [m for m in modules if not is_available(m)]
    if not missing:
        return None
    return (f"error: {command} needs the {extra} extra ({', '.join(missing)} not installed): "
            f"{install_line(extra)}")


def require_extra(modules: Sequence[str], extra: str, command: str) -> bool:
    """True if every module is importable; otherwise print the message to stderr, False.

    Use as `if not require_extra(("matplotlib",), "rl", "cra plot"): return EXIT_USAGE`.
    """
    message = missing_extra(modules, extra, command)
    if message is not None:
        print(message, file=sys.stderr)
    return message is None
