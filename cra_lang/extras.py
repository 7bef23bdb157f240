"""Optional extras: what each provides, and the one-line message naming its pip line.

With only the base install, `import matplotlib` deep inside a command would surface as an
internal error.  Each command (and the experiment validator) instead asks here first; modules
are looked up without importing them (cheap, and nothing heavy on the path of a command that
fails here).  This module imports nothing from the package, so every layer may use it.
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Sequence

EXIT_USAGE = 2
# extra -> the top-level modules it provides (pyproject.toml's optional dependencies)
MODULES: dict[str, tuple[str, ...]] = {
    "rl": ("gymnasium", "rich"),
    "analysis": ("matplotlib", "radon"),
    "deep": ("torch", "stable_baselines3"),
    "ray": ("ray",),
    "bench": ("pycrm",),
    "lsp": ("pygls", "lsprotocol"),
    "minigrid": ("minigrid",),
    "mujoco": ("mujoco", "imageio"),
    "tensorboard": ("tensorboard",),
}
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


def missing_extra(modules: Sequence[str] | None, extra: str, command: str) -> str | None:
    """The one-line message naming the missing modules and the pip line, or None if all there.

    `modules` defaults to everything `extra` provides.
    """
    missing = [m for m in (MODULES[extra] if modules is None else modules)
               if not is_available(m)]
    if not missing:
        return None
    return (f"{command} needs the {extra} extra ({', '.join(missing)} not installed): "
            f"{install_line(extra)}")


def require_extra(modules: Sequence[str], extra: str, command: str) -> bool:
    """True if every module is importable; otherwise print the message to stderr, False.

    Use as `if not require_extra(("matplotlib",), "rl", "cra plot"): return EXIT_USAGE`.
    """
    message = missing_extra(modules, extra, command)
    if message is not None:
        print(f"error: {message}", file=sys.stderr)
    return message is None
