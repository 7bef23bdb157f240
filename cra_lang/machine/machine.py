"""The compiled counting reward automaton: integer tables and fast scalar and batched steps.

Tables are indexed by (state, label, zero-test pattern), exactly the domain of δ_u, δ_c, δ_r in
Definition 1: `next_state` gives δ_u, `delta` the counter increments of δ_c and `reward_id` an
index into `rewards` (δ_r).  Terminal states loop to themselves with reward 0 and no counter
change, as in the product MDP of Definition 3.  This module knows nothing of the grammar or the
IR: a Machine can be built from any source (specs, imported reward machines, emulating RMs).
"""

from __future__ import annotations

import operator
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from cra_lang.lang.alphabet import Alphabet
from cra_lang.lang.rewards import Reward

KIND_NORMAL, KIND_ACCEPT, KIND_REJECT = "normal", "accept", "reject"
SUCCESS_TOLERANCE = 1e-9
"""Returns are float sums (0.1 + 0.2 != 0.3): a continuing task's threshold is met within this."""


@dataclass(frozen=True)
class Rule:
    """Source text of one transition, kept for emitters (DOT, JSON) and error messages."""

    source: int
    target: int
    guard: str
    updates: tuple[tuple[int, int], ...]  # (counter index, amount)
    reward: int  # index into Machine.rewards
    line: int = 0


