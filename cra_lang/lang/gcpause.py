"""The cyclic garbage collector paused around the front end's bulk work (`parse`, `check`).

Both make ~10-20 small objects per rule of a spec, none of them in a cycle (IR nodes, tokens,
spans, BDD node tuples: freed by reference counts), and the young-generation collections their
number triggers cost a quarter of parsing a 20,000-state chain.
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator


@contextlib.contextmanager
def no_gc() -> Iterator[None]:
    """The cyclic garbage collector paused: parsing makes ~20 objects per rule, none of them in
    a cycle, and the collections their number triggers cost a quarter of the parse of a large
    spec (the collector, if it was on, runs again after; nothing escapes it)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            # into the oldest generation, unscanned: else the first allocation after `enable`
            # would scan them all as young objects (~0.3 s for a 20,000-state spec); they are
            # still collected, at the next full collection
            gc.freeze()
            gc.unfreeze()
            gc.enable()
