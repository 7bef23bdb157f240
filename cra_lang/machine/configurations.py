"""Machine configurations <u, c>: dense indexing, reachability within a horizon, the bound Γ.

Counterfactual learning (Algorithm 2) and the emulating reward machine (Theorem 5) both range
over a set of configurations.  This module gives that set a dense integer index with vectorised
lookup (so Q-tables can be indexed by configuration id without a Python loop per configuration)
and computes the exact set reachable within H steps by breadth-first search over batches.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cra_lang.machine.machine import Machine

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


def reachable_bound(machine: Machine, horizon: int) -> int:
    """A closed-form upper bound on the configurations reachable within `horizon` steps.

    The smaller of two counts, each exact arithmetic on Python ints: the box |U ∪ F| ·
    Π_i (H·(inc_i + dec_i) + 1), counter i moving at most inc_i up or dec_i down per step
    (Theorem 6's |U ∪ F|(Γ+1)^k assumes counters never go below 0; the box does not), and the
    branching count Σ_{d<=H} |Σ|^d of label sequences.  It decides before any search whether
    materialising can exceed a state budget.
    """
    box = machine.num_states
    if machine.num_counters:
        d = machine.delta.reshape(-1, machine.num_counters)
        inc = np.maximum(d, 0).max(axis=0) if d.size else np.zeros(machine.num_counters)
        dec = np.maximum(-d, 0).max(axis=0) if d.size else np.zeros(machine.num_counters)
        for i in range(machine.num_counters):
            box *= horizon * (int(inc[i]) + int(dec[i])) + 1
    n_l = machine.num_labels
    if n_l <= 1:
        return min(box, horizon + 1)
    if horizon * (n_l.bit_length() - 1) > 4 * box.bit_length() + 64:
        return box  # |Σ|^H is far beyond the box; do not build the huge number
    return min(box, (n_l ** (horizon + 1) - 1) // (n_l - 1))


class ConfigurationIndex:
    """A growing set of configurations with dense ids and vectorised lookup.

    Configurations are packed into one int64 key (state and offset counters in mixed radix) and
    kept in a sorted array, so `ids()` for N configurations is one `searchsorted`; new keys are
    merged in with `np.insert` (linear, no re-sort), and rows live in capacity-doubling arrays.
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
        self._n = 0
        self._states_buf = np.empty(16, dtype=np.int64)
        self._counters_buf = np.empty((16, k), dtype=np.int64)

    @classmethod
    def from_arrays(cls, machine: Machine, states: np.ndarray,
                    counters: np.ndarray) -> ConfigurationIndex:
        """Index distinct configurations given in id order, with one sort."""
        idx = cls(machine)
        states = np.asarray(states, dtype=np.int64)
        counters = np.asarray(counters, dtype=np.int64).reshape(states.shape[0],
                                                                machine.num_counters)
        keys = idx.keys(states, counters)
        order = np.argsort(keys, kind="stable")
        idx._sorted_keys = keys[order]
        idx._sorted_ids = order.astype(np.int64)
        if np.any(idx._sorted_keys[1:] == idx._sorted_keys[:-1]):
            raise ValueError("duplicate configurations")
        idx._n = states.shape[0]
        idx._states_buf, idx._counters_buf = states.copy(), counters.copy()
        return idx

    def __len__(self) -> int:
        return self._n

    @property
    def states(self) -> np.ndarray:
        return self._states_buf[: self._n]

    @property
    def counters(self) -> np.ndarray:
        return self._counters_buf[: self._n]

    def keys(self, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        key = np.asarray(states, dtype=np.int64).copy()
        counters = np.asarray(counters, dtype=np.int64)
        if counters.ndim == 1:
            counters = counters.reshape(key.shape[0], self.machine.num_counters)
        if self.machine.num_counters:
            shifted = counters + self.offset
            if shifted.size and (shifted.min() < 0 or shifted.max() >= (1 << self.bits)):
                raise OverflowError(f"counter value outside ±{self.offset} cannot be indexed")
            for j in range(counters.shape[1]):
                key = (key << self.bits) | shifted[:, j]
        return key

    def _lookup_keys(self, key: np.ndarray) -> np.ndarray:
        out = np.full(key.shape, -1, dtype=np.int64)
        n = self._sorted_keys.shape[0]
        if n == 0:
            return out
        pos = np.minimum(np.searchsorted(self._sorted_keys, key), n - 1)
        found = self._sorted_keys[pos] == key
        out[found] = self._sorted_ids[pos[found]]
        return out

    def lookup(self, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        """Ids of the given configurations, -1 where unseen."""
        return self._lookup_keys(self.keys(states, counters))

    def _append_rows(self, states: np.ndarray, counters: np.ndarray) -> None:
        m = states.shape[0]
        need = self._n + m
        if need > self._states_buf.shape[0]:
            cap = max(need, 2 * self._states_buf.shape[0])
            sb = np.empty(cap, dtype=np.int64)
            cb = np.empty((cap, self._counters_buf.shape[1]), dtype=np.int64)
            sb[: self._n] = self._states_buf[: self._n]
            cb[: self._n] = self._counters_buf[: self._n]
            self._states_buf, self._counters_buf = sb, cb
        self._states_buf[self._n:need] = states
        self._counters_buf[self._n:need] = counters
        self._n = need

    def add(self, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        """Ids of the given configurations, adding the unseen ones (in first-seen order)."""
        states = np.asarray(states, dtype=np.int64)
        counters = np.asarray(counters, dtype=np.int64).reshape(states.shape[0],
                                                                self.machine.num_counters)
        key = self.keys(states, counters)
        ids = self._lookup_keys(key)
        new = ids < 0
        if new.any():
            new_keys = key[new]
            uniq, first, inverse = np.unique(new_keys, return_index=True, return_inverse=True)
            # ids in first-seen order among the new ones
            rank = np.empty(uniq.shape[0], dtype=np.int64)
            rank[np.argsort(first, kind="stable")] = np.arange(uniq.shape[0])
            start = self._n
            order = np.sort(first)
            self._append_rows(states[new][order], counters[new][order])
            uniq_ids = start + rank
            pos = np.searchsorted(self._sorted_keys, uniq)
            self._sorted_keys = np.insert(self._sorted_keys, pos, uniq)
            self._sorted_ids = np.insert(self._sorted_ids, pos, uniq_ids)
            ids[new] = uniq_ids[inverse.reshape(-1)]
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


DENSE_VISITED_LIMIT = 1 << 27  # cells of the visited bitmap (128 MiB of bools)


class _Visited:
    """The configurations a search has met: a dense bitmap over the ±Γ box when it is small
    enough (one gather per layer), otherwise the growing sorted index."""

    def __init__(self, machine: Machine, gamma: int):
        k = machine.num_counters
        self.k, self.gamma, self.base = k, gamma, 2 * gamma + 1
        self.dense = machine.num_states * self.base**k <= DENSE_VISITED_LIMIT
        if self.dense:
            self.bits = np.zeros(machine.num_states * self.base**k, dtype=bool)
            self.pows = (self.base ** np.arange(k - 1, -1, -1, dtype=np.int64) if k
                         else np.zeros(0, np.int64))
        else:
            self.index = ConfigurationIndex(machine)

    def _key(self, s: np.ndarray, c: np.ndarray) -> np.ndarray:
        k = self.k
        return s * self.base**k + (c + self.gamma) @ self.pows if k else s.copy()

    def add(self, s: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Record (s, c); return the configurations not met before, each once (first-met
        order for the bitmap, id order for the index)."""
        if self.dense:
            key = self._key(s, c)
            fresh = ~self.bits[key]
            _, first = np.unique(key[fresh], return_index=True)
            sel = np.flatnonzero(fresh)[np.sort(first)]
            self.bits[key[sel]] = True
            return s[sel], c[sel]
        before = len(self.index)
        ids = self.index.add(s, c)
        new_ids = np.unique(ids[ids >= before])
        return self.index.states[new_ids], self.index.counters[new_ids]


def reachable(machine: Machine, horizon: int, labels: np.ndarray | None = None,
              max_configs: int = 5_000_000, max_layers: int | None = None,
              progress: Callable[[int, int], None] | None = None) -> Reachable:
    """Exact configurations reachable within `horizon` steps when any label may occur.

    Each BFS layer is one `step_batch` over (frontier × labels), without rewards (so reward
    terms need no features).  Terminal configurations are included but not expanded.  When the
    box of counter values within ±Γ is small enough, visited configurations are a dense bitmap
    (one gather per layer); otherwise the growing sorted index.  Stops early (complete=False)
    past `max_configs`, or at depth `max_layers` with configurations still to expand (a layer
    costs a fixed overhead however thin it is, so long horizons need this bound too).
    `progress(depth, total)` is called after every layer.
    """
    if horizon < 0:
        raise ValueError("the horizon must be non-negative")
    labels = np.arange(machine.num_labels) if labels is None else np.asarray(labels)
    k = machine.num_counters
    u0, c0 = machine.initial()
    # counters move only within the layers actually searched: that bounds the visited box
    depth_limit = horizon if max_layers is None else min(horizon, max_layers)
    visited = _Visited(machine, gamma_bound(machine, max(depth_limit, 1)))
    f_states, f_counters = visited.add(np.array([u0], dtype=np.int64),
                                       np.array([c0], dtype=np.int64).reshape(1, k))
    states_l, counters_l = [f_states], [f_counters]
    depth_l = [np.zeros(1, dtype=np.int64)]
    total, complete = 1, True
    for d in range(1, horizon + 1):
        live = ~machine.terminal[f_states]
        f_states, f_counters = f_states[live], f_counters[live]
        if f_states.size == 0:
            break
        if max_layers is not None and d > max_layers:
            complete = False
            break
        n_lab = labels.size
        ns, nc, _, _ = machine.step_batch(np.repeat(f_states, n_lab),
                                          np.repeat(f_counters, n_lab, axis=0),
                                          np.tile(labels, f_states.size), with_rewards=False)
        f_states, f_counters = visited.add(ns, nc)
        states_l.append(f_states)
        counters_l.append(f_counters)
        depth_l.append(np.full(f_states.shape[0], d, dtype=np.int64))
        total += f_states.shape[0]
        if progress is not None:
            progress(d, total)
        if total > max_configs:
            complete = False
            break
    states = np.concatenate(states_l)
    counters = np.concatenate(counters_l).reshape(states.shape[0], k)
    index = ConfigurationIndex.from_arrays(machine, states, counters)
    return Reachable(states, counters, np.concatenate(depth_l), index, complete)
