"""HCRA / HRM (+RS) in lockstep: options between configurations for S seeds at once.

The single-seed learner is `cra_lang.rl.tabular.hierarchical.HierarchicalQ` (Algorithm 5): one
option per configuration change a label can cause from a configuration the agent has been in,
every option updated counterfactually on every ground step (r_τ = r + r+ on reaching the
option's target, r− on reaching another configuration), and SMDP Q-learning over options.

Here options live in one union table (created when any seed first enters their source
configuration; the options of a configuration are the same for every seed, ordered by the
packed configuration key so that the order does not depend on which seeds share the batch),
while each seed owns the (seed, option) pairs of the configurations *it* has entered: a seed
never learns options it does not have.  Q tables are stored [seed, obs, option, action] and
[seed, obs, option] (a seed's options at one observation contiguous; `q_opt` / `q_high` view
them as [seed, option, obs, ...]; float64, or float32 with `q_dtype=float32`: stored as
float32, the update's target in float64).  With `eager_options` every seed owns the options of
every configuration reachable within the horizon from the start (reward_machines' HRM).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cra_lang.machine.configurations import ConfigurationIndex, reachable
from cra_lang.rl.tabular.common import EpsilonSchedule
from cra_lang.rl.tabular.lockstep_tables import (
    PURPOSE_ACT,
    StepUniforms,
    Transitions,
    check_memory,
    label_table,
    pick,
    rowmax,
    stream_keys,
)


class LockstepHierarchical:
    """HCRA / HRM (+RS) for S seeds at once; see the module docstring."""

    def __init__(self, setup: Any, seeds, env: Any, total_steps: int, *,
                 memory_budget: int | None = None):
        h, m = setup.hyper, setup.machine
        self.memory_budget = memory_budget
        self.setup, self.seeds = setup, np.asarray(list(seeds), dtype=np.int64)
        self.S, self.O, self.A, self.L = len(self.seeds), env.n_obs, env.n_actions, m.num_labels
        self.gamma, self.lr, self.q_init = float(h.gamma), float(h.lr), float(h.q_init)
        self.dtype = np.dtype(getattr(h, "q_dtype", "float64"))  # float32: stored as float32
        self.r_plus, self.r_minus = float(h.r_plus), float(h.r_minus)
        self.lr_high = float(h.lr if h.high_lr is None else h.high_lr)
        self.reject_options = bool(h.reject_options)
        self.eps = EpsilonSchedule(float(h.eps_start), float(h.eps_end),
                                   int(h.eps_decay_fraction * total_steps))
        self.sg = float(h.gamma if h.shaping_gamma is None else h.shaping_gamma)
        self.index = ConfigurationIndex(m)
        u0, c0 = m.initial()
        self.init_id = int(self.index.add(np.array([u0]),
                                          np.array([c0], dtype=np.int64).reshape(1, -1))[0])
        self.trans = Transitions(m, self.index)  # raw rewards: options are not shaped
        self.labels = label_table(m, env.propositions)
        self.ccap, self.ocap = 0, 0
        self.expanded = np.zeros((self.S, 0), dtype=bool)
        self.expanded_union = np.zeros(0, dtype=bool)
        self.opt_table = np.full((0, self.L), -1, dtype=np.int64)
        self.n_opts = np.zeros(0, dtype=np.int64)
        self.opt_col = np.zeros((0, self.L), dtype=np.int64)  # max(option, 0): pads read 0
        self.width = 1  # columns of opt_table in use: the most options of any configuration
        self._synced = (-1, -1)  # (index size, option count) the arrays were last grown to
        self.phi = np.zeros(0)
        self.opt_src = np.empty(0, dtype=np.int64)
        self.opt_dst = np.empty(0, dtype=np.int64)
        # per (option, label), flat option * L + label: the option reward r_tau and the factor
        # of the bootstrap (gamma while the source configuration stays, 0 once it changed)
        self.opt_rew = np.empty(0, dtype=np.float64)
        self.opt_fac = np.empty(0, dtype=self.dtype)
        self._pair_cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.q_opt = np.empty((self.S, 0, self.O, self.A), dtype=self.dtype)
        self.q_high = np.empty((self.S, 0, self.O), dtype=self.dtype)
        self.qo_store = np.empty((self.S, self.O, 0, self.A), dtype=self.dtype)
        self.qh_store = np.empty((self.S, self.O, 0), dtype=self.dtype)
        self.pair_seed = np.empty(0, dtype=np.int64)
        self.pair_opt = np.empty(0, dtype=np.int64)
        self._ar_s = np.arange(self.S, dtype=np.int64)
        self.cur = np.full(self.S, self.init_id, dtype=np.int64)
        self.option = np.full(self.S, -1, dtype=np.int64)
        self.opt_obs = np.zeros(self.S, dtype=np.int64)
        self.opt_ret = np.zeros(self.S)
        self.opt_t = np.zeros(self.S, dtype=np.int64)
        self.flux = np.zeros(self.S)
        self.updates = np.zeros(self.S, dtype=np.int64)
        self._sync()
        self._observe(self._ar_s, self.cur)
        if h.eager_options:
            self._observe_reachable(setup.horizon)
        self._random = StepUniforms(stream_keys(self.seeds, PURPOSE_ACT), 4)

    # ------------------------------------------------------------------ storage
    def _sync(self) -> None:
        """Grow per-configuration and per-option arrays to the union index and option table."""
        n, n_opt = len(self.index), self.opt_src.shape[0]
        if (n, n_opt) == self._synced:
            return
        self._synced = (n, n_opt)
        self.trans.sync()
        if n > self.ccap:
            cap = max(n, 2 * self.ccap, 16)
            grow = cap - self.ccap
            self.expanded = np.concatenate([self.expanded, np.zeros((self.S, grow), bool)], 1)
            self.expanded_union = np.concatenate([self.expanded_union, np.zeros(grow, bool)])
            self.opt_table = np.concatenate([self.opt_table,
                                             np.full((grow, self.L), -1, dtype=np.int64)])
            self.n_opts = np.concatenate([self.n_opts, np.zeros(grow, dtype=np.int64)])
            self.opt_col = np.concatenate([self.opt_col,
                                           np.zeros((grow, self.L), dtype=np.int64)])
            self.ccap = cap
        if self.setup.potential is not None and self.phi.shape[0] != n:
            self.phi = self.setup.potential.phi(self.index.states, self.index.counters)
        if n_opt > self.ocap:
            cap = max(n_opt, 2 * self.ocap, 16)
            check_memory(self.S * cap * self.O * (self.A + 1) * self.dtype.itemsize,
                         self.memory_budget, self.S, "option Q tables")
            self._grow_q(cap)
            self._pair_cache = None

    def _grow_q(self, cap: int) -> None:
        """Option Q tables for `cap` options, stored [seed, obs, option, action] and
        [seed, obs, option]: one step's updates of a seed (all its options at one obs) touch
        one contiguous block.  `q_opt` / `q_high` view them as [seed, option, obs, ...]."""
        qo, qh = self._table((self.S, self.O, cap, self.A)), self._table((self.S, self.O, cap))
        qo[:, :, : self.ocap], qh[:, :, : self.ocap] = self.qo_store, self.qh_store
        self.qo_store, self.qh_store, self.ocap = qo, qh, cap
        self.q_opt, self.q_high = qo.transpose(0, 2, 1, 3), qh.transpose(0, 2, 1)
        self.qo_a, self.qo_f, self.qh_f = qo.reshape(-1, self.A), qo.reshape(-1), qh.reshape(-1)
        self._pair_cache = None

    def _table(self, shape: tuple[int, ...]) -> np.ndarray:
        """A table filled with q_init (+0.0: np.zeros, calloc'd pages the kernel zeroes)."""
        if self.q_init == 0.0 and not np.signbit(self.q_init):
            return np.zeros(shape, dtype=self.dtype)
        return np.full(shape, self.q_init, dtype=self.dtype)

    def _expand_union(self, cids: np.ndarray) -> None:
        """Create the options of configurations no seed had entered (one per distinct target)."""
        m = self.setup.machine
        for cid in np.unique(cids[~self.expanded_union[cids]]).tolist():
            self.expanded_union[cid] = True
            if m.terminal[self.index.states[cid]]:
                continue
            labels = np.arange(self.L)
            ns, nc, _, _ = m.step_batch(np.full(self.L, self.index.states[cid]),
                                        np.repeat(self.index.counters[cid:cid + 1], self.L, 0),
                                        labels, with_rewards=False)
            succ = np.unique(self.index.add(ns, nc))
            succ = succ[succ != cid]
            if not self.reject_options:  # reward_machines' HRM: falling off is no option
                succ = succ[~m.rejecting[self.index.states[succ]]]
            order = np.argsort(self.index.keys(self.index.states[succ],
                                               self.index.counters[succ]), kind="stable")
            succ = succ[order]
            start = self.opt_src.shape[0]
            self.opt_src = np.concatenate([self.opt_src, np.full(succ.shape, cid)])
            self.opt_dst = np.concatenate([self.opt_dst, succ])
            self._option_label_tables(cid, succ)
            self._sync()
            self.opt_table[cid, : succ.size] = np.arange(start, start + succ.size)
            self.opt_col[cid, : succ.size] = np.arange(start, start + succ.size)
            self.n_opts[cid] = succ.size
            self.width = max(self.width, int(succ.size))
        self._sync()

    def _option_label_tables(self, cid: int, dst: np.ndarray) -> None:
        """Append r_tau and the bootstrap factor over every label of the options cid -> dst.

        An option's reward and whether it ends depend only on (option, label), so they are
        computed once here (the same expressions as the per-step update had) and gathered
        per step.  The successors are the ones `_expand_union` just added: no new ids.
        """
        L = self.L
        nx, rb, _ = self.trans.lookup(np.full(L, cid, dtype=np.int64), np.arange(L))
        changed = nx != cid
        r_opt = rb[None, :] + np.where(changed[None, :],
                                       np.where(nx[None, :] == dst[:, None], self.r_plus,
                                                self.r_minus), 0.0)
        fac = np.broadcast_to(np.where(changed, 0.0, self.gamma).astype(self.dtype),
                              r_opt.shape)
        self.opt_rew = np.concatenate([self.opt_rew, r_opt.reshape(-1)])
        self.opt_fac = np.concatenate([self.opt_fac, fac.reshape(-1)])

    def _observe_reachable(self, horizon: int | None) -> None:
        """Every seed owns the options of every configuration reachable within `horizon` from
        the start (reward_machines' HRM: every RM edge is an option that learns from step 1)."""
        m = self.setup.machine
        if horizon is None:
            raise ValueError(f"eager_options needs a horizon; machine {m.name!r} has none")
        reach = reachable(m, int(horizon))
        if not reach.complete:
            raise ValueError("eager_options: too many reachable configurations")
        cids = self.index.add(reach.states, reach.counters)
        self._sync()
        self._observe(np.repeat(self._ar_s, cids.size), np.tile(cids, self.S))

    def _observe(self, seeds: np.ndarray, cids: np.ndarray) -> None:
        """Seeds entered configurations: those new to a seed give it their options."""
        self._sync()
        fresh = (~self.expanded[seeds, cids]).nonzero()[0]
        if fresh.size == 0:
            return
        s, c = seeds[fresh], cids[fresh]
        self._expand_union(c)
        self.expanded[s, c] = True
        k = self.n_opts[c]
        if k.sum():
            cols = np.arange(self.L)
            take = cols[None, :] < k[:, None]
            self.pair_seed = np.concatenate([self.pair_seed, np.repeat(s, k)])
            self.pair_opt = np.concatenate([self.pair_opt, self.opt_table[c][take]])
            self._pair_counts = np.bincount(self.pair_seed, minlength=self.S)
            self._pair_cache = None

    # ------------------------------------------------------------------ acting
    def epsilon(self, step: int) -> float:
        return self.eps(step)

    def _uniforms(self, t: int) -> np.ndarray:
        """Four U[0,1) per seed for step t: option explore/choice, action explore/choice."""
        return self._random.at(t)

    def _option_values(self, seeds: np.ndarray, cids: np.ndarray, obs: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Q_high of the options of each (seed, configuration) at obs; -inf pads; option ids.

        `width` columns (the most options any configuration has): the padding beyond is -inf
        and never ties with a real option, so picks and maxima equal those over all L columns.
        """
        w = self.width
        opts = self.opt_table[cids, :w]
        if not self.ocap:
            return np.full(opts.shape, -np.inf), opts
        flat = self.opt_col[cids, :w] + ((seeds * self.O + obs) * self.ocap)[:, None]
        return np.where(opts >= 0, self.qh_f[flat], -np.inf), opts

    def _choose(self, need: np.ndarray, obs: np.ndarray, u: np.ndarray, eps: float) -> None:
        """ε-greedy option choice of the seeds `need` (none running, options to choose) at obs."""
        c = self.cur[need]
        vals, opts = self._option_values(need, c, obs)
        kk = np.where(u[:, 0] < eps, (u[:, 1] * self.n_opts[c]).astype(np.int64),
                      pick(vals, u[:, 1]))
        self.option[need] = opts[np.arange(need.size), kk]
        self.opt_obs[need], self.opt_ret[need], self.opt_t[need] = obs, 0.0, 0

    def act(self, obs: np.ndarray, t: int) -> np.ndarray:
        u = self._uniforms(t)
        eps = self.epsilon(t - 1)
        # seeds with no running option in a configuration that has options (none: a trap or
        # a configuration whose every label loops; such seeds act at random, option -1)
        need = ((self.option < 0) & (self.n_opts[self.cur] > 0)).nonzero()[0]
        if need.size:
            self._choose(need, obs[need], u[need], eps)
        has = self.option >= 0
        random = (u[:, 3] * self.A).astype(np.int64)
        if not has.any():
            return random
        rows = (self._ar_s * self.O + obs) * self.ocap + np.maximum(self.option, 0)
        greedy = pick(self.qo_a.take(rows, axis=0), u[:, 3])
        return np.where((u[:, 2] < eps) | ~has, random, greedy)

    # ------------------------------------------------------------------ learning
    def learn(self, obs, actions, next_obs, label_masks, terminated, truncated) -> np.ndarray:
        """One step for every seed; returns whether each seed's machine is now terminal."""
        lab = self.labels[label_masks]
        nxt, r, term = self.trans.lookup(self.cur, lab)
        self._observe(self._ar_s, nxt)  # entered now: its options learn from this step already
        if self.pair_seed.size:
            self._update_options(lab, obs, actions, next_obs, terminated)
        r_high = r
        if self.setup.potential is not None:
            self._sync()
            r_high = r + (self.sg * np.where(term, 0.0, self.phi[nxt]) - self.phi[self.cur])
        self._update_high(nxt, term, r_high, next_obs, terminated, truncated)
        self.cur, self.last_reward = nxt, r
        return term

    def _pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """Index parts of the (seed, option) pairs, cached until the pairs change: (label-table
        base option * L, option * A: the pair's offset in its seed's [seed, obs] block)."""
        if self._pair_cache is None:
            self._pair_cache = (self.pair_opt * self.L, self.pair_opt * self.A)
        return self._pair_cache

    def _update_options(self, lab, obs, actions, next_obs, terminated) -> None:
        """Every (seed, option) pair's counterfactual Q-learning update at once.

        target = r_tau + gamma * [source stays and env goes on] * max Q(next obs), written as
        max Q * factor + r_tau (factor gamma or 0 from the label tables, the env's end zeroing
        the max first): equal bit for bit, as Q stays finite and r_tau is never -0.0.
        """
        ps, po = self.pair_seed, self.pair_opt
        tbase, opt_a = self._pairs()
        key = tbase + lab[ps]
        cap, A = self.ocap, self.A
        seed_obs = self._ar_s * self.O
        boot = rowmax(self.qo_a.take(((seed_obs + next_obs) * cap)[ps] + po, axis=0))
        if terminated.any():
            boot[terminated[ps]] = 0.0
        boot *= self.opt_fac[key]
        r_opt = self.opt_rew[key]
        target = boot + r_opt  # float64 (r_tau is), as r_tau + gamma * boot was
        # one (obs, action) per seed and distinct options: no index repeats
        idx = ((seed_obs + obs) * (cap * A) + actions)[ps] + opt_a
        cur = self.qo_f[idx]
        target -= cur
        target *= self.lr
        target += cur
        self.qo_f[idx] = target
        self.updates += self._pair_counts
        if r_opt.any():  # all-zero adds nothing (flux starts at +0.0)
            self.flux += np.bincount(ps, weights=r_opt, minlength=self.S)

    def _update_high(self, nxt, done, r_high, next_obs, terminated, truncated) -> None:
        """SMDP Q-learning over options for the seeds whose running option ends now.

        Elementwise over all S seeds (a seed without a running option computes values nobody
        reads), so that only the ending seeds are gathered.
        """
        running = self.option >= 0
        if not running.any():
            return
        ret = self.opt_ret + self.gamma ** self.opt_t * r_high
        stay = nxt == self.cur
        stop = done | terminated
        ends = running & (~stay | stop | truncated)
        go = running & ~ends
        self.opt_ret = np.where(go, ret, self.opt_ret)
        self.opt_t += go
        e = ends.nonzero()[0]
        if e.size == 0:
            return
        opt, nobs = self.option[e], next_obs[e]
        own = self.qh_f[(e * self.O + nobs) * self.ocap + opt]
        vals, opts = self._option_values(e, nxt[e], nobs)
        best = np.where(opts[:, 0] >= 0, rowmax(vals), 0.0)
        boot = np.where(stop[e], 0.0, np.where(stay[e], own, best))
        target = ret[e] + self.gamma ** (self.opt_t[e] + 1) * boot
        hi = (e * self.O + self.opt_obs[e]) * self.ocap + opt
        cur = self.qh_f[hi]
        self.qh_f[hi] = cur + self.lr_high * (target - cur)
        self.option[e] = -1

    def begin(self, lanes: np.ndarray) -> None:
        self.cur[lanes] = self.init_id
        self.option[lanes] = -1

    def configurations(self) -> np.ndarray:
        """Per seed: configurations it has entered (those that own its options)."""
        return self.expanded.sum(axis=1)

    def q_bytes(self) -> np.ndarray:
        """Per seed: bytes of its options' rows of both tables."""
        counts = np.bincount(self.pair_seed, minlength=self.S)
        return counts * (self.O * self.A + self.O) * self.dtype.itemsize

    def greedy_policy(self, lane_seed: np.ndarray) -> GreedyOptionLanes:
        return GreedyOptionLanes(self, lane_seed)


class GreedyOptionLanes:
    """Greedy over a seed's options, then greedy within the running one, per evaluation lane."""

    draws = 2  # uniforms per lane and step: option tie-break, action tie-break / random action

    def __init__(self, agent: LockstepHierarchical, lane_seed: np.ndarray):
        self.agent, self.lane_seed = agent, lane_seed
        self.cfg = np.full(lane_seed.shape[0], agent.init_id, dtype=np.int64)
        self.option = np.full(lane_seed.shape[0], -1, dtype=np.int64)

    def act(self, lanes: np.ndarray, obs: np.ndarray, u: np.ndarray) -> np.ndarray:
        a = self.agent
        s, c, opt = self.lane_seed[lanes], self.cfg[lanes], self.option[lanes]
        need = ((opt < 0) & a.expanded[s, c] & (a.n_opts[c] > 0)).nonzero()[0]
        if need.size:
            vals, opts = a._option_values(s[need], c[need], obs[need])
            opt[need] = opts[np.arange(need.size), pick(vals, u[need, 0])]
            self.option[lanes] = opt
        rows = (s * a.O + obs) * a.ocap + np.maximum(opt, 0)
        greedy = pick(a.qo_a.take(rows, axis=0), u[:, 1]) if a.ocap else np.zeros_like(opt)
        return np.where(opt < 0, (u[:, 1] * a.A).astype(np.int64), greedy)

    def advance(self, lanes: np.ndarray, label_masks: np.ndarray) -> None:
        a = self.agent
        nxt, _, _ = a.trans.lookup(self.cfg[lanes], a.labels[label_masks])
        a._sync()
        self.option[lanes[nxt != self.cfg[lanes]]] = -1
        self.cfg[lanes] = nxt
