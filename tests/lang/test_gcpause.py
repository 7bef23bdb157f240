"""`gcpause.no_gc` restores the collector's state and loses nothing to it."""

from __future__ import annotations

import gc
import weakref

import pytest

from cra_lang.lang.gcpause import no_gc


class _Node:
    pass


def test_the_collector_is_paused_then_restored() -> None:
    assert gc.isenabled()
    with no_gc():
        assert not gc.isenabled()
    assert gc.isenabled()
    gc.disable()
    try:
        with no_gc():
            pass
        assert not gc.isenabled()  # it was off: it stays off
    finally:
        gc.enable()


@pytest.mark.slow
def test_a_cycle_made_while_paused_is_still_collected() -> None:
    with no_gc():
        a, b = _Node(), _Node()
        a.other, b.other = b, a
        ref = weakref.ref(a)
        del a, b
    assert ref() is not None  # not collected while paused (nor by the hand-over)
    gc.collect()
    assert ref() is None
