"""The emulating reward machine of a CRA within a horizon (Bester 2024, Theorem 5).

The RM's states are the CRA configurations <u, c> reachable within H steps (the exact set from
`cra_lang.machine.configurations.reachable`, not the full product (U ∪ F) × {0..Γ}^k of the
proof), and its transition on σ from <u, c> is the CRA's step.  Tables are filled with one
vectorised `Machine.table_step` per label over each chunk of configurations, and successors are
mapped to RM state ids by direct addressing (small counter boxes) or `ConfigurationIndex.lookup`.

The horizon boundary.  A configuration first reached at depth d < H has all its successors in
the set (BFS expanded it).  A configuration first reached only at depth H was not expanded, and
some of its successors may lie outside the set.  Those transitions are *cut*: they become
self-loops that keep the CRA's reward.  Within H steps the cut transitions never fire (a trace
of length ≤ H takes its last transition from a configuration of depth ≤ H - 1), so the RM and the
CRA agree on every reward and termination of every trace of length ≤ H; beyond H they may not.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from cra_lang.lang.rewards import Const, Reward
from cra_lang.machine.configurations import ConfigurationIndex, Reachable, gamma_bound, reachable
from cra_lang.machine.machine import KIND_ACCEPT, KIND_NORMAL, KIND_REJECT, Machine, Rule

DEFAULT_MAX_STATES = 2_000_000
CHUNK_ROWS = 1 << 21  # (configuration, label) rows per vectorised block: bounds peak memory
_KINDS = np.array([KIND_NORMAL, KIND_ACCEPT, KIND_REJECT])


class TooLarge(Exception):
    """Materialisation would exceed the state budget; only analytic counts are available."""


# ---------------------------------------------------------------------------- closed forms
def states_formula(machine: Machine, horizon: int) -> int:
    """Theorem 6: |U ∪ F| · (Γ + 1)^k, as an exact Python int (it can be astronomically big)."""
    return machine.num_states * (gamma_bound(machine, horizon) + 1) ** machine.num_counters


def transitions_formula(machine: Machine, horizon: int) -> int:
    """Theorem 7: |U| · (Γ + 1)^k · |Σ| (U the non-terminal states)."""
    n_u = int((~machine.terminal).sum())
    return n_u * (gamma_bound(machine, horizon) + 1) ** machine.num_counters * machine.num_labels


def cra_transitions(machine: Machine) -> int:
    """Theorem 7's count for the CRA itself: |dom δ_u| = |U| · 2^k · |Σ|."""
    return int((~machine.terminal).sum()) * (1 << machine.num_counters) * machine.num_labels


# ---------------------------------------------------------------------------- names
def _counter_text(v: int) -> str:
    return str(v) if v >= 0 else f"m{-v}"


class ConfigNames(Sequence[str]):
    """State names `u__c1_c2` of an emulating RM, made on demand (10^6 strings cost seconds)."""

    def __init__(self, names: Sequence[str], states: np.ndarray, counters: np.ndarray):
        self._names, self._states, self._counters = names, states, counters

    def __len__(self) -> int:
        return int(self._states.shape[0])

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        base = self._names[int(self._states[i])]
        if self._counters.shape[1] == 0:
            return base
        return base + "__" + "_".join(_counter_text(int(c)) for c in self._counters[i])

    def __iter__(self) -> Iterator[str]:
        return (self[i] for i in range(len(self)))

    def index(self, name: str, *args) -> int:  # type: ignore[override]
        for i, n in enumerate(self):
            if n == name:
                return i
        raise ValueError(f"unknown state {name!r}")


