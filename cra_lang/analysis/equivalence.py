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

from dataclasses import dataclass

import numpy as np

from cra_lang.machine.configurations import ConfigurationIndex
from cra_lang.machine.machine import Machine


class AlphabetMismatch(ValueError):
    """The two machines do not read the same propositions."""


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


def compare(a: Machine, b: Machine, horizon: int) -> Comparison:
    """Shortest differing trace of length ≤ horizon, or none."""
    if horizon <= 0:
        raise ValueError("the horizon must be a positive number of steps")
    la, lb, notes = _label_map(a, b)
    code_a, code_b, texts = _reward_codes(a, b)
    ia, ib = ConfigurationIndex(a), ConfigurationIndex(b)
    ua, ca = a.initial()
    ub, cb = b.initial()
    ida = ia.add(np.array([ua]), np.array([ca], dtype=np.int64).reshape(1, -1))
    idb = ib.add(np.array([ub]), np.array([cb], dtype=np.int64).reshape(1, -1))
    # per explored pair: ids on both sides, parent pair and label (for the trace)
    pa, pb, parent, plabel = [ida], [idb], [np.array([-1])], [np.array([-1])]
    seen = np.array([0], dtype=np.int64)  # sorted pair keys
    frontier = np.array([0], dtype=np.int64)
    n_pairs = 1
    shift = np.int64(1 << 31)
    n_lab = la.shape[0]
    all_a, all_b = ida, idb
    for step in range(1, horizon + 1):
        fa, fb = all_a[frontier], all_b[frontier]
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
        pos = np.searchsorted(seen, uniq)
        known = (pos < seen.size) & (seen[np.minimum(pos, seen.size - 1)] == uniq)
        new_rows = np.sort(first[~known])
        if new_rows.size == 0:
            break
        ids = np.arange(n_pairs, n_pairs + new_rows.size, dtype=np.int64)
        n_pairs += new_rows.size
        pa.append(na[new_rows])
        pb.append(nb[new_rows])
        parent.append(par[new_rows])
        plabel.append(lab_a[new_rows])
        all_a, all_b = np.concatenate(pa), np.concatenate(pb)
        seen = np.sort(np.concatenate([seen, key[new_rows]]))
        frontier = ids
    return Comparison(None, n_lab, tuple(notes), n_pairs)


def _trace(a: Machine, parent: list, plabel: list, pair: int) -> list[str]:
    par = np.concatenate(parent)
    lab = np.concatenate(plabel)
    out = []
    while pair > 0:
        out.append(a.alphabet.format(int(lab[pair])))
        pair = int(par[pair])
    return out[::-1]
