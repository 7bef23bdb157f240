"""Tabular Q-learning on the product MDP, written once: QL, CQL and CRM are parameters.

* QL  (Algorithm 1): one update per ground step, for the configuration the machine is in.
* CQL (Algorithm 2): one update per configuration of a set (seen so far, or reachable within
  the horizon) for every ground step, as one fancy-indexed numpy update over the whole set.
* CRM: CQL on the emulating reward machine (Theorem 5), i.e. the same code given a counter-free
  machine whose states are configurations; Corollary 8.1 predicts it learns like CQL.
* +RS: a potential Φ over configurations adds γ_s Φ(next) − Φ(current) to every reward that
  enters an update (Φ of a terminal is 0, as potential-based shaping requires).

Q is indexed [configuration id, ground state, action]; rows appear as configurations do.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from cra_lang.machine.counterfactual import (
    ConfigurationSet,
    ReachableConfigurations,
    SeenConfigurations,
    counterfactual_outcomes,
)
from cra_lang.machine.machine import Machine
from cra_lang.rl.tabular.common import (
    ConfigurationLearner,
    EpsilonSchedule,
    GrowingTable,
    epsilon_greedy,
    greedy,
)

if TYPE_CHECKING:
    from cra_lang.analysis.potentials import Potential


@dataclass(frozen=True)
class QParams:
    gamma: float
    lr: float
    epsilon: EpsilonSchedule
    q_init: float = 0.0
    counterfactual: bool = False
    configurations: str = "seen"  # "seen" (first-seen cache) or "reachable" (BFS in horizon)
    horizon: int | None = None
    shaping_gamma: float | None = None  # defaults to gamma


def make_configurations(machine: Machine, kind: str, horizon: int | None) -> ConfigurationSet:
    if kind == "seen":
        # only configurations really visited are counterfactual sources (thesis footnote 1,
        # Section 4.3.2); unseen successors bootstrap from the initial Q value
        return SeenConfigurations(machine, add_successors=False)
    if kind == "reachable":
        return ReachableConfigurations(machine, horizon)
    raise ValueError(f"unknown configuration set {kind!r} (seen, reachable)")


class QLearning(ConfigurationLearner):
    """QL / CQL / CRM (+RS) over a `Machine`; see the module docstring."""

    def __init__(self, machine: Machine, n_obs: int, n_actions: int, params: QParams,
                 rng: np.random.Generator, potential: Potential | None = None):
        configs = make_configurations(machine, params.configurations, params.horizon)
        self.setup_learner(machine, n_obs, n_actions, params, rng, potential, configs)
        self.q = GrowingTable((n_obs, n_actions), params.q_init, max(8, len(self.configs)))
        self.begin(0)

    def grow_tables(self) -> None:
        self.q.ensure(len(self.configs))

    # ---------------------------------------------------------------- acting and learning
    def begin(self, obs: int) -> None:
        self.u, self.c = self.machine.initial()
        self.cid = self.config_id(self.u, self.c)

    def act(self, obs: int) -> int:
        eps = self.params.epsilon(self.step_count)
        if self.cid < 0:
            return int(self.rng.integers(self.n_actions))
        return epsilon_greedy(self.q.data[self.cid, obs], eps, self.rng)

    def learn(self, obs: int, action: int, next_obs: int, labels: frozenset[str],
              features: Mapping[str, np.ndarray] | None, terminated: bool,
              truncated: bool = False) -> bool:
        """One ground step: update Q, advance the machine; True when its next state is terminal."""
        self.step_count += 1
        p = self.params
        label = self.labels(labels)
        m = self.machine
        nu, nc, r = m.step(self.u, self.c, label, features)
        nid = self.config_id(nu, nc)
        q = self.q.data
        if p.counterfactual:
            o = counterfactual_outcomes(m, self.configs, label, features)
            ids, nxt, rew, done = o.config_ids, o.next_config_ids, o.rewards, o.terminal
            if self.potential is not None:
                rew = rew + self.potential.shaping(o.states, o.counters, o.next_states,
                                                   o.next_counters, self.shaping_gamma)
            if nxt.size and nxt.min() >= 0:  # the common case: every successor has a row
                boot = q[nxt, next_obs].max(axis=-1)
            else:
                boot = np.where(nxt >= 0, q[np.maximum(nxt, 0), next_obs].max(axis=-1),
                                p.q_init)
            target = rew if terminated else rew + p.gamma * np.where(done, 0.0, boot)
            cur = q[ids, obs, action]
            q[ids, obs, action] = cur + p.lr * (target - cur)
            self.flux += float(rew.sum())
            self.updates += int(ids.shape[0])
        elif self.cid >= 0:
            term = bool(m.terminal[nu])
            if self.potential is not None:
                r = r + float(self.potential.shaping(np.array([self.u]), np.array([self.c]),
                                                     np.array([nu]), np.array([nc]),
                                                     self.shaping_gamma)[0])
            boot = 0.0 if (term or terminated) else (
                q[nid, next_obs].max() if nid >= 0 else p.q_init)
            q[self.cid, obs, action] += p.lr * (r + p.gamma * boot - q[self.cid, obs, action])
            self.flux += float(r)
            self.updates += 1
        self.u, self.c, self.cid = nu, nc, nid
        return bool(m.terminal[nu])

    # ---------------------------------------------------------------- evaluation and stats
    def policy(self, rng: np.random.Generator) -> GreedyQPolicy:
        return GreedyQPolicy(self, rng)

    def stats(self) -> dict[str, Any]:
        n = len(self.configs)
        return {"configurations": n, "q_bytes": self.q.nbytes(n), "updates": self.updates}


class GreedyQPolicy:
    """The greedy policy of a `QLearning` agent; reads Q without changing the learner."""

    def __init__(self, agent: QLearning, rng: np.random.Generator):
        self.agent, self.rng = agent, rng
        self._ids: dict[tuple[int, tuple[int, ...]], int] = {}

    def _lookup(self, u: int, c: tuple[int, ...]) -> int:
        key = (u, c)
        cid = self._ids.get(key)
        if cid is None:
            a = self.agent
            cid = a.known_id(u, c)
            if cid is None:
                cid = int(a.configs.index.lookup(np.array([u]),
                                                 np.array([c], dtype=np.int64))[0])
            self._ids[key] = cid
        return cid

    def reset(self, obs: int) -> None:
        self.u, self.c = self.agent.machine.initial()
        self.cid = self._lookup(self.u, self.c)

    def act(self, obs: int) -> int:
        if self.cid < 0 or self.cid >= self.agent.q.data.shape[0]:
            return int(self.rng.integers(self.agent.n_actions))
        return greedy(self.agent.q.data[self.cid, obs], self.rng)

    def advance(self, labels: frozenset[str], features: Mapping[str, np.ndarray] | None) -> None:
        a = self.agent
        self.u, self.c, _ = a.machine.step(self.u, self.c, a.labels(labels), features)
        self.cid = self._lookup(self.u, self.c)