# ---------------------------------------------------------------------------- the RM
@dataclass(frozen=True, eq=False)
class EmulatingRM:
    """A materialised emulating RM: RM state i is configuration (states[i], counters[i])."""

    cra: Machine
    horizon: int
    gamma: int
    states: np.ndarray  # (N,) CRA state of each RM state
    counters: np.ndarray  # (N, k)
    depth: np.ndarray  # (N,) first BFS depth
    index: ConfigurationIndex
    next_state: np.ndarray  # (N, L) RM state ids
    reward_id: np.ndarray  # (N, L) indices into cra.rewards
    cut: np.ndarray  # (N, L) True where the successor lies beyond the horizon (self-loop)

    @property
    def num_states(self) -> int:
        return int(self.states.shape[0])

    @cached_property
    def terminal(self) -> np.ndarray:
        return self.cra.terminal[self.states]

    @property
    def num_transitions(self) -> int:
        """|dom δ_u^r| over the materialised states: non-terminal RM states × |Σ| (Theorem 7)."""
        return int((~self.terminal).sum()) * self.cra.num_labels

    @cached_property
    def groups(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Rules as written: one per (source, target, reward) of a non-terminal source.

        Returns (group of each (source, label) row of the non-terminal sources, and per group:
        source, target, reward id), in source order; vectorised with one lexsort.
        """
        live = np.flatnonzero(~self.terminal)
        n_l = self.cra.num_labels
        src = np.repeat(live, n_l)
        dst = self.next_state[live].reshape(-1)
        rid = self.reward_id[live].reshape(-1)
        order = np.lexsort((rid, dst, src))
        s, d, r = src[order], dst[order], rid[order]
        new = np.ones(s.shape[0], dtype=bool)
        new[1:] = (s[1:] != s[:-1]) | (d[1:] != d[:-1]) | (r[1:] != r[:-1])
        gid_sorted = np.cumsum(new) - 1
        gid = np.empty_like(gid_sorted)
        gid[order] = gid_sorted
        return gid, s[new], d[new], r[new]

    @property
    def num_rules(self) -> int:
        return int(self.groups[1].shape[0])

    @cached_property
    def num_edges(self) -> int:
        """Distinct (source, target) pairs of non-terminal sources: edges of the RM graph."""
        _, s, d, _ = self.groups
        if s.size == 0:
            return 0
        new = np.ones(s.shape[0], dtype=bool)
        new[1:] = (s[1:] != s[:-1]) | (d[1:] != d[:-1])
        return int(new.sum())

    def names(self) -> ConfigNames:
        return ConfigNames(self.cra.states, self.states, self.counters)

    def kinds(self) -> tuple[str, ...]:
        kind_code = np.zeros(self.num_states, dtype=np.int64)
        kind_code[self.cra.accepting[self.states]] = 1
        kind_code[self.cra.rejecting[self.states]] = 2
        return tuple(_KINDS[kind_code].tolist())

    def machine(self, rules: bool = False) -> Machine:
        """The RM as a counter-free `Machine` (k = 0 tables).

        `rules=True` also writes one `Rule` per (source, target, reward) with its labels as a
        guard (the largest group of each source as `otherwise`): emitters need it, but it is a
        Python loop over rules, so it is left out by default.
        """
        n, n_l = self.next_state.shape
        rule_objs: tuple[Rule, ...] = ()
        rule_id = np.full((n, n_l, 1), -1, dtype=np.int64)
        if rules:
            rule_objs, rid = self._rules()
            rule_id[~self.terminal] = rid.reshape(-1, n_l, 1)
        return Machine(
            name=f"{self.cra.name}_rm_h{self.horizon}",
            alphabet=self.cra.alphabet,
            counters=(),
            initial_counters=np.zeros(0, dtype=np.int64),
            states=self.names(),  # type: ignore[arg-type]
            kinds=self.kinds(),
            start=0,
            next_state=self.next_state.reshape(n, n_l, 1),
            delta=np.zeros((n, n_l, 1, 0), dtype=np.int64),
            reward_id=self.reward_id.reshape(n, n_l, 1),
            rule_id=rule_id,
            rewards=self.cra.rewards,
            rules=rule_objs,
            horizon=self.horizon,
            features=self.cra.features,
            continuing=self.cra.continuing,
            success_return=self.cra.success_return,
        )

    def _rules(self) -> tuple[tuple[Rule, ...], np.ndarray]:
        gid, src, dst, rid = self.groups
        n_l = self.cra.num_labels
        labels_of = np.argsort(gid, kind="stable") % n_l  # rows are (source, label) in order
        bounds = np.searchsorted(np.sort(gid), np.arange(src.shape[0] + 1))
        sizes = np.diff(bounds)
        # the largest group of each source becomes `otherwise` (ties: the first)
        order = np.lexsort((-sizes, src))
        first_of_src = np.ones(order.shape[0], dtype=bool)
        first_of_src[1:] = src[order][1:] != src[order][:-1]
        is_default = np.zeros(src.shape[0], dtype=bool)
        is_default[order[first_of_src]] = True
        rules = []
        for g in range(src.shape[0]):
            guard = "otherwise" if is_default[g] else label_guard(
                self.cra, labels_of[bounds[g]:bounds[g + 1]].tolist())
            rules.append(Rule(int(src[g]), int(dst[g]), guard, (), int(rid[g])))
        # Machine order: guarded rules first, then `otherwise` (as `lower` orders them)
        perm = np.concatenate([np.flatnonzero(~is_default), np.flatnonzero(is_default)])
        new_pos = np.empty_like(perm)
        new_pos[perm] = np.arange(perm.shape[0])
        return tuple(rules[i] for i in perm), new_pos[gid]


def label_guard(machine: Machine, labels: Sequence[int]) -> str:
    """A `.cra` guard that holds on exactly these labels of the machine's alphabet."""
    alpha = machine.alphabet
    if len(labels) == alpha.size:
        return "true"
    terms = [_label_formula(machine, int(lab)) for lab in labels]
    if len(terms) == 1:
        return terms[0]
    return " or ".join(f"({t})" if " and " in t else t for t in terms)


def _label_formula(machine: Machine, label: int) -> str:
    alpha = machine.alphabet
    props = alpha.propositions
    held = alpha.label(label)
    if alpha.exclusive:
        if held:
            return next(iter(held))
        return f"not {props[0]}" if len(props) == 1 else "not (" + " or ".join(props) + ")"
    return " and ".join(p if p in held else f"not {p}" for p in props) or "true"


def constant_zero_id(machine: Machine) -> int:
    for i, r in enumerate(machine.rewards):
        if r.is_constant and r.constant == 0.0:
            return i
    raise ValueError("machine has no zero reward")


def emulate(machine: Machine, horizon: int, max_states: int = DEFAULT_MAX_STATES) -> EmulatingRM:
    """Materialise the emulating RM of `machine` over its configurations reachable within H.

    Raises `TooLarge` when more than `max_states` configurations are reachable (the BFS stops
    there, so memory stays bounded) and ValueError for a bad horizon.
    """
    gamma_bound(machine, horizon)  # validates the horizon before any work
    reach = reachable(machine, horizon, max_configs=max_states)
    if not reach.complete or len(reach) > max_states:
        raise TooLarge(f"more than {max_states:,} configurations are reachable within "
                       f"{horizon} steps")
    return materialise(machine, horizon, reach)


def materialise(machine: Machine, horizon: int, reach: Reachable) -> EmulatingRM:
    """Fill the RM tables over a reachable set: per label one table lookup over all configs."""
    n, n_l = len(reach), machine.num_labels
    # label-major while filling (contiguous writes), transposed to (N, L) at the end
    next_state = np.empty((n_l, n), dtype=np.int64)
    reward_id = np.empty((n_l, n), dtype=np.int64)
    cut = np.zeros((n_l, n), dtype=bool)
    dense = _DenseLookup.build(machine, reach)
    lookup = dense or reach.index.lookup
    # with the dense box, a successor's address is a per-cell offset plus a per-config base
    cell = dense.cell_offsets(machine) if dense is not None else None
    rid_flat = machine.reward_id.reshape(-1)
    per_chunk = max(1, CHUNK_ROWS // max(n_l, 1))
    for lo in range(0, n, per_chunk):  # chunks bound the temporaries; labels are few
        hi = min(n, lo + per_chunk)
        s, c = reach.states[lo:hi], reach.counters[lo:hi]
        z = machine.zero_pattern(c)
        own = np.arange(lo, hi, dtype=np.int64)
        base = dense.base(c) if dense is not None else None
        for lab in range(n_l):
            if cell is not None:
                idx = machine.cell(s, lab, z)
                ids = dense.table[cell[idx] + base]
                rid = rid_flat[idx]
            else:
                ns, nc, rid = machine.table_step(s, c, lab, z)
                ids = lookup(ns, nc)
            outside = ids < 0
            if outside.any():
                ids = np.where(outside, own, ids)
                cut[lab, lo:hi] = outside
            next_state[lab, lo:hi] = ids
            reward_id[lab, lo:hi] = rid
    return EmulatingRM(machine, horizon, gamma_bound(machine, horizon), reach.states,
                       reach.counters, reach.depth, reach.index, np.ascontiguousarray(
                           next_state.T), np.ascontiguousarray(reward_id.T),
                       np.ascontiguousarray(cut.T))


@dataclass(frozen=True)
class _DenseLookup:
    """Configuration -> id by direct addressing over the box spanned by the reachable counters.

    Several times faster than the index's sorted search; used when the box is small (at most
    `factor` cells per configuration), else the `ConfigurationIndex` lookup is used.
    """

    low: np.ndarray
    size: np.ndarray
    table: np.ndarray

    @staticmethod
    def build(machine: Machine, reach: Reachable, factor: int = 16) -> _DenseLookup | None:
        """The box is padded by the largest |increment|, so every successor's address is in it."""
        n = len(reach)
        pad = int(np.abs(machine.delta).max()) if machine.delta.size else 0
        if machine.num_counters == 0:
            low = np.zeros(0, dtype=np.int64)
            size = np.zeros(0, dtype=np.int64)
        else:
            low = reach.counters.min(axis=0) - pad
            size = reach.counters.max(axis=0) + pad - low + 1
        cells = machine.num_states * int(np.prod(size, dtype=object))
        if cells > factor * n + 1024:
            return None
        table = np.full(cells, -1, dtype=np.int32 if n < 2**31 else np.int64)
        lk = _DenseLookup(low, size, table)
        table[lk._flat(reach.states, reach.counters)[0]] = np.arange(n, dtype=table.dtype)
        return lk

    @property
    def strides(self) -> np.ndarray:
        k = self.size.shape[0]
        return np.array([int(np.prod(self.size[j + 1:])) for j in range(k)], dtype=np.int64)

    def base(self, counters: np.ndarray) -> np.ndarray:
        """Σ_j (c_j - low_j) · stride_j per configuration."""
        out = np.zeros(counters.shape[0], dtype=np.int64)
        for j, st in enumerate(self.strides):
            out += (counters[:, j] - self.low[j]) * st
        return out

    def cell_offsets(self, machine: Machine) -> np.ndarray:
        """Per table cell (u, σ, z): next state · box size + Σ_j δ_j · stride_j."""
        box = int(np.prod(self.size)) if self.size.size else 1
        off = machine.next_state.reshape(-1) * box
        k = machine.num_counters
        d = machine.delta.reshape(-1, k) if k else None
        for j, st in enumerate(self.strides):
            off = off + d[:, j] * st
        return off

    def _flat(self, states: np.ndarray, counters: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        flat = states.astype(np.int64, copy=True)
        ok = np.ones(flat.shape[0], dtype=bool)
        for j in range(self.low.shape[0]):
            off = counters[:, j] - self.low[j]
            ok &= (off >= 0) & (off < self.size[j])
            flat = flat * self.size[j] + off
        return np.where(ok, flat, 0), ok

    def __call__(self, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        flat, ok = self._flat(states, counters)
        return np.where(ok, self.table[flat], -1)


def const_reward(value: float) -> Reward:
    """A constant reward function f_p (Definition 4's penalty, for example)."""
    v = float(value)
    text = str(int(v)) if v.is_integer() and abs(v) < 1e15 else repr(v)
    return Reward(Const(v), v, v, text)
