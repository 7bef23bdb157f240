"""Guards over the input space Σ × {0,1}^k: dense matrices for lowering, BDDs for the checks.

A guard is the thesis's pair (φ, ω) written as one formula.  Lowering needs it as a boolean
matrix [label, pattern] to fill the machine's tables (`GuardSpace`, only ever built within the
table budget).  The checks only need emptiness, a witness and a count, which `StateSpace`
answers symbolically, so `cra check` never enumerates Σ × {0,1}^k.  Pattern bit i is 1 when
counter i is non-zero (the thesis's Z(c)_i).  Both walk guard trees with an explicit stack, so
a formula of any length or depth is evaluated without recursion.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, TypeVar

from cra_lang.lang import ir
from cra_lang.lang.alphabet import Alphabet
from cra_lang.lang.bdd import BDD, FALSE, TRUE
from cra_lang.lang.lazy import lazy_import

np = lazy_import("numpy", globals())  # `cra check` needs no numpy (lang/lazy.py)

if TYPE_CHECKING:
    import numpy as np

MAX_COUNTERS = 16
# The compiled machine's tables ([state, label, pattern] for the next state, the k counter
# increments, the reward id and the rule id, all int64, plus the lowering's coverage mask)
# are built only when they fit this budget; past it `cra check` reports a located error.
TABLE_BUDGET_BYTES = 256 * 1024 * 1024

T = TypeVar("T")


def table_bytes(n_states: int, n_labels: int, n_counters: int) -> int:
    """Bytes of the tables `lower` allocates for a machine of this shape."""
    cells = n_states * n_labels * (1 << n_counters)
    return cells * (8 * (3 + n_counters) + 1)


def fold_guard(g: ir.Guard, leaf: Callable[[ir.Guard], T], neg: Callable[[T], T],
               conj: Callable[[T, T], T], disj: Callable[[T, T], T]) -> T:
    """Evaluate a guard tree bottom-up (`ir.fold`: an explicit stack, no recursion limit)."""

    def combine(node: ir.Guard, args: list[T]) -> T:
        if isinstance(node, (ir.GConst, ir.GProp, ir.GZero)):
            return leaf(node)
        if isinstance(node, ir.GNot):
            return neg(args[0])
        return functools.reduce(conj if isinstance(node, ir.GAnd) else disj, args)

    return ir.fold(g, ir.children, combine)


GuardKey = tuple
"""A guard's structure as a flat tuple (see `guard_key`): equal keys, equal formulas."""

_LEAF_KEYS: dict[type, Callable[[ir.Guard], tuple]] = {
    ir.GProp: lambda g: ("p", g.name),  # type: ignore[attr-defined]
    ir.GZero: lambda g: ("z", g.counter, g.is_zero),  # type: ignore[attr-defined]
    ir.GConst: lambda g: ("c", g.value),  # type: ignore[attr-defined]
}


def guard_key(g: ir.Guard) -> GuardKey | None:
    """The structure of a guard, locations left out, as one flat tuple: its nodes in pre-order,
    a connective with its number of arguments, so the tuple determines the tree.  Flat, so
    hashing it needs no recursion however deep the guard; equal keys are the same formula,
    which is what lets a state space evaluate a repeated guard once (`StateSpace.guard`).
    None for a node of another class (a subclass: no key, no memo)."""
    leaf = _LEAF_KEYS.get(g.__class__)
    if leaf is not None:  # most guards: one atom
        return (leaf(g),)
    out: list = []
    stack = [g]
    while stack:
        node = stack.pop()
        cls = node.__class__
        leaf = _LEAF_KEYS.get(cls)
        if leaf is not None:
            out.append(leaf(node))
        elif cls is ir.GNot:
            out.append(("not",))
            stack.append(node.arg)  # type: ignore[attr-defined]
        elif cls is ir.GAnd or cls is ir.GOr:
            args = node.args  # type: ignore[attr-defined]
            out.append(("and" if cls is ir.GAnd else "or", len(args)))
            stack.extend(reversed(args))
        else:
            return None
    return tuple(out)