@dataclass(frozen=True, eq=False)
class Machine:
    name: str
    alphabet: Alphabet
    counters: tuple[str, ...]
    initial_counters: np.ndarray
    states: tuple[str, ...]
    kinds: tuple[str, ...]
    start: int
    next_state: np.ndarray  # [U, L, Z] int64
    delta: np.ndarray  # [U, L, Z, k] int64
    reward_id: np.ndarray  # [U, L, Z] int64
    rule_id: np.ndarray  # [U, L, Z] int64, -1 on terminal rows
    rewards: tuple[Reward, ...]
    rules: tuple[Rule, ...]
    horizon: int | None = None
    features: Mapping[str, tuple[int | None, float, float]] = field(default_factory=dict)
    continuing: bool = False  # a continuing task (F may be empty): success is by return
    success_return: float | None = None  # continuing: success iff return >= this (None: > 0)
    params: Mapping[str, int] = field(default_factory=dict)  # the spec's `param` values used

    def __post_init__(self) -> None:
        u, n_labels, n_pats = self.next_state.shape
        k = len(self.counters)
        assert self.delta.shape == (u, n_labels, n_pats, k)
        assert n_pats == 1 << k
        kinds = np.array(self.kinds)
        n_cells = u * n_labels * n_pats
        cache = {
            "terminal": kinds != KIND_NORMAL,
            "accepting": kinds == KIND_ACCEPT,
            "rejecting": kinds == KIND_REJECT,
            "_ns": self.next_state.reshape(-1),
            "_delta": self.delta.reshape(n_cells, k),
            "_rid": self.reward_id.reshape(-1),
            "_pow2": (1 << np.arange(k, dtype=np.int64)),
            "_const": np.array([r.constant if r.is_constant else 0.0 for r in self.rewards]),
            "_term_ids": tuple(i for i, r in enumerate(self.rewards) if not r.is_constant),
            "_const_list": [r.constant if r.is_constant else None for r in self.rewards],
            "_shape": (n_labels, n_pats),
            "_is_constant": all(r.is_constant for r in self.rewards),
        }
        for key, value in cache.items():
            object.__setattr__(self, key, value)
        self.terminal.setflags(write=False)

        # The scalar step's Python lists cost ~15 µs per 1,000 table cells to build, which
        # matters for million-state emulating RMs that are only ever stepped in batches: build
        # them on the first scalar step.
        def first_step(state, counters, label, features=None):
            fast = self._make_step()
            object.__setattr__(self, "step", fast)
            return fast(state, counters, label, features)

        object.__setattr__(self, "step", first_step)

    def succeeded(self, states, returns):
        """Whether episodes that ended in `states` with undiscounted task `returns` succeeded.

        A terminating task succeeds in an accepting terminal.  A continuing task (`continuing`
        in the spec; Definition 1 allows F = {}) has no success state: an episode succeeds when
        its return reaches `success_return`, or is positive when no threshold is declared (the
        machine paid something; see docs/language.md, "Continuing tasks").  Works on scalars
        and on arrays alike.
        """
        if not self.continuing:
            return self.accepting[states]
        r = np.asarray(returns, dtype=np.float64)
        if self.success_return is None:
            return r > SUCCESS_TOLERANCE
        return r >= self.success_return - SUCCESS_TOLERANCE

    def _make_step(self):
        """Specialised scalar step (a closure over one row list); the profile-driven fast path.

        One row per table cell holds (next state, delta or None, constant reward or None,
        reward id), so a step is one list index; one-counter machines skip the pattern loop.
        """
        deltas = [tuple(d) if any(d) else None for d in self._delta.tolist()]
        rows = [(ns, d, self._const_list[rid], rid) for ns, d, rid in
                zip(self._ns.tolist(), deltas, self._rid.tolist(), strict=True)]
        rewards = self.rewards
        n_labels, n_pats = self._shape
        add = operator.add
        k = self.num_counters

        if k == 0:
            def step(state, counters, label, features=None):
                ns, _, r, rid = rows[state * n_labels + label]
                if r is None:
                    r = float(rewards[rid](features))
                return ns, counters, r
        elif k == 1:
            def step(state, counters, label, features=None):
                c0 = counters[0]
                ns, d, r, rid = rows[((state * n_labels + label) << 1) | (1 if c0 else 0)]
                if d is not None:
                    counters = (c0 + d[0],)
                if r is None:
                    r = float(rewards[rid](features))
                return ns, counters, r
        else:
            def step(state, counters, label, features=None):
                z = 0
                bit = 1
                for c in counters:
                    if c:
                        z |= bit
                    bit <<= 1
                ns, d, r, rid = rows[(state * n_labels + label) * n_pats + z]
                if d is not None:
                    counters = tuple(map(add, counters, d))
                if r is None:
                    r = float(rewards[rid](features))
                return ns, counters, r

        step.__doc__ = Machine.step.__doc__
        return step

    # ------------------------------------------------------------------ notebook display
    def _repr_mimebundle_(self, include=None, exclude=None) -> dict[str, str]:
        """Jupyter's rich display: the drawing and a stepper (cra_lang.view.notebook)."""
        from cra_lang.view.notebook import machine_bundle

        return machine_bundle(self)

    def _repr_html_(self) -> str | None:
        from cra_lang.view.notebook import machine_bundle

        return machine_bundle(self).get("text/html")

    # ------------------------------------------------------------------ sizes and names
    @property
    def num_states(self) -> int:
        return len(self.states)

    @property
    def num_labels(self) -> int:
        return self.alphabet.size

    @property
    def num_counters(self) -> int:
        return len(self.counters)

    @property
    def propositions(self) -> tuple[str, ...]:
        return self.alphabet.propositions

    @property
    def is_constant(self) -> bool:
        """True for a CCRA (Definition 2): every reward is a constant."""
        return self._is_constant

    def state_index(self, name: str) -> int:
        try:
            return self.states.index(name)
        except ValueError:
            raise ValueError(f"unknown state {name!r}") from None

    def label_index(self, props: Iterable[str]) -> int:
        return self.alphabet.index(props)

    def initial(self) -> tuple[int, tuple[int, ...]]:
        """The initial configuration <u0, c0>."""
        return self.start, tuple(int(c) for c in self.initial_counters)

    def zero_pattern(self, counters) -> np.ndarray | int:
        """Z(c) as a bitmask: bit i set when counter i is non-zero; batched over leading axes."""
        if not self._pow2.size:
            return 0
        return (np.asarray(counters) != 0) @ self._pow2

    def table_step(self, states: np.ndarray, counters: np.ndarray, labels: int | np.ndarray,
                   z: np.ndarray | int | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(next states, next counters, reward ids) read from the tables; no reward is scored.

        The one place the tables are indexed: `step_batch` scores the reward ids, searches and
        table builders (reachability, emulating RMs, options) need only successors.  `states`
        (N,) and `counters` (N, k) int64; `z` their zero patterns when the caller has them.
        """
        idx = self.cell(states, labels, self.zero_pattern(counters) if z is None else z)
        return self._ns[idx], counters + self._delta[idx], self._rid[idx]

    def cell(self, states: np.ndarray | int, labels: np.ndarray | int,
             z: np.ndarray | int) -> np.ndarray | int:
        """Flat index of the table cell (state, label, zero pattern) in the reshaped tables."""
        n_labels, n_pats = self._shape
        return (states * n_labels + labels) * n_pats + z

    # ------------------------------------------------------------------ stepping
    def step(self, state: int, counters: tuple[int, ...], label: int,
             features: Mapping[str, np.ndarray] | None = None
             ) -> tuple[int, tuple[int, ...], float]:
        """One transition from <state, counters> on `label`: (next state, counters, reward).

        Replaced per instance by the specialised closure of `_make_step`; this is the reference.
        """
        ns, nc, r, _ = self.step_batch(np.array([state]), np.array([counters]), label,
                                       features)
        return int(ns[0]), tuple(int(x) for x in nc[0]), float(r[0])

    def step_batch(self, states: np.ndarray, counters: np.ndarray, label: int | np.ndarray,
                   features: Mapping[str, np.ndarray] | None = None, *,
                   with_rewards: bool = True
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Outcomes for many configurations in one numpy call.

        `states` (N,), `counters` (N, k), `label` a scalar or (N,).  Returns next states (N,),
        next counters (N, k), rewards (N,) and whether the next state is terminal (N,).  This is
        the primitive of counterfactual experience generation (Algorithm 2, lines 9-13).
        `with_rewards=False` skips the rewards (zeros), for searches that need no features.
        """
        states = np.asarray(states, dtype=np.int64)
        counters = np.asarray(counters, dtype=np.int64).reshape(states.shape[0], -1)
        ns, nc, rid = self.table_step(states, counters, label)
        if not with_rewards:
            return ns, nc, np.zeros(ns.shape, dtype=np.float64), self.terminal[ns]
        r = self._const[rid]
        for j in self._term_ids:
            mask = rid == j
            if mask.any():
                v = np.asarray(self.rewards[j](features), dtype=np.float64)
                r[mask] = v if v.ndim == 0 else np.broadcast_to(v, mask.shape)[mask]
        return ns, nc, r, self.terminal[ns]

    def run(self, labels: Iterable[int], features: Iterable | None = None
            ) -> list[tuple[int, tuple[int, ...], float]]:
        """Step from the initial configuration through a label sequence; stops at a terminal."""
        u, c = self.initial()
        out = []
        feats = iter(features) if features is not None else None
        for lab in labels:
            f = next(feats) if feats is not None else None
            u, c, r = self.step(u, c, lab, f)
            out.append((u, c, r))
            if self.terminal[u]:
                break
        return out
