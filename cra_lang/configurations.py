"""Machine configurations <u, c>: dense indexing, reachability within a horizon, the bound Γ.

Counterfactual learning (Algorithm 2) and the emulating reward machine (Theorem 5) both range
over a set of configurations.  This module gives that set a dense integer index with vectorised
lookup (so Q-tables can be indexed by configuration id without a Python loop per configuration)
and computes the exact set reachable within H steps by breadth-first search over batches.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cra_lang.machine import Machine

INT64_SAFE = 1 << 62


def max_abs_delta(machine: Machine) -> int:
    return int(np.abs(machine.delta).max()) if machine.delta.size else 0


def gamma_bound(machine: Machine, horizon: int) -> int:
    """Γ: the largest |counter value| reachable within `horizon` steps.

    The thesis (Section 4.2.3) takes Γ = H × (largest counter increment).  We add the largest
    initial value and use |increment|, so that counters initialised to N and only decremented
    (PuckWorld) are bounded too; for counters starting at 0 with only increments it is the
    thesis's number.  Raises ValueError when Γ would not fit the machine's int64 counters.
    """
    if horizon <= 0:
        raise ValueError("the horizon must be a positive number of steps")
    init = int(np.abs(machine.initial_counters).max()) if machine.num_counters else 0
    gamma = init + horizon * max_abs_delta(machine)
    if gamma >= INT64_SAFE:
        raise ValueError(f"horizon {horizon} makes the counter bound Γ = {gamma} overflow "
                         f"64-bit counters")
    return gamma


class ConfigurationIndex:
    """A growing set of configurations with dense ids and vectorised lookup.

    Configurations are packed into one int64 key (state and offset counters in mixed radix) and
    kept in a sorted array, so `ids()` for N configurations is one `searchsorted`.
    """

    def __init__(self, machine: Machine, counter_bits: int | None = None):
        self.machine = machine
        k = machine.num_counters
        state_bits = max(1, int(machine.num_states - 1).bit_length())
        avail = 62 - state_bits
        self.bits = counter_bits or (avail // k if k else 0)
        if k and self.bits < 4:
            raise ValueError(f"too many counters ({k}) to index configurations compactly")
        self.offset = (1 << (self.bits - 1)) if k else 0
        self._sorted_keys = np.empty(0, dtype=np.int64)
        self._sorted_ids = np.empty(0, dtype=np.int64)
        self._states = np.empty(0, dtype=np.int64)
        self._counters = np.empty((0, k), dtype=np.int64)

    def __len__(self) -> int:
        return int(self._states.shape[0])

    @property
    def states(self) -> np.ndarray:
        return self._states

    @property
    def counters(self) -> np.ndarray:
        return self._counters

    def keys(self, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        key = np.asarray(states, dtype=np.int64).copy()
        counters = np.asarray(counters, dtype=np.int64)
        if counters.ndim == 1:
            counters = counters.reshape(key.shape[0], -1)
        if self.machine.num_counters:
            shifted = counters + self.offset
            if shifted.size and (shifted.min() < 0 or shifted.max() >= (1 << self.bits)):
                raise OverflowError(f"counter value outside ±{self.offset} cannot be indexed")
            for j in range(counters.shape[1]):
                key = (key << self.bits) | shifted[:, j]
        return key

    def lookup(self, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        """Ids of the given configurations, -1 where unseen."""
        key = self.keys(states, counters)
        pos = np.searchsorted(self._sorted_keys, key)
        pos_c = np.minimum(pos, max(len(self._sorted_keys) - 1, 0))
        found = (len(self._sorted_keys) > 0) & (self._sorted_keys[pos_c] == key) if len(
            self._sorted_keys) else np.zeros(key.shape, dtype=bool)
        out = np.full(key.shape, -1, dtype=np.int64)
        out[found] = self._sorted_ids[pos_c[found]]
        return out

    def add(self, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        """Ids of the given configurations, adding the unseen ones (in first-seen order)."""
        states = np.asarray(states, dtype=np.int64)
        counters = np.asarray(counters, dtype=np.int64).reshape(states.shape[0], -1)
        ids = self.lookup(states, counters)
        new = ids < 0
        if new.any():
            key = self.keys(states[new], counters[new])
            _, first = np.unique(key, return_index=True)
            order = np.sort(first)  # keep first-seen order among the new ones
            new_states = states[new][order]
            new_counters = counters[new][order]
            new_keys = key[order]
            start = len(self)
            new_ids = np.arange(start, start + len(order), dtype=np.int64)
            self._states = np.concatenate([self._states, new_states])
            self._counters = np.concatenate([self._counters, new_counters])
            all_keys = np.concatenate([self._sorted_keys, new_keys])
            all_ids = np.concatenate([self._sorted_ids, new_ids])
            perm = np.argsort(all_keys, kind="stable")
            self._sorted_keys, self._sorted_ids = all_keys[perm], all_ids[perm]
            ids = self.lookup(states, counters)
        return ids


@dataclass(frozen=True)
class Reachable:
    """Configurations reachable within a horizon, in BFS order, with their depth."""

    states: np.ndarray  # (N,)
    counters: np.ndarray  # (N, k)
    depth: np.ndarray  # (N,)
    index: ConfigurationIndex
    complete: bool  # False when max_configs stopped the search

    def __len__(self) -> int:
        return int(self.states.shape[0])


def reachable(machine: Machine, horizon: int, labels: np.ndarray | None = None,
              max_configs: int = 5_000_000) -> Reachable:
    """Exact configurations reachable within `horizon` steps when any label may occur.

    Each BFS layer is one `step_batch` over (frontier × labels).  Terminal configurations are
    included but not expanded.  Stops early (complete=False) past `max_configs`.
    """
    if horizon < 0:
        raise ValueError("the horizon must be non-negative")
    labels = np.arange(machine.num_labels) if labels is None else np.asarray(labels)
    idx = ConfigurationIndex(machine)
    u0, c0 = machine.initial()
    idx.add(np.array([u0]), np.array([c0], dtype=np.int64).reshape(1, -1))
    depth = [np.zeros(1, dtype=np.int64)]
    frontier = np.array([0], dtype=np.int64)
    complete = True
    for d in range(1, horizon + 1):
        live = frontier[~machine.terminal[idx.states[frontier]]]
        if live.size == 0:
            break
        n_lab = labels.size
        s = np.repeat(idx.states[live], n_lab)
        c = np.repeat(idx.counters[live], n_lab, axis=0)
        lab = np.tile(labels, live.size)
        ns, nc, _, _ = machine.step_batch(s, c, lab)
        before = len(idx)
        ids = idx.add(ns, nc)
        frontier = np.unique(ids[ids >= before])
        depth.append(np.full(len(idx) - before, d, dtype=np.int64))
        if len(idx) > max_configs:
            complete = False
            break
    return Reachable(idx.states, idx.counters, np.concatenate(depth), idx, complete)