def guard_atoms(g: ir.Guard | None) -> Iterable[ir.Guard]:
    """The propositions, zero tests and constants of a guard (`ir.walk`: no recursion)."""
    return [] if g is None else [n for n in ir.walk(g) if not ir.children(n)]


def pattern_bits(k: int) -> np.ndarray:
    """Boolean matrix [pattern, counter]: True where the counter is non-zero."""
    pats = np.arange(1 << k, dtype=np.int64)[:, None]
    return ((pats >> np.arange(k, dtype=np.int64)[None, :]) & 1).astype(bool)


def describe_input(alphabet: Alphabet, counters: tuple[str, ...], label: int,
                   pattern: int) -> str:
    """Witness text: 'label {A, B} with n != 0, m == 0'."""
    props = alphabet.label(label)
    ordered = [p for p in alphabet.propositions if p in props]
    text = "label {" + ", ".join(ordered) + "}"
    if counters:
        tests = [f"{c} {'!=' if pattern >> i & 1 else '=='} 0" for i, c in enumerate(counters)]
        text += " with " + ", ".join(tests)
    return text


class GuardSpace:
    """The dense input space (Σ × {0,1}^k) of one spec, for filling tables within budget."""

    def __init__(self, alphabet: Alphabet, counters: tuple[str, ...]):
        self.alphabet = alphabet
        self.counters = counters
        self.prop_index = {p: i for i, p in enumerate(alphabet.propositions)}
        self.counter_index = {c: i for i, c in enumerate(counters)}
        self.zero_bits = pattern_bits(len(counters))  # [Z, k]
        self.shape = (alphabet.size, self.zero_bits.shape[0])
        self._labels = np.arange(alphabet.size, dtype=np.int64)

    def prop_column(self, name: str) -> np.ndarray:
        """Boolean [L, 1]: labels in which the proposition holds (no [L, P] matrix)."""
        i = self.prop_index[name]
        if self.alphabet.exclusive:
            return (self._labels == i + 1)[:, None]
        return ((self._labels >> i) & 1).astype(bool)[:, None]

    def eval(self, g: ir.Guard | None) -> np.ndarray:
        """Boolean [L, Z]; `None` (otherwise) is evaluated as true."""
        if g is None:
            return np.ones(self.shape, dtype=bool)
        m = fold_guard(g, self._leaf, np.logical_not, np.logical_and, np.logical_or)
        return np.broadcast_to(m, self.shape)

    def eval_exclusive(self, g: ir.Guard) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exclusive alphabets: (labels, rows, rest) with the guard's value [Z] on every label.

        `rows[i]` is the value on label `labels[i]`, one per proposition the guard mentions;
        `rest` is the value on every other label (they all read as ∅ here).  Costs
        O(|g| · |mentioned| · Z) instead of O(|g| · |Σ| · Z).
        """
        mentioned = sorted({self.prop_index[a.name] for a in guard_atoms(g)
                            if isinstance(a, ir.GProp)})
        where = {p: j + 1 for j, p in enumerate(mentioned)}
        n_cls = len(mentioned) + 1

        def leaf(a: ir.Guard) -> np.ndarray:
            if isinstance(a, ir.GProp):
                col = np.zeros((n_cls, 1), dtype=bool)
                col[where[self.prop_index[a.name]]] = True
                return col
            return self._leaf(a)

        m = fold_guard(g, leaf, np.logical_not, np.logical_and, np.logical_or)
        m = np.broadcast_to(m, (n_cls, self.shape[1]))
        return np.array(mentioned, dtype=np.int64) + 1, m[1:], m[0]

    def _leaf(self, g: ir.Guard) -> np.ndarray:
        if isinstance(g, ir.GConst):
            return np.full((1, 1), g.value)
        if isinstance(g, ir.GProp):
            return self.prop_column(g.name)
        nonzero = self.zero_bits[:, self.counter_index[g.counter]][None, :]  # type: ignore[union-attr]
        return ~nonzero if g.is_zero else nonzero  # type: ignore[union-attr]

    def describe(self, label: int, pattern: int) -> str:
        return describe_input(self.alphabet, self.counters, label, pattern)


class SymbolicSpace:
    """BDD variables for one spec's inputs; `state(guards)` gives the space one state reads.

    Levels are ordered so that the smallest BDD model is the smallest (label, pattern) pair in
    the order the dense matrices use (label index first, then pattern): label bits most
    significant first, then counter bits from the last counter to the first.  With
    `exclusive` propositions a state's guards only tell apart the propositions they mention,
    so a label is coded as its class among those (0 = none of them: ∅ and every other label).
    """

    def __init__(self, alphabet: Alphabet, counters: tuple[str, ...]):
        self.alphabet = alphabet
        self.counters = counters
        n, k = len(alphabet.propositions), len(counters)
        self.label_levels = n.bit_length() if alphabet.exclusive else n
        self.bdd = BDD(self.label_levels + k)
        self.total = alphabet.size << k  # |Σ × {0,1}^k|
        self.prop_index = {p: i for i, p in enumerate(alphabet.propositions)}
        self.counter_index = {c: i for i, c in enumerate(counters)}
        self._cubes: dict[int, int] = {}
        self._domains: dict[int, int] = {}
        self._views: dict[tuple[int, ...], StateSpace] = {}

    def code_cube(self, code: int) -> int:
        """Exclusive labels: the BDD of 'the label's class is `code`' (cached)."""
        u = self._cubes.get(code)
        if u is None:
            lb = self.label_levels
            u = self._cubes[code] = self.bdd.cube(
                {lv: bool(code >> (lb - 1 - lv) & 1) for lv in range(lb)})
        return u

    def code_at_most(self, m: int) -> int:
        """Exclusive labels: the BDD of 'class <= m', the classes of a state with m names."""
        r = self._domains.get(m)
        if r is None:
            lb, r = self.label_levels, TRUE
            for lv in range(lb - 1, -1, -1):
                one = m >> (lb - 1 - lv) & 1  # m's bit: x's 0 here is below m, x's 1 above
                r = self.bdd.node(lv, TRUE, r) if one else self.bdd.node(lv, r, FALSE)
            self._domains[m] = r
        return r

    def at_most_one(self) -> int:
        """Non-exclusive labels: the BDD of 'at most one proposition holds' (the labels an
        `exclusive` declaration would leave), built bottom-up over the label levels."""
        none = most_one = TRUE
        for lv in range(self.label_levels - 1, -1, -1):
            none, most_one = self.bdd.node(lv, none, FALSE), self.bdd.node(lv, most_one, none)
        return most_one

    def counter_level(self, counter: str) -> int:
        return self.label_levels + len(self.counters) - 1 - self.counter_index[counter]

    def state(self, guards: Iterable[ir.Guard]) -> StateSpace:
        """The space of one state, given its explicit guards (they fix its label classes).

        A state space depends only on the propositions the guards mention (exclusive
        alphabets; nothing otherwise), so states that mention the same ones share one, and
        with it its memo of evaluated guards."""
        mentioned: set[int] = set()
        if self.alphabet.exclusive:
            index = self.prop_index
            for g in guards:
                if g.__class__ is ir.GProp:
                    mentioned.add(index[g.name])  # type: ignore[attr-defined]
                else:
                    mentioned.update(index[a.name] for a in guard_atoms(g)
                                     if isinstance(a, ir.GProp))
        key = tuple(sorted(mentioned))
        view = self._views.get(key)
        if view is None:
            view = self._views[key] = StateSpace(self, list(key))
        return view


