"""A module imported on first use: `np = lazy_import("numpy", globals())`.

`cra check` decides everything symbolically (BDDs, interval bounds), so the modules it shares
with lowering and simulation (alphabet, guards, terms, rewards) must not pay numpy's import
(~0.3 s, about half of the start-up) when it is never used.  The first attribute read imports
the module and rebinds the importing module's global to it, so later reads cost nothing.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any


class LazyModule:
    """Stands for a module until an attribute is read."""

    def __init__(self, name: str, namespace: dict[str, Any]):
        self._name = name
        self._namespace = namespace

    def load(self) -> ModuleType:
        mod = importlib.import_module(self._name)
        for key, value in list(self._namespace.items()):
            if value is self:
                self._namespace[key] = mod
        return mod

    def __getattr__(self, attr: str) -> Any:
        return getattr(self.load(), attr)


def lazy_import(name: str, namespace: dict[str, Any]) -> Any:
    """`name`, imported when first used; `namespace` is the caller's `globals()`."""
    return LazyModule(name, namespace)
