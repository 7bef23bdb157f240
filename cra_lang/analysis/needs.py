"""Which propositions a task cannot be completed without.

A proposition p is *needed* when no accepting state is reachable from the start state, within
the spec's horizon, on labels in which p does not hold.  First on the machine's states over
every zero pattern (counters abstracted away: an over-approximation, so "unreachable" there is
certain); then, where that finds a way, on the exact configurations within the horizon
(`machine.configurations.reachable`) while they stay under `MAX_CONFIGURATIONS` (a counting
task's A^n B C^n needs its A's only through its counters).  Past that bound the state-level
answer stands, so a needed proposition may be missed, never invented.  The
labelling probe (`cra probe`, `rl/probe.py`) reports the needed propositions that never held:
most "it learns nothing" failures of a new task are a labelling function that never reports
one of them.
"""

from __future__ import annotations

import numpy as np

from cra_lang.machine.configurations import reachable
from cra_lang.machine.machine import Machine

MAX_CONFIGURATIONS = 20_000
"""Configurations one exact search may visit per proposition (keeps `cra train`'s probe cheap)."""


def reachable_states(m: Machine, labels: np.ndarray) -> np.ndarray:
    """Boolean [U]: states reachable from the start on the label indices `labels` (any zero
    pattern; terminal states absorb, as in the tables)."""
    seen = np.zeros(len(m.states), dtype=bool)
    seen[m.start] = True
    frontier = [m.start]
    while frontier:
        succ = np.unique(m.next_state[frontier][:, labels, :])
        new = succ[~seen[succ]]
        seen[new] = True
        frontier = new.tolist()
    return seen


def needed_propositions(m: Machine) -> tuple[str, ...]:
    """The propositions without which no accepting state is reachable (declaration order);
    empty for a continuing task (it has no accepting state) or one that cannot be completed."""
    if m.continuing or not m.accepting.any():
        return ()
    every = np.arange(m.num_labels)
    if not reachable_states(m, every)[m.accepting].any():
        return ()
    out = []
    for p in m.propositions:
        without = np.array([i for i in every if p not in m.alphabet.label(int(i))],
                           dtype=np.int64)
        if not _completable(m, without):
            out.append(p)
    return tuple(out)


def _completable(m: Machine, labels: np.ndarray) -> bool:
    """Whether an accepting state may be reached on `labels` (True when unsure)."""
    if not reachable_states(m, labels)[m.accepting].any():
        return False
    if not m.num_counters or not m.horizon:
        return True
    found = reachable(m, int(m.horizon), labels=labels, max_configs=MAX_CONFIGURATIONS)
    return not found.complete or bool(m.accepting[found.states].any())


__all__ = ["needed_propositions", "reachable_states"]