class StateSpace:
    """The inputs one state reads, as BDDs: guards, emptiness, witness and exact counts."""

    def __init__(self, space: SymbolicSpace, mentioned: list[int]):
        self.space = space
        self.bdd = space.bdd
        alphabet = space.alphabet
        self.n_props = len(alphabet.propositions)
        self.k = len(space.counters)
        self.total = space.total
        self.mentioned = mentioned  # exclusive only: class j >= 1 is proposition mentioned[j-1]
        self.class_of = {p: j + 1 for j, p in enumerate(mentioned)}
        if alphabet.exclusive:
            self.domain = space.code_at_most(len(mentioned))
            self.none_class = space.code_cube(0)
        else:
            self.domain = TRUE
            self.none_class = FALSE
        self._guards: dict[GuardKey, int] = {}

    def guard(self, g: ir.Guard | None) -> int:
        """The inputs (within the domain) on which the guard holds; None (otherwise) is true.

        Memoised by the guard's structure (`guard_key`): BDD nodes are hash-consed, so the
        memo returns the very node a new evaluation would (a generated chain repeats one
        guard in every state)."""
        if g is None:
            return self.domain
        key = guard_key(g)
        u = None if key is None else self._guards.get(key)
        if u is None:
            b = self.bdd
            u = b.conj(fold_guard(g, self._leaf, b.neg, b.conj, b.disj), self.domain)
            if key is not None:
                self._guards[key] = u
        return u

    def _leaf(self, g: ir.Guard) -> int:
        if isinstance(g, ir.GConst):
            return TRUE if g.value else FALSE
        if isinstance(g, ir.GProp):
            i = self.space.prop_index[g.name]
            if self.space.alphabet.exclusive:
                return self.space.code_cube(self.class_of[i])
            return self.bdd.var(self.n_props - 1 - i)
        level = self.space.counter_level(g.counter)  # type: ignore[union-attr]
        return self.bdd.var(level, not g.is_zero)  # type: ignore[union-attr]

    def union_and_overlap(self, masks: list[int]) -> tuple[int, int]:
        """(inputs in some mask, inputs in at least two), merged as a balanced tree.

        A running union of n guards costs O(n) operations on a BDD that grows with it; pairing
        halves keeps each operand small, so a state with thousands of rules stays near-linear.
        """
        b = self.bdd
        level = [(m, FALSE) for m in masks]
        if not level:
            return FALSE, FALSE
        while len(level) > 1:
            nxt = []
            for j in range(0, len(level) - 1, 2):
                (a1, t1), (a2, t2) = level[j], level[j + 1]
                nxt.append((b.disj(a1, a2), b.disj(b.disj(t1, t2), b.conj(a1, a2))))
            if len(level) % 2:
                nxt.append(level[-1])
            level = nxt
        return level[0]

    def complement(self, u: int) -> int:
        return self.bdd.conj(self.bdd.neg(u), self.domain)

    def when_zero(self, u: int, counter: str) -> int:
        """u restricted to the inputs where `counter` == 0."""
        return self.bdd.conj(u, self.bdd.var(self.space.counter_level(counter), False))

    def count(self, u: int) -> int:
        """Inputs (label, pattern) of Σ × {0,1}^k in u, each label of the ∅ class counted."""
        b = self.bdd
        if not self.space.alphabet.exclusive:
            return b.count(u)
        none = b.conj(u, self.none_class)
        named = b.count(u) - b.count(none)
        return named + (self.n_props - len(self.mentioned) + 1) * b.count(none)

    def witness(self, u: int) -> tuple[int, int] | None:
        """The smallest (label index, pattern) in u, as the dense matrices' argwhere gives it."""
        bits = self.bdd.smallest(u)
        if bits is None:
            return None
        lb = self.space.label_levels
        code = sum(1 << (lb - 1 - lv) for lv in range(lb) if bits[lv])
        if self.space.alphabet.exclusive:
            label = 0 if code == 0 else self.mentioned[code - 1] + 1
        else:
            label = code  # level 0 is the last proposition, the label's top bit
        pattern = sum(1 << i for i in range(self.k) if bits[lb + self.k - 1 - i])
        return label, pattern

    def describe(self, label: int, pattern: int) -> str:
        return describe_input(self.space.alphabet, self.space.counters, label, pattern)
