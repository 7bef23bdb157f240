"""Trace equivalence of two machines within a horizon: product BFS over pairs of configurations.

Two machines are equivalent up to H when every label trace of length ≤ H gives the same reward
and the same termination at every step.  The BFS runs over pairs (configuration of A,
configuration of B), one batched table step per layer and side, and stops at the first layer
with a difference, so the trace it reports is a shortest one.  Rewards are compared by value
when constant and by their term text otherwise (a syntactic check: two different texts are
reported as a difference even if the functions happen to agree).  Propositions are matched by
name; exclusivity may differ, and then only the labels both alphabets contain are compared.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cra_lang.machine.configurations import ConfigurationIndex
from cra_lang.machine.machine import Machine


class AlphabetMismatch(ValueError):
    """The two machines do not read the same propositions."""


class SearchLimit(ValueError):
    """The BFS met more configuration pairs than allowed before the horizon, with no difference.

    Unbounded counters make the pair space grow with every layer, so without a bound a long
    horizon runs until memory is gone; stopping says how far the comparison got instead.
    """


DEFAULT_MAX_PAIRS = 2_000_000
PAIR_LIMIT = (1 << 31) - 1  # the largest max_pairs: pair keys pack two ids below 2^31


@dataclass(frozen=True)
class Difference:
    trace: tuple[str, ...]  # label tokens as `cra simulate --trace` takes them
    step: int  # 1-based step at which they differ
    reward: tuple[str, str]
    terminal: tuple[bool, bool]
    state: tuple[str, str]

    def describe(self) -> str:
        what = []
        if self.reward[0] != self.reward[1]:
            what.append(f"reward {self.reward[0]} vs {self.reward[1]}")
        if self.terminal[0] != self.terminal[1]:
            what.append(f"terminal {self.terminal[0]} vs {self.terminal[1]}")
        return (f"differ at step {self.step} ({'; '.join(what)}; states {self.state[0]} vs "
                f"{self.state[1]}) on trace: {' '.join(self.trace)}")


@dataclass(frozen=True)
class Comparison:
    difference: Difference | None
    labels_compared: int
    notes: tuple[str, ...]
    pairs_explored: int


def _label_map(a: Machine, b: Machine) -> tuple[np.ndarray, np.ndarray, list[str]]:
    pa, pb = set(a.propositions), set(b.propositions)
    if pa != pb:
        parts = []
        if pa - pb:
            parts.append(f"only in {a.name}: {', '.join(sorted(pa - pb))}")
        if pb - pa:
            parts.append(f"only in {b.name}: {', '.join(sorted(pb - pa))}")
        raise AlphabetMismatch("the machines read different propositions (" + "; ".join(parts)
                               + ")")
    la, lb, notes = [], [], []
    for i in range(a.num_labels):
        try:
            j = b.alphabet.index(a.alphabet.label(i))
        except ValueError:
            continue
        la.append(i)
        lb.append(j)
    if len(la) < max(a.num_labels, b.num_labels):
        notes.append(f"exclusivity differs: comparing on the {len(la)} labels both alphabets "
                     f"contain ({a.num_labels} in {a.name}, {b.num_labels} in {b.name})")
    return np.array(la, dtype=np.int64), np.array(lb, dtype=np.int64), notes


def _reward_codes(a: Machine, b: Machine) -> tuple[np.ndarray, np.ndarray, list[str]]:
    keys: dict[object, int] = {}
    texts: list[str] = []

    def code(m: Machine) -> np.ndarray:
        out = []
        for r in m.rewards:
            key = ("c", float(r.constant)) if r.is_constant else ("t", r.text)
            if key not in keys:
                keys[key] = len(keys)
                texts.append(f"{r.constant:g}" if r.is_constant else r.text)
            out.append(keys[key])
        return np.array(out, dtype=np.int64)

    return code(a), code(b), texts


def compare(a: Machine, b: Machine, horizon: int, max_pairs: int = DEFAULT_MAX_PAIRS,
            progress: Callable[[int, int], None] | None = None) -> Comparison:
    """Shortest differing trace of length ≤ horizon, or none; SearchLimit past max_pairs.

    `progress(step, pairs)` is called after each layer: a long horizon over an unbounded
    counter is many cheap layers, and a user should see it advance.
    """
    if horizon <= 0:
        raise ValueError("the horizon must be a positive number of steps")
    if not 0 < max_pairs <= PAIR_LIMIT:
        raise ValueError(f"the pair limit must be in [1, {PAIR_LIMIT:,}]")
    la, lb, notes = _label_map(a, b)
    code_a, code_b, texts = _reward_codes(a, b)
    ia, ib = ConfigurationIndex(a), ConfigurationIndex(b)
    ua, ca = a.initial()
    ub, cb = b.initial()
    ida = ia.add(np.array([ua]), np.array([ca], dtype=np.int64).reshape(1, -1))
    idb = ib.add(np.array([ub]), np.array([cb], dtype=np.int64).reshape(1, -1))
    # per explored pair, in id order: parent pair and label (for the trace)
    parent, plabel = [np.array([-1])], [np.array([-1])]
    seen = _KeySet(np.array([0], dtype=np.int64))
    frontier = np.array([0], dtype=np.int64)  # pair ids of the last layer
    fa, fb = ida, idb  # their configuration ids on each side
    n_pairs = 1
    shift = np.int64(PAIR_LIMIT + 1)
    n_lab = la.shape[0]
    for step in range(1, horizon + 1):
        live = ~(a.terminal[ia.states[fa]] & b.terminal[ib.states[fb]])
        frontier, fa, fb = frontier[live], fa[live], fb[live]
        if frontier.size == 0:
            break
        sa = np.repeat(ia.states[fa], n_lab)
        sb = np.repeat(ib.states[fb], n_lab)
        cA = np.repeat(ia.counters[fa], n_lab, axis=0)
        cB = np.repeat(ib.counters[fb], n_lab, axis=0)
        lab_a, lab_b = np.tile(la, frontier.size), np.tile(lb, frontier.size)
        nsa, nca, ra = a.table_step(sa, cA, lab_a)
        nsb, ncb, rb = b.table_step(sb, cB, lab_b)
        ta, tb = a.terminal[nsa], b.terminal[nsb]
        bad = (code_a[ra] != code_b[rb]) | (ta != tb)
        par = np.repeat(frontier, n_lab)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            trace = [*_trace(a, parent, plabel, int(par[i])), a.alphabet.format(int(lab_a[i]))]
            diff = Difference(tuple(trace), step, (texts[code_a[ra[i]]], texts[code_b[rb[i]]]),
                              (bool(ta[i]), bool(tb[i])),
                              (a.states[int(nsa[i])], b.states[int(nsb[i])]))
            return Comparison(diff, n_lab, tuple(notes), n_pairs)
        na, nb = ia.add(nsa, nca), ib.add(nsb, ncb)
        key = na * shift + nb
        uniq, first = np.unique(key, return_index=True)
        new_rows = np.sort(first[~seen.contains(uniq)])
        if new_rows.size == 0:
            break
        if n_pairs + new_rows.size > max_pairs:
            raise SearchLimit(f"no difference on traces of length < {step}, but step {step} "
                              f"would take the comparison past {max_pairs:,} configuration "
                              f"pairs (of a horizon of {horizon:,})")
        frontier = np.arange(n_pairs, n_pairs + new_rows.size, dtype=np.int64)
        n_pairs += new_rows.size
        fa, fb = na[new_rows], nb[new_rows]
        parent.append(par[new_rows])
        plabel.append(lab_a[new_rows])
        seen.add(np.sort(key[new_rows]))
        if progress is not None:
            progress(step, n_pairs)
    return Comparison(None, n_lab, tuple(notes), n_pairs)


class _KeySet:
    """Sorted int64 keys kept as runs of halving size, merged like a binary counter.

    A layer's membership test and insert then cost O(new · log n) rather than the O(n) of one
    sorted array re-sorted per layer, which made long horizons over an unbounded counter (a
    few new pairs per layer, many layers) quadratic.
    """

    def __init__(self, keys: np.ndarray) -> None:
        self.runs = [keys]

    def contains(self, keys: np.ndarray) -> np.ndarray:
        found = np.zeros(keys.shape, dtype=bool)
        for run in self.runs:
            pos = np.minimum(np.searchsorted(run, keys), run.size - 1)
            found |= run[pos] == keys
        return found

    def add(self, keys: np.ndarray) -> None:
        """Add sorted keys none of which is present."""
        if keys.size == 0:
            return
        run = keys
        while self.runs and self.runs[-1].size <= run.size:
            run = np.sort(np.concatenate([self.runs.pop(), run]), kind="mergesort")
        self.runs.append(run)


def _trace(a: Machine, parent: list, plabel: list, pair: int) -> list[str]:
    par = np.concatenate(parent)
    lab = np.concatenate(plabel)
    out = []
    while pair > 0:
        out.append(a.alphabet.format(int(lab[pair])))
        pair = int(par[pair])
    return out[::-1]
