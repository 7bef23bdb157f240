"""Same seeds -> same curves: the grid of `grid.py` against its golden file (issue 9)."""

from __future__ import annotations

import json
import math

import pytest

from tests.regression import grid

pytestmark = pytest.mark.slow


def _close(a, b, path: str) -> None:
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), f"{path}: keys {sorted(a)} != {sorted(b)}"
        for k in a:
            _close(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), f"{path}: lengths differ"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _close(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float | int):
        same = math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)
        assert same or (math.isnan(a) and math.isnan(b)), f"{path}: {a} != {b}"
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


def test_curves_match_the_golden_file():
    golden = json.loads(grid.GOLDEN.read_text())
    fresh = grid.generate()
    assert set(fresh) == set(golden)
    for key in sorted(golden):
        _close(fresh[key], golden[key], key)
