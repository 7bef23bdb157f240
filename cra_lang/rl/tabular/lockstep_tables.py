"""Building blocks of the lockstep engine: counter-based random streams, label and transition
tables over a union configuration index.

Random numbers are a pure function of (seed, purpose, counter) — a SplitMix64 hash — so a seed
draws the same numbers whether it runs alone or in a batch of a thousand: that is what makes the
engine's results independent of batching by construction.  Transitions of a constant-reward
machine depend only on (configuration, label), so they are computed once per pair with one
`Machine.step_batch` over the misses and then read by a gather, whatever the batch.
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from typing import Any

import numpy as np

from cra_lang.machine.configurations import ConfigurationIndex
from cra_lang.machine.machine import Machine

GOLDEN = np.uint64(0x9E3779B97F4A7C15)
PURPOSE_ACT = 1  # ε-greedy: two uniforms per training step (explore?, action / tie-break)
PURPOSE_EVAL = 2  # greedy evaluation: one uniform per evaluation step (tie-break)
MAX_PROPOSITIONS = 20
RANDOM_BLOCK = 1 << 18  # uniforms precomputed per block (elements), amortising numpy calls
ACT_BLOCK = 1 << 13  # at most this many steps of ε-greedy draws per block (one seed: 8,192)
SMALL_ROWS = 8  # rowmax: fewer rows than this take one `.max` call instead of a column loop


def mix64(z: np.ndarray) -> np.ndarray:
    """The SplitMix64 finaliser (Steele et al. 2014): a bijective, well-mixing uint64 hash."""
    z = np.asarray(z, dtype=np.uint64)
    with np.errstate(over="ignore"):  # uint64 products wrap modulo 2^64 by design
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def stream_keys(seeds: Sequence[int] | np.ndarray, purpose: int) -> np.ndarray:
    """One uint64 key per seed and purpose; streams of different seeds/purposes are unrelated."""
    s = np.asarray(seeds, dtype=np.int64).astype(np.uint64)
    with np.errstate(over="ignore"):
        z = s + np.uint64(purpose) * GOLDEN
    return mix64(mix64(z) ^ np.uint64(0xD1B54A32D192ED03))


def subkeys(keys: np.ndarray, index: np.ndarray | int) -> np.ndarray:
    """Keys of sub-streams (e.g. one per evaluation round, then one per episode)."""
    idx = np.asarray(index, dtype=np.int64).astype(np.uint64)
    with np.errstate(over="ignore"):
        z = idx + GOLDEN
    return mix64(keys ^ mix64(z))


def uniforms(keys: np.ndarray, counters: np.ndarray) -> np.ndarray:
    """U[0, 1) draws, shape (len(keys), len(counters)): element (i, j) depends on keys[i],
    counters[j] only (SplitMix64 with state key + (counter + 1) * golden)."""
    k = np.asarray(keys, dtype=np.uint64)[:, None]
    c = (np.asarray(counters, dtype=np.int64).astype(np.uint64) + np.uint64(1))[None, :]
    with np.errstate(over="ignore"):
        z = mix64(k + c * GOLDEN)
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))


def rowmax(values: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """max over the last axis: a column loop, ~5x faster than .max(-1) for small A and 100+
    rows; below `SMALL_ROWS` rows the single `.max` call is cheaper (measured, numpy 2.4).

    `values` may have any leading shape; `out` (the leading shape) receives the result.
    """
    n = values.shape[-1]
    if n > 8 or n < 2 or values.size < SMALL_ROWS * n:  # few rows: one reduce call is cheaper
        return values.max(axis=-1, out=out)
    out = np.maximum(values[..., 0], values[..., 1], out=out)
    for j in range(2, n):
        np.maximum(out, values[..., j], out=out)
    return out


def _tie_tables(n: int) -> tuple[np.ndarray, np.ndarray]:
    """For every tie bitmask over n columns: its popcount, and its k-th set column [mask, k]."""
    masks = np.arange(1 << n)
    cols = [[j for j in range(n) if (m >> j) & 1] for m in masks.tolist()]
    pop = np.array([len(c) for c in cols], dtype=np.int64)
    kth = np.zeros((1 << n, n), dtype=np.int64)
    for m, c in enumerate(cols):
        kth[m, : len(c)] = c
    return pop, kth


_TIES: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def pick(values: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Row-wise argmax of `values` (N, A), ties broken uniformly by `u` (N,) in [0, 1).

    Of the n tied columns, the k-th (k = floor(u * n), in column order) is chosen; the tie set
    is read as a bitmask and resolved through a small table.
    """
    n_cols = values.shape[1]
    if n_cols > 10:
        ties = values == values.max(axis=1, keepdims=True)
        k = (u * ties.sum(axis=1)).astype(np.int64)
        return np.argmax(np.cumsum(ties, axis=1) > k[:, None], axis=1)
    if n_cols not in _TIES:
        _TIES[n_cols] = (*_tie_tables(n_cols), 1 << np.arange(n_cols, dtype=np.int64))
    pop, kth, pow2 = _TIES[n_cols]
    best = np.maximum.reduce(values, axis=1, keepdims=True) if values.shape[0] < SMALL_ROWS \
        else rowmax(values)[:, None]
    bits = (values == best) @ pow2
    return kth[bits, (u * pop[bits]).astype(np.int64)]


