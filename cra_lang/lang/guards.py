"""Guards evaluated over the whole input space at once.

A guard is the thesis's pair (φ, ω) written as one formula.  Evaluating it for every label of
the alphabet and every zero-test pattern gives a boolean matrix [label, pattern]; the checks use
it to find overlaps and gaps with witnesses, and lowering uses it to fill the machine's tables.
Pattern bit i is 1 when counter i is non-zero (the thesis's Z(c)_i).
"""

from __future__ import annotations

import numpy as np

from cra_lang.lang import ir
from cra_lang.lang.alphabet import Alphabet

MAX_COUNTERS = 16


def pattern_bits(k: int) -> np.ndarray:
    """Boolean matrix [pattern, counter]: True where the counter is non-zero."""
    pats = np.arange(1 << k, dtype=np.int64)[:, None]
    return ((pats >> np.arange(k, dtype=np.int64)[None, :]) & 1).astype(bool)


class GuardSpace:
    """The input space (Σ × {0,1}^k) of one spec, and guard evaluation over it."""

    def __init__(self, alphabet: Alphabet, counters: tuple[str, ...]):
        self.alphabet = alphabet
        self.counters = counters
        self.prop_index = {p: i for i, p in enumerate(alphabet.propositions)}
        self.counter_index = {c: i for i, c in enumerate(counters)}
        self.label_bits = alphabet.bits()  # [L, P]
        self.zero_bits = pattern_bits(len(counters))  # [Z, k]
        self.shape = (self.label_bits.shape[0], self.zero_bits.shape[0])

    def eval(self, g: ir.Guard | None) -> np.ndarray:
        """Boolean [L, Z]; `None` (otherwise) is evaluated as true."""
        if g is None:
            return np.ones(self.shape, dtype=bool)
        return np.broadcast_to(ir.fold(g, ir.children, self._node), self.shape)

    def _node(self, g: ir.Guard, parts: list[np.ndarray]) -> np.ndarray:
        """One node from its children's values (`ir.fold` walks the tree without recursion)."""
        if isinstance(g, ir.GConst):
            return np.full((1, 1), g.value)
        if isinstance(g, ir.GProp):
            return self.label_bits[:, self.prop_index[g.name]][:, None]
        if isinstance(g, ir.GZero):
            nonzero = self.zero_bits[:, self.counter_index[g.counter]][None, :]
            return ~nonzero if g.is_zero else nonzero
        if isinstance(g, ir.GNot):
            return ~parts[0]
        if isinstance(g, ir.GAnd):
            return np.logical_and.reduce(np.broadcast_arrays(*parts))
        return np.logical_or.reduce(np.broadcast_arrays(*parts))

    def describe(self, label: int, pattern: int) -> str:
        """Witness text: 'label {A, B} with n != 0, m == 0'."""
        props = self.alphabet.label(label)
        ordered = [p for p in self.alphabet.propositions if p in props]
        text = "label {" + ", ".join(ordered) + "}"
        if self.counters:
            tests = [f"{c} {'!=' if pattern >> i & 1 else '=='} 0"
                     for i, c in enumerate(self.counters)]
            text += " with " + ", ".join(tests)
        return text
