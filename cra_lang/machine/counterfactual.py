"""Counterfactual outcomes of one ground transition from every configuration of a set.

Algorithm 2 (lines 9-13) asks, for one observed ground transition (s, a, s'), what the machine
would have done from each configuration <u_i, c_i> it could have been in.  That question is the
same for every learner (tabular CQL, CRM-style replay, CDQN), so it is answered here once, with a
single `Machine.step_batch` call over the whole set: no Python loop over configurations.

Two configuration sets are offered:

* `ReachableConfigurations`: the exact set reachable within a horizon (a fixed set; the
  thesis's {1..Γ}^k ranged over, minus the configurations no label sequence can reach);
* `SeenConfigurations`: the configurations met so far, growing as the learner observes them
  (the footnote of Section 4.3.2: "a cache of observed counter states").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from cra_lang.lang.rewards import Features
from cra_lang.machine.configurations import ConfigurationIndex, reachable
from cra_lang.machine.machine import Machine


@runtime_checkable
class ConfigurationSet(Protocol):
    """A set of machine configurations with dense ids, as counterfactual learners range over."""

    machine: Machine

    @property
    def index(self) -> ConfigurationIndex: ...

    @property
    def states(self) -> np.ndarray: ...

    @property
    def counters(self) -> np.ndarray: ...

    def __len__(self) -> int: ...

    def observe(self, state, counters) -> np.ndarray:
        """Record configurations the agent was really in; returns their ids (-1 if outside)."""
        ...

    def ids_of(self, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        """Ids of successor configurations (a growing set adds them; a fixed one gives -1)."""
        ...

    def live_ids(self) -> np.ndarray:
        """Ids of the non-terminal configurations (the ones Algorithm 2 ranges over)."""
        ...


def _as_batch(machine: Machine, state, counters) -> tuple[np.ndarray, np.ndarray]:
    states = np.atleast_1d(np.asarray(state, dtype=np.int64))
    counters = np.asarray(counters, dtype=np.int64).reshape(states.shape[0],
                                                            machine.num_counters)
    return states, counters


class IndexedConfigurations:
    """A configuration set backed by a `ConfigurationIndex` (`self.index`): rows and size."""

    index: ConfigurationIndex

    @property
    def states(self) -> np.ndarray:
        return self.index.states

    @property
    def counters(self) -> np.ndarray:
        return self.index.counters

    def __len__(self) -> int:
        return len(self.index)


class _CachedLive(IndexedConfigurations):
    """Caches derived from the set: a set only grows, so its length tells when to refresh.

    Holds the non-terminal ids, the ids of configurations observed one at a time (a dict hit
    instead of an index lookup on every real step), and outcomes of constant-reward machines per
    label (they depend only on the set and the label, so steady-state learning reuses them).
    """

    machine: Machine
    _live: np.ndarray
    _live_len: int = -1
    _scalar_ids: dict
    _outcomes: dict
    _outcomes_len: int = -1

    def live_ids(self) -> np.ndarray:
        n = len(self)  # type: ignore[arg-type]
        if n != self._live_len:
            if self._live_len < 0:
                self._live = np.empty(0, dtype=np.int64)
                self._live_len = 0
            start = self._live_len
            fresh = np.arange(start, n, dtype=np.int64)
            fresh = fresh[~self.machine.terminal[self.states[start:n]]]  # type: ignore[attr-defined]
            self._live = np.concatenate([self._live, fresh])
            self._live_len = n
        return self._live

    def _observe_scalar(self, state, counters, add) -> np.ndarray | None:
        """Fast path for one configuration given as Python ints; None when not scalar."""
        if not isinstance(state, int | np.integer) or not isinstance(counters, tuple):
            return None
        if not hasattr(self, "_scalar_ids"):
            self._scalar_ids = {}
        key = (int(state), counters)
        cid = self._scalar_ids.get(key)
        if cid is None:
            ids = add(*_as_batch(self.machine, state, counters))
            cid = int(ids[0])
            if cid >= 0:
                self._scalar_ids[key] = cid
        return np.array([cid], dtype=np.int64)

    def cached_outcomes(self, key) -> Outcomes | None:
        if self._outcomes_len != len(self):  # type: ignore[arg-type]
            return None
        return self._outcomes.get(key)

    def store_outcomes(self, key, out: Outcomes, size_before: int) -> None:
        n = len(self)  # type: ignore[arg-type]
        if n != size_before:
            return  # the set grew while computing: the next call sees more configurations
        if self._outcomes_len != n:
            self._outcomes, self._outcomes_len = {}, n
        self._outcomes[key] = out


class ReachableConfigurations(_CachedLive):
    """The configurations reachable within `horizon` steps under any label sequence (fixed).

    Successors that leave the set (only possible from configurations at depth `horizon`, i.e.
    past the horizon the set was built for) get id -1 in `Outcomes.next_config_ids`.
    """

    def __init__(self, machine: Machine, horizon: int | None = None, *,
                 max_configs: int = 5_000_000):
        horizon = machine.horizon if horizon is None else horizon
        if horizon is None:
            raise ValueError(f"machine {machine.name!r} declares no horizon; pass one")
        self.machine = machine
        self.horizon = int(horizon)
        self.reach = reachable(machine, self.horizon, max_configs=max_configs)
        if not self.reach.complete:
            raise ValueError(f"more than {max_configs} configurations are reachable within "
                             f"{self.horizon} steps; use SeenConfigurations instead")

    @property
    def index(self) -> ConfigurationIndex:
        return self.reach.index

    def observe(self, state, counters) -> np.ndarray:
        """No-op for a fixed set: only looks the configurations up."""
        fast = self._observe_scalar(state, counters, self.index.lookup)
        if fast is not None:
            return fast
        return self.index.lookup(*_as_batch(self.machine, state, counters))

    def ids_of(self, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        return self.index.lookup(states, counters)


class SeenConfigurations(_CachedLive):
    """The configurations met so far; starts with the initial configuration <u0, c0>.

    With `add_successors` (default) every counterfactual successor joins the set too, so the
    set is closed under the labels observed so far and every `next_config_ids` is a valid id;
    without it, only `observe`d configurations join and unseen successors get -1.
    """

    def __init__(self, machine: Machine, *, add_successors: bool = True):
        self.machine = machine
        self.add_successors = add_successors
        self._index = ConfigurationIndex(machine)
        u0, c0 = machine.initial()
        self._index.add(*_as_batch(machine, u0, c0))

    @property
    def index(self) -> ConfigurationIndex:
        return self._index

    def observe(self, state, counters) -> np.ndarray:
        fast = self._observe_scalar(state, counters, self._index.add)
        if fast is not None:
            return fast
        return self._index.add(*_as_batch(self.machine, state, counters))

    def ids_of(self, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        if self.add_successors:
            return self._index.add(states, counters)
        return self._index.lookup(states, counters)


KINDS = ("seen", "reachable", "reachable-or-seen")


def configuration_set(machine: Machine, kind: str, horizon: int | None = None, *,
                      add_successors: bool = True) -> ConfigurationSet:
    """The counterfactual sources a learner ranges over, by name.

    "seen": configurations as they are first visited (`add_successors` also records each
    step's successors); "reachable": every configuration reachable within `horizon` (default:
    the machine's); "reachable-or-seen": reachable when the machine has a horizon and the set
    fits, else seen (the deep buffer's choice).
    """
    if kind == "seen":
        return SeenConfigurations(machine, add_successors=add_successors)
    if kind == "reachable":
        return ReachableConfigurations(machine, horizon)
    if kind == "reachable-or-seen":
        if (machine.horizon if horizon is None else horizon) is None:
            return SeenConfigurations(machine, add_successors=add_successors)
        try:
            return ReachableConfigurations(machine, horizon)
        except ValueError:  # too many reachable configurations
            return SeenConfigurations(machine, add_successors=add_successors)
    raise ValueError(f"unknown configuration set {kind!r} ({', '.join(KINDS)})")


@dataclass(frozen=True)
class Outcomes:
    """What one ground transition does from each configuration of a set (arrays of length N).

    `next_config_ids` index the same `ConfigurationSet`; -1 marks a successor outside a fixed
    set (or an unseen one when `SeenConfigurations.add_successors` is off).
    """

    config_ids: np.ndarray  # (N,) ids of the source configurations
    states: np.ndarray  # (N,)
    counters: np.ndarray  # (N, k)
    next_states: np.ndarray  # (N,)
    next_counters: np.ndarray  # (N, k)
    next_config_ids: np.ndarray  # (N,)
    rewards: np.ndarray  # (N,) float64
    terminal: np.ndarray  # (N,) bool: the next machine state is terminal

    def __len__(self) -> int:
        return int(self.config_ids.shape[0])


def counterfactual_outcomes(machine: Machine, configs: ConfigurationSet, label,
                            features: Features | None = None, *,
                            exclude_terminal: bool = True) -> Outcomes:
    """Outcomes of reading `label` (an index, or a set of propositions) from every configuration.

    `features` are those of the one ground transition (no batch axis): every configuration
    scores the same s'.  Terminal configurations are skipped by default, as in Algorithm 2
    (they self-loop with reward 0 and teach nothing).  For constant-reward machines the result
    is cached per label until the set grows; its arrays are then read-only.
    """
    if not isinstance(label, int | np.integer):
        label = machine.label_index(label)
    label = int(label)
    cacheable = machine.is_constant and hasattr(configs, "cached_outcomes")
    if cacheable:
        hit = configs.cached_outcomes((label, exclude_terminal))
        if hit is not None:
            return hit
    size_before = len(configs)
    ids = configs.live_ids() if exclude_terminal else np.arange(len(configs), dtype=np.int64)
    states = configs.states[ids]
    counters = configs.counters[ids]
    ns, nc, r, term = machine.step_batch(states, counters, label, features)
    next_ids = configs.ids_of(ns, nc)
    out = Outcomes(ids, states, counters, ns, nc, next_ids, r, term)
    if cacheable:
        for arr in (ids, states, counters, ns, nc, next_ids, r, term):
            arr.setflags(write=False)  # shared by every later call with this label
        configs.store_outcomes((label, exclude_terminal), out, size_before)
    return out


__all__ = [
    "ConfigurationSet",
    "Outcomes",
    "ReachableConfigurations",
    "SeenConfigurations",
    "configuration_set",
    "counterfactual_outcomes",
]
