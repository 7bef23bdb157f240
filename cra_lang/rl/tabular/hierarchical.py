"""HCRA (Algorithm 5) and HRM: options between configurations, learnt counterfactually.

One option per configuration change τ = (<u,c>, <u',c'>) that one label can cause from a
configuration the agent has seen (self-loops are not options: they never terminate).  Every
ground step updates *all* options at once from one batched machine step (lines 18-29), with the
option reward r_τ = r_base + r+ (changed to the target) / r− (changed elsewhere) / 0.  A
Q-learning policy over options (Sutton et al. 1999, lines 31-36) picks which option to run.
HRM is this class given the emulating reward machine (Theorem 9: the same options).
+RS variants shape the high-level reward with a configuration potential.  reward_machines' HRM
reading is selectable (`HParams`): every reachable configuration's options from the first step
(`eager_horizon`), no option into a rejecting terminal, and the controller's own α (`high_lr`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from cra_lang.machine.configurations import ConfigurationIndex, reachable
from cra_lang.machine.counterfactual import IndexedConfigurations, counterfactual_outcomes
from cra_lang.machine.machine import Machine
from cra_lang.rl.options import Options, configuration_options, option_reward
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
class HParams:
    gamma: float
    lr: float
    epsilon: EpsilonSchedule
    q_init: float = 0.0
    r_plus: float = 1.0
    r_minus: float = -1.0
    shaping_gamma: float | None = None
    high_lr: float | None = None  # α of the policy over options (None: lr)
    reject_options: bool = True  # options into rejecting terminals (False: reward_machines')
    eager_horizon: int | None = None  # set: every configuration reachable within it has options

    @property
    def lr_high(self) -> float:
        return self.lr if self.high_lr is None else self.high_lr


class ExpandedConfigurations(IndexedConfigurations):
    """Configurations seen (expanded: their options exist) plus their one-step successors.

    Implements `cra_lang.machine.counterfactual.ConfigurationSet` so that `counterfactual_outcomes`
    ranges over the expanded, non-terminal configurations only: those that own options.  The
    options (`cra_lang.rl.options.Options`, nodes = configuration ids) grow with the set.
    """

    def __init__(self, machine: Machine, reject_options: bool = True):
        self.machine, self.reject_options = machine, reject_options
        self.index = ConfigurationIndex(machine)
        self._expanded = np.zeros(0, dtype=bool)
        self._live = np.empty(0, dtype=np.int64)
        self.options = Options()

    def _grow(self) -> None:
        n = len(self.index)
        if n > self._expanded.shape[0]:
            self._expanded = np.concatenate([self._expanded,
                                             np.zeros(n - self._expanded.shape[0], bool)])
            self.options.grow(n)

    def ids_of(self, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        ids = self.index.add(states, counters)
        self._grow()
        return ids

    def live_ids(self) -> np.ndarray:
        return self._live

    def observe(self, state, counters) -> np.ndarray:
        """Add a really visited configuration and create its options (all labels at once)."""
        m = self.machine
        st = np.atleast_1d(np.asarray(state, dtype=np.int64))
        cs = np.asarray(counters, dtype=np.int64).reshape(st.shape[0], m.num_counters)
        ids = self.ids_of(st, cs)
        for cid in ids.tolist():
            if self._expanded[cid]:
                continue
            self._expanded[cid] = True
            if m.terminal[self.states[cid]]:
                continue
            src, dst, _, _ = configuration_options(m, self.states[cid:cid + 1],
                                                   self.counters[cid:cid + 1],
                                                   np.array([cid]), self.ids_of,
                                                   self.reject_options)
            self.options.add(src, dst)
            self._live = np.concatenate([self._live, [cid]])
        return ids


class HierarchicalQ(ConfigurationLearner):
    """HCRA / HRM (+RS); see the module docstring."""

    def __init__(self, machine: Machine, n_obs: int, n_actions: int, params: HParams,
                 rng: np.random.Generator, potential: Potential | None = None):
        self.setup_learner(machine, n_obs, n_actions, params, rng, potential,
                    ExpandedConfigurations(machine, params.reject_options))
        self.q_opt = GrowingTable((n_obs, n_actions), params.q_init, 16)  # [option, s, a]
        self.q_high = GrowingTable((n_obs,), params.q_init, 16)  # [option, s]
        self.begin(0)
        if params.eager_horizon is not None:
            self._observe_reachable(params.eager_horizon)

    def _observe_reachable(self, horizon: int) -> None:
        """Options of every configuration reachable within `horizon`, from the first step
        (reward_machines' HRM: every RM edge is an option); ids in BFS order after u0's."""
        reach = reachable(self.machine, horizon)
        if not reach.complete:
            raise ValueError("eager_options: too many reachable configurations")
        for u, c in zip(reach.states.tolist(), reach.counters.tolist(), strict=True):
            self.config_id(int(u), tuple(int(x) for x in c))

    def grow_tables(self) -> None:
        n = len(self.configs.options)
        self.q_opt.ensure(n)
        self.q_high.ensure(n)

    def begin(self, obs: int) -> None:
        self.u, self.c = self.machine.initial()
        self.cid = self.config_id(self.u, self.c)
        self.option = -1

    def _choose(self, obs: int, eps: float, rng: np.random.Generator) -> int:
        opts = self.configs.options.span(self.cid)
        if opts.start == opts.stop:
            return -1
        return opts.start + epsilon_greedy(self.q_high.data[opts, obs], eps, rng)

    def act(self, obs: int) -> int:
        eps = self.params.epsilon(self.step_count)
        if self.option < 0:
            self.option = self._choose(obs, eps, self.rng)
            self.opt_obs, self.opt_return, self.opt_t = obs, 0.0, 0
        if self.option < 0:
            return int(self.rng.integers(self.n_actions))
        return epsilon_greedy(self.q_opt.data[self.option, obs], eps, self.rng)

    def learn(self, obs: int, action: int, next_obs: int, labels: frozenset[str],
              features: Mapping[str, np.ndarray] | None, terminated: bool,
              truncated: bool = False) -> bool:
        """One ground step: every option's update, then the policy over options' if one ended."""
        self.step_count += 1
        m = self.machine
        label = self.labels(labels)
        nu, nc, r = m.step(self.u, self.c, label, features)
        nid = self.config_id(nu, nc)
        self._update_options(obs, action, next_obs, label, features, terminated)
        if self.potential is not None:
            r += float(self.potential.shaping(np.array([self.u]), np.array([self.c]),
                                              np.array([nu]), np.array([nc]),
                                              self.shaping_gamma)[0])
        done = bool(m.terminal[nu])
        if self.option >= 0:
            self._update_high(next_obs, nid, r, done or terminated, truncated)
        self.u, self.c, self.cid = nu, nc, nid
        return done

    def _update_options(self, obs: int, action: int, next_obs: int, label: int,
                        features: Mapping[str, np.ndarray] | None, terminated: bool) -> None:
        """Counterfactual updates of every option of every expanded configuration (l. 18-29)."""
        p, cfg = self.params, self.configs
        # always stepped, options or not: the successors it meets join the set in this order
        o = counterfactual_outcomes(self.machine, cfg, label, features)
        options = cfg.options
        n_opt = len(options)
        if not n_opt:
            return
        pos = np.full(len(cfg), -1, dtype=np.int64)
        pos[o.config_ids] = np.arange(len(o))
        at = pos[options.src]
        r_opt, ended = option_reward(o.rewards[at], options.src, o.next_config_ids[at],
                                     options.dst, p.r_plus, p.r_minus)
        cont = ~ended & (not terminated)
        qo = self.q_opt.data
        opts = np.arange(n_opt)
        boot = np.where(cont, qo[opts, next_obs].max(axis=-1), 0.0)
        cur = qo[opts, obs, action]
        qo[opts, obs, action] = cur + p.lr * (r_opt + p.gamma * boot - cur)
        self.updates += n_opt
        self.flux += float(r_opt.sum())

    def _update_high(self, next_obs: int, nid: int, r: float, ended: bool,
                     truncated: bool) -> None:
        """SMDP Q-learning of the policy over options when the running option ends (l. 31-36).

        `r` is the (shaped) reward of the step, `ended` whether the episode's machine or ground
        ended it.
        """
        p = self.params
        ret = self.opt_return + p.gamma ** self.opt_t * r
        if not (nid != self.cid or ended or truncated):
            self.opt_return, self.opt_t = ret, self.opt_t + 1
            return
        qh = self.q_high.data
        if ended:
            boot = 0.0
        elif nid == self.cid:
            # truncated while the option still runs: it would have continued (options are not
            # interrupted), so bootstrap from *its own* value, not the best option's; max here
            # leaks value into options that never terminate
            boot = float(qh[self.option, next_obs])
        else:
            nxt = self.configs.options.span(nid)
            boot = float(qh[nxt, next_obs].max()) if nxt.stop > nxt.start else 0.0
        target = ret + p.gamma ** (self.opt_t + 1) * boot
        qh[self.option, self.opt_obs] += p.lr_high * (target - qh[self.option, self.opt_obs])
        self.option = -1

    def policy(self, rng: np.random.Generator) -> GreedyOptionPolicy:
        return GreedyOptionPolicy(self, rng)

    def stats(self) -> dict[str, Any]:
        n_opt = len(self.configs.options)
        return {"configurations": len(self.configs), "options": n_opt,
                "q_bytes": self.q_opt.nbytes(n_opt) + self.q_high.nbytes(n_opt),
                "updates": self.updates}


class GreedyOptionPolicy:
    """Greedy over options, then greedy within the running option; never changes the learner."""

    def __init__(self, agent: HierarchicalQ, rng: np.random.Generator):
        self.agent, self.rng = agent, rng

    def _lookup(self, u: int, c: tuple[int, ...]) -> int:
        cid = self.agent.known_id(u, c)
        return -1 if cid is None else cid

    def reset(self, obs: int) -> None:
        self.u, self.c = self.agent.machine.initial()
        self.cid = self._lookup(self.u, self.c)
        self.option = -1

    def act(self, obs: int) -> int:
        a = self.agent
        if self.option < 0 and self.cid >= 0:
            opts = a.configs.options.span(self.cid)
            if opts.stop > opts.start:
                self.option = opts.start + greedy(a.q_high.data[opts, obs], self.rng)
        if self.option < 0:
            return int(self.rng.integers(a.n_actions))
        return greedy(a.q_opt.data[self.option, obs], self.rng)

    def advance(self, labels: frozenset[str], features: Mapping[str, np.ndarray] | None) -> None:
        a = self.agent
        u, c, _ = a.machine.step(self.u, self.c, a.labels(labels), features)
        if (u, c) != (self.u, self.c):
            self.option = -1
        self.u, self.c = u, c
        self.cid = self._lookup(u, c)