def label_table(machine: Machine, propositions: Sequence[str]) -> np.ndarray:
    """Environment label bitmask -> machine label index (-1 for sets the alphabet rejects).

    Propositions the machine does not declare are dropped, as `LabelReader` does.
    """
    n = len(propositions)
    if n > MAX_PROPOSITIONS:
        raise ValueError(f"the lockstep engine handles at most {MAX_PROPOSITIONS} "
                         f"propositions, the environment reports {n}")
    known = set(machine.propositions)
    table = np.full(1 << n, -1, dtype=np.int64)
    for mask in range(1 << n):
        props = frozenset(p for i, p in enumerate(propositions) if (mask >> i) & 1 and p in known)
        # sets the alphabet rejects (two propositions of an exclusive one) never occur
        with contextlib.suppress(KeyError, ValueError):
            table[mask] = machine.label_index(props)
    return table


class Transitions:
    """(configuration id, label) -> (next id, reward + shaping bonus, next state terminal).

    Ids index `index`, which grows (successors are added) as the table fills; the table is
    computed lazily, one `step_batch` over the missing pairs.  With a potential the stored
    reward includes the bonus γ_s Φ(next) − Φ(current) (Φ of a terminal is 0).
    """

    def __init__(self, machine: Machine, index: ConfigurationIndex, potential: Any = None,
                 shaping_gamma: float = 1.0, *, discount: float | None = None,
                 dtype: Any = np.float64):
        if not machine.is_constant:
            raise ValueError(f"machine {machine.name!r} has reward terms over features; the "
                             f"lockstep engine handles constant rewards only (use the "
                             f"process engine)")
        self.machine, self.index = machine, index
        self.potential, self.shaping_gamma = potential, float(shaping_gamma)
        self.n_labels = machine.num_labels
        self._cap = 0
        self.next_id = np.empty(0, dtype=np.int64)
        self.reward = np.empty(0, dtype=np.float64)
        self.terminal = np.empty(0, dtype=bool)
        self.is_terminal = np.empty(0, dtype=bool)  # per configuration id
        # with a discount, per entry: γ or 0 (terminal next), and the reward in the learner's
        # dtype (`reward` itself for float64) -- what a Q-learning target reads
        self.discount, self.dtype = discount, np.dtype(dtype)
        self.factor = np.empty(0, dtype=self.dtype)
        self.reward_q = self.reward
        self.sync()

    def __len__(self) -> int:
        return len(self.index)

    def sync(self) -> None:
        """Grow the per-pair and per-configuration arrays to cover every id of the index."""
        n = len(self.index)
        if n > self._cap:
            cap = max(n, 2 * self._cap, 16)
            L = self.n_labels
            nid = np.full(cap * L, -1, dtype=np.int64)
            rew = np.zeros(cap * L, dtype=np.float64)
            term = np.zeros(cap * L, dtype=bool)
            nid[: self._cap * L] = self.next_id
            rew[: self._cap * L] = self.reward
            term[: self._cap * L] = self.terminal
            self.next_id, self.reward, self.terminal, self._cap = nid, rew, term, cap
            self._derive(slice(None))
        if self.is_terminal.shape[0] != n:
            self.is_terminal = self.machine.terminal[self.index.states]

    def lookup(self, ids: np.ndarray, labels: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(next ids, rewards, next terminal) of reading `labels` from configurations `ids`."""
        key = ids * self.n_labels + labels
        nid = self.next_ids(key)
        return nid, self.reward[key], self.terminal[key]

    def next_ids(self, key: np.ndarray) -> np.ndarray:
        """Next ids of the entries `key` (configuration id * labels + label), any shape;
        missing entries are computed first (so `reward[key]` etc. are valid after)."""
        nid = self.next_id[key]
        # argmin + item: a few times cheaper than min() on the small arrays of a step
        if nid.size and nid.item(nid.argmin()) < 0:
            self._fill(key[nid < 0])
            nid = self.next_id[key]
        return nid

    def _derive(self, keys: Any) -> None:
        """Refresh `factor` and `reward_q` at `keys` (all: a slice) from `terminal`/`reward`."""
        if self.discount is None:
            return
        if isinstance(keys, slice):
            self.factor = np.where(self.terminal, 0.0, self.discount).astype(self.dtype)
            self.reward_q = self.reward if self.dtype == np.float64 else \
                self.reward.astype(self.dtype)
            return
        self.factor[keys] = np.where(self.terminal[keys], 0.0, self.discount)
        if self.reward_q is not self.reward:
            self.reward_q[keys] = self.reward[keys]

    def _fill(self, keys: np.ndarray) -> None:
        keys = np.unique(keys)
        cids, labels = np.divmod(keys, self.n_labels)
        if labels.size and (labels < 0).any():
            raise ValueError("a label the machine's alphabet rejects reached the engine")
        states = self.index.states[cids]
        counters = self.index.counters[cids]
        ns, nc, r, term = self.machine.step_batch(states, counters, labels)
        nid = self.index.add(ns, nc)
        if self.potential is not None:
            phi = self.potential.phi
            r = r + self.shaping_gamma * np.where(term, 0.0, phi(ns, nc)) - phi(states, counters)
        # -0.0 -> +0.0: lets learners write r + γ·[not terminal]·max Q exactly as
        # r + γ·(0 if terminal else max Q) (the two differ only for r = -0.0); sums of rewards
        # (returns, flux) are unchanged, as x + (-0.0) == x + 0.0 for every x but -0.0
        r = np.asarray(r, dtype=np.float64) + 0.0
        self.sync()
        self.next_id[keys], self.reward[keys], self.terminal[keys] = nid, r, term
        self._derive(keys)


class StepUniforms:
    """`width` U[0,1) per seed for each training step t, counter-based on (seed, t).

    Drawn in blocks of steps (one `uniforms` call per block) so the per-step cost is a slice;
    the values depend only on the seed and t, never on the batch or the block boundaries.
    """

    def __init__(self, keys: np.ndarray, width: int):
        self.keys, self.width, self.S = keys, int(width), int(keys.shape[0])
        self.start, self.block = 0, np.empty((self.S, 0, self.width))

    def at(self, t: int) -> np.ndarray:
        off = t - self.start
        if off < 0 or off >= self.block.shape[1]:
            n = max(1, RANDOM_BLOCK // (self.width * self.S))
            w = self.width
            self.block = uniforms(self.keys, np.arange(w * t, w * (t + n), dtype=np.int64)
                                  ).reshape(self.S, n, w)
            self.start, off = t, 0
        return self.block[:, off]


class ActDraws:
    """ε-greedy's draws of every seed for each training step t, a block of steps at a time.

    Step t reads the two uniforms `StepUniforms(keys, 2).at(t)` gives: u0 < ε(t - 1) says the
    seed explores, floor(u1 · A) is its random action and u1 breaks greedy ties.  Working them
    out for a whole block (the explore flags, the random actions, and whether no, some or
    every seed explores) leaves a step a few row reads instead of five numpy calls and a
    schedule call: one seed pays those per step.  Values depend only on (seed, t).
    """

    NONE, SOME, ALL = 0, 1, 2  # how many seeds explore at a step (`mode`)

    def __init__(self, keys: np.ndarray, n_actions: int, schedule: Any):
        self.keys, self.A, self.schedule = keys, int(n_actions), schedule
        self.S = int(keys.shape[0])
        self.start, self.n = 0, 0

    def at(self, t: int) -> int:
        """The row of step t in the current block (computing the block that holds t first)."""
        j = t - self.start
        if 0 <= j < self.n:
            return j
        S, n = self.S, max(1, min(ACT_BLOCK, RANDOM_BLOCK // (2 * self.S)))
        u = uniforms(self.keys, np.arange(2 * t, 2 * (t + n), dtype=np.int64)).reshape(S, n, 2)
        eps = self.schedule.at(np.arange(t - 1, t - 1 + n, dtype=np.int64))
        self.explore = np.ascontiguousarray((u[:, :, 0] < eps).T)  # [step, seed]
        self.u1 = np.ascontiguousarray(u[:, :, 1].T)
        self.random = (self.u1 * self.A).astype(np.int64)
        count = np.count_nonzero(self.explore, axis=1)
        self.mode = np.where(count == S, self.ALL, np.where(count > 0, self.SOME, self.NONE)
                             ).tolist()
        for rows in (self.explore, self.u1, self.random):  # handed out as views: read-only
            rows.setflags(write=False)
        self.start, self.n = t, n
        return 0


class LockstepMemoryError(MemoryError):
    """A chunk's tables outgrew its memory share while training (the bound was not exact)."""


def memory_text(nbytes: float) -> str:
    """Bytes in the unit that reads best: 6.5 GiB, 820.0 MiB, 21.0 KiB."""
    for unit, shift in (("GiB", 30), ("MiB", 20), ("KiB", 10)):
        if nbytes >= 1 << shift:
            return f"{nbytes / (1 << shift):.1f} {unit}"
    return f"{int(nbytes)} B"


def check_memory(nbytes: int, budget: int | None, n_seeds: int, what: str) -> None:
    """Refuse to allocate `nbytes` for `n_seeds` seeds' tables when over `budget` (None: no cap).

    Counting machines' configuration bounds are loose (OfficeWorldMail: millions reachable, a
    few hundred met), so chunks are planned on the seeds asked for and the tables are checked
    as they grow; a chunk that outgrows its share stops with the largest chunk that would fit.
    """
    if budget is None or nbytes <= budget:
        return
    per_seed = max(nbytes // max(n_seeds, 1), 1)
    fit = int(budget // per_seed)
    grew = (f"the {what} of {n_seeds} seeds grew to {memory_text(nbytes)}, over the "
            f"{memory_text(budget)} memory share of a worker")
    if fit >= 1:  # more workers would not help: each one's share shrinks as its chunk does
        raise LockstepMemoryError(f"{grew}; run at most {fit} seeds per worker (fewer --seeds "
                                  f"per command, then --resume for the rest; or --set "
                                  f"q_dtype=float32, half the memory)")
    raise LockstepMemoryError(
        f"{grew}, and one seed's alone need {memory_text(per_seed)}: fewer --workers (a "
        f"worker's share is half the memory divided by the workers), --set q_dtype=float32 "
        f"(half the memory), or for crm/hrm a smaller emulating RM with --set rm_horizon=N")
