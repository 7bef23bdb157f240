"""What every benchmark shares: its error, where the specs are, the host it ran on, ratios.

The pycrm side (the optional extra `bench`) is imported only through `load_pycrm`, so that a
missing extra is one clear message naming the pip line, never an import traceback.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import os
import platform
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np

from cra_lang.bench.timing import Timing

ROOT = Path(__file__).resolve().parents[2]
BENCH_INSTALL = "pip install 'cra-lang[bench]'"

Say = Callable[[str], None]  # a one-line progress message; the CLI decides where it goes


class BenchError(Exception):
    """The benchmark cannot run (missing extra, changed spec) or its two sides disagree."""


def quiet(_message: str) -> None:
    """The default progress sink: say nothing."""


def spec_path(relative: str) -> Path:
    """A spec of the source checkout (the specs are not in the wheel)."""
    path = ROOT / relative
    if not path.is_file():
        raise BenchError(f"benchmark spec not found: {path} (run from a source checkout)")
    return path


def load_pycrm(module: str = "cra_lang.bench.pycrm_anbcn") -> ModuleType:
    """A module of ours that imports pycrm at its top, or a BenchError naming the extra."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as err:
        if err.name and err.name.split(".")[0] == "pycrm":
            raise BenchError("pyrewardmachines is not installed; install the optional extra "
                             f"with `{BENCH_INSTALL}` (pyrewardmachines==1.1.1)") from None
        raise


def ratio(slow: Timing, fast: Timing) -> dict[str, float]:
    """slow / fast at the medians, and the smallest and largest ratio of a single round."""
    per_round = [a / b for a, b in zip(slow.samples, fast.samples, strict=True)]
    return {"ratio": slow.median / fast.median, "ratio_min": min(per_round),
            "ratio_max": max(per_round)}


def environment() -> dict[str, object]:
    """Versions and host of this run, recorded with every result."""
    try:
        pycrm_version = importlib.metadata.version("pyrewardmachines")
    except importlib.metadata.PackageNotFoundError:
        pycrm_version = "unknown"
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {"python": platform.python_version(), "numpy": np.__version__,
            "pyrewardmachines": pycrm_version, "platform": platform.platform(),
            "cpus": os.cpu_count(), "load_average": load, "executable": sys.executable}
