"""A small reduced ordered BDD package: the symbolic form of guards used by the checks.

Determinism and completeness are questions about sets of inputs (label, zero-test pattern).
Enumerating Σ × {0,1}^k is exponential in the propositions and counters; a BDD over one boolean
variable per proposition bit and per counter is usually tiny, and answers the same questions
(emptiness, the lexicographically smallest member, the number of members) in time linear in
its size.  Variables are levels 0..n_vars-1, level 0 at the root; nodes are ints, 0 = false,
1 = true.  Recursion depth is bounded by the number of variables (a few dozen), never by the
size of a formula.
"""

from __future__ import annotations

FALSE = 0
TRUE = 1


class BDD:
    """A node store with hash-consing and memoised apply/negation."""

    def __init__(self, n_vars: int):
        self.n_vars = n_vars
        # node i: (level, low, high); terminals sit below every variable
        self._level = [n_vars, n_vars]
        self._low = [0, 1]
        self._high = [0, 1]
        self._unique: dict[tuple[int, int, int], int] = {}
        self._and: dict[tuple[int, int], int] = {}
        self._or: dict[tuple[int, int], int] = {}
        self._not: dict[int, int] = {FALSE: TRUE, TRUE: FALSE}

    def __len__(self) -> int:
        return len(self._level)

    def node(self, level: int, low: int, high: int) -> int:
        """The reduced node testing `level` (low when the variable is 0)."""
        if low == high:
            return low
        key = (level, low, high)
        n = self._unique.get(key)
        if n is None:
            n = len(self._level)
            self._level.append(level)
            self._low.append(low)
            self._high.append(high)
            self._unique[key] = n
        return n

    def var(self, level: int, value: bool = True) -> int:
        """The literal `x_level == value`."""
        return self.node(level, FALSE, TRUE) if value else self.node(level, TRUE, FALSE)

    def cube(self, literals: dict[int, bool]) -> int:
        """The conjunction of literals {level: value}, built bottom-up without apply."""
        u = TRUE
        for level in sorted(literals, reverse=True):
            u = self.node(level, FALSE, u) if literals[level] else self.node(level, u, FALSE)
        return u

    def neg(self, u: int) -> int:
        r = self._not.get(u)
        if r is None:
            r = self.node(self._level[u], self.neg(self._low[u]), self.neg(self._high[u]))
            self._not[u] = r
        return r

    def conj(self, u: int, v: int) -> int:
        if u == FALSE or v == FALSE:
            return FALSE
        if u in (TRUE, v):
            return v
        if v == TRUE:
            return u
        key = (u, v) if u < v else (v, u)
        r = self._and.get(key)
        if r is None:
            r = self._apply(self.conj, u, v)
            self._and[key] = r
        return r

    def disj(self, u: int, v: int) -> int:
        if u == TRUE or v == TRUE:
            return TRUE
        if u in (FALSE, v):
            return v
        if v == FALSE:
            return u
        key = (u, v) if u < v else (v, u)
        r = self._or.get(key)
        if r is None:
            r = self._apply(self.disj, u, v)
            self._or[key] = r
        return r

    def _apply(self, op, u: int, v: int) -> int:
        lu, lv = self._level[u], self._level[v]
        top = min(lu, lv)
        u0, u1 = (self._low[u], self._high[u]) if lu == top else (u, u)
        v0, v1 = (self._low[v], self._high[v]) if lv == top else (v, v)
        return self.node(top, op(u0, v0), op(u1, v1))

    def level(self, u: int) -> int:
        """The variable a node tests (`n_vars` for the two terminals)."""
        return self._level[u]

    def cofactors(self, u: int, level: int) -> tuple[int, int]:
        """(u with x_level = 0, u with x_level = 1) for a `level` at or above u's top variable."""
        if self._level[u] != level:
            return u, u
        return self._low[u], self._high[u]

    def evaluate(self, u: int, values) -> bool:
        """Whether the assignment `values[level]` satisfies u (one path, no recursion)."""
        while u > TRUE:
            u = self._high[u] if values[self._level[u]] else self._low[u]
        return u == TRUE

    def restrict(self, u: int, level: int, value: bool) -> int:
        """u with variable `level` fixed (the cofactor)."""
        memo: dict[int, int] = {}

        def go(x: int) -> int:
            lx = self._level[x]
            if lx > level:
                return x
            if lx == level:
                return self._high[x] if value else self._low[x]
            r = memo.get(x)
            if r is None:
                r = memo[x] = self.node(lx, go(self._low[x]), go(self._high[x]))
            return r

        return go(u)

    def count(self, u: int) -> int:
        """Number of assignments of all n_vars variables that satisfy u."""
        memo: dict[int, int] = {FALSE: 0, TRUE: 1}

        def go(x: int) -> int:
            # satisfying assignments of the variables from level(x) down
            r = memo.get(x)
            if r is None:
                lx = self._level[x]
                lo, hi = self._low[x], self._high[x]
                r = (go(lo) << (self._level[lo] - lx - 1)) + (go(hi) << (self._level[hi] - lx - 1))
                memo[x] = r
            return r

        return go(u) << self._level[u]

    def smallest(self, u: int) -> list[bool] | None:
        """The satisfying assignment that is smallest read as a binary number, level 0 first.

        In a reduced BDD every non-false node has a model, so preferring the low branch at
        each node (and 0 for skipped variables) gives the minimum.  None when u is false.
        """
        if u == FALSE:
            return None
        bits = [False] * self.n_vars
        x = u
        while x != TRUE:
            if self._low[x] != FALSE:
                x = self._low[x]
            else:
                bits[self._level[x]] = True
                x = self._high[x]
        return bits
