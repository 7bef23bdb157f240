"""The lockstep tabular engine: S seeds of one algorithm in one process, as numpy batches.

Covers all ten tabular algorithms: the Q-learning family here (QL, CQL, CRM, ql+rs, cql+rs,
crm+rs) and HCRA, HRM, hcra+rs, hrm+rs in `lockstep_hier` (the same loop, options instead of
configurations).

What runs per training step, for all S seeds at once:

* ε-greedy over Q[seed, configuration, observation, :] (float64 as the single-seed learner,
  or float32),
  ties broken uniformly; one vector env step (`cra_lang.envs.vector`);
* the update Q[s, cfg, obs_s, a_s] for every (seed, source configuration) pair in one
  fancy-indexed assignment.  A seed's pairs have distinct configurations and one (obs, action),
  so no index repeats and no `np.add.at` is needed;
* per-seed episode ends (machine terminal, env terminated or truncated) and resets.

Configurations live in one union index shared by the seeds; what a seed learns from stays per
seed: CQL/QL ("seen" sets) keep per-seed seen masks and a seed's counterfactual sources are the
configurations *it* has been in; a configuration it has not seen keeps Q = q_init in its rows
(they are never updated), which is exactly the q_init bootstrap of the single learner.  CRM
ranges over the fixed reachable set of the emulating reward machine, for every seed.

Results do not depend on batching: every random number is a counter-based hash of (seed,
purpose, step) (`lockstep_tables.uniforms`), the env lanes own per-seed generators, and every
array operation is elementwise per seed, so seed k's curve is the same alone or with others.
They are *not* today's process-runner curves (other random streams), but learn alike: fed
the same experience, a seed's Q tables equal the single learner's (tests/rl/test_lockstep.py).

Q is float64 unless the hyperparameter `q_dtype=float32` asks for float32 (half the memory,
the update's arithmetic in float32: curves differ from float64's; docs/benchmarks.md measures
by how much).  Limits: machines with reward terms over features are refused (constant rewards
only: their transitions are cached per (configuration, label)); evaluation uses train_run's
evaluation seeds (1,000,000 + seed × E + i).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cra_lang.envs.vector import VectorLabelledEnv, make_vector_env
from cra_lang.machine.configurations import ConfigurationIndex, reachable
from cra_lang.machine.machine import Machine
from cra_lang.rl.evaluation import area_under_curve, steps_to_solve
from cra_lang.rl.presets import TabularHyper
from cra_lang.rl.registry import ALGORITHMS, TABULAR, TabularVariant, names
from cra_lang.rl.tabular.common import EpsilonSchedule
from cra_lang.rl.tabular.lockstep_tables import (
    PURPOSE_ACT,
    PURPOSE_EVAL,
    RANDOM_BLOCK,
    ActDraws,
    Transitions,
    check_memory,
    label_table,
    pick,
    rowmax,
    stream_keys,
    subkeys,
    uniforms,
)

EVAL_SEED_BASE = 1_000_000  # evaluation seeds as train_run: base + seed * episodes + i
INPLACE_MIN = 4096  # update arrays from this size on are worked in place (fewer temporaries)


@dataclass(frozen=True)
class Setup:
    """What one algorithm learns on, built once for all seeds."""

    algo: str
    task: Machine
    machine: Machine  # the machine learned on (task, emulating RM or trap-state CRA)
    potential: Any
    counterfactual: bool
    fixed: bool  # True: the reachable set (CRM); False: per-seed seen sets
    horizon: int | None
    hyper: TabularHyper
    hierarchical: bool = False  # HCRA/HRM: options (lockstep_hier)


def build_setup(config: Any, algo: str) -> Setup:
    """The learning machine and potential of `algo`, exactly as the registry builds them."""
    from cra_lang.api import compile as compile_spec
    from cra_lang.api import load
    from cra_lang.rl.shaping import learning_machine

    variant = lockstep_variant(algo)
    if variant is None:
        raise ValueError(f"the lockstep engine runs the tabular algorithms "
                         f"({', '.join(names(TABULAR))}); {algo!r} needs the process engine")
    cf, emulating, shaping, hier = (variant.counterfactual, variant.emulating, variant.shaping,
                                    variant.hierarchical)
    hyper = TabularHyper(**config.hypers[algo])
    task = compile_spec(load(config.spec_text, file=config.spec_path,
                             params=getattr(config, "params", None)))
    machine, pot = learning_machine(task, emulating, shaping, hyper.shaping_gamma or hyper.gamma,
                                    hyper.omega, hyper.trap_penalty,
                                    hyper.rm_horizon or task.horizon)
    return Setup(algo, task, machine, pot, cf, emulating and not hier,
                 machine.horizon or task.horizon, hyper, hier)


def lockstep_variant(algo: str) -> TabularVariant | None:
    """The registry's variant of `algo` when the engine runs it (a built-in tabular one)."""
    spec = ALGORITHMS.get(algo)
    if spec is None or spec.family != TABULAR or spec.builder is not None:
        return None
    return spec.variant


def _initial_index(setup: Setup) -> tuple[ConfigurationIndex, int]:
    """The union index and how many of its ids are counterfactual sources' candidates."""
    m = setup.machine
    if setup.fixed:
        if setup.horizon is None:
            raise ValueError(f"machine {m.name!r} declares no horizon for its reachable set")
        reach = reachable(m, int(setup.horizon))
        if not reach.complete:
            raise ValueError("too many reachable configurations for the lockstep engine")
        return ConfigurationIndex.from_arrays(m, reach.states, reach.counters), len(reach)
    index = ConfigurationIndex(m)
    u0, c0 = m.initial()
    index.add(np.array([u0]), np.array([c0], dtype=np.int64).reshape(1, -1))
    return index, -1


def q_dtype(hyper: Any) -> np.dtype:
    """The Q tables' dtype of a `TabularHyper` (`q_dtype`, float64 unless it says float32)."""
    return np.dtype(getattr(hyper, "q_dtype", "float64"))


def configuration_bound(setup: Setup, max_steps: int) -> int:
    """An upper bound on the union index size: configurations within one episode + 1 step."""
    m = setup.machine
    depth = max_steps + 1 if max_steps > 0 else int(setup.horizon or 0) + 1
    reach = reachable(m, depth, max_configs=2_000_000)
    return len(reach) + 1


@dataclass(frozen=True)
class MemoryModel:
    """The engine's memory bound for one algorithm: `fixed` + seeds × `per_seed` bytes.

    `exact` when the configurations are enumerated before training (CRM's emulating RM, or a
    caller-given count); otherwise the bound is over every configuration reachable within one
    episode, which counting machines rarely meet, and the tables are checked as they grow.
    """

    fixed: int
    per_seed: int
    exact: bool
    configurations: int = 0  # the union index bound the figures count (+1, a spare row)
    horizon: int | None = None  # the learning machine's horizon (rm_horizon for CRM)


def memory_model(config: Any, algo: str, configurations: int | None = None) -> MemoryModel:
    """The engine's memory bound for `algo` (see `memory_bytes` and `MemoryModel`).

    Building it compiles the learning machine and bounds its configurations, which can take
    seconds (an emulating RM, a long-horizon reachability bound): callers that size several
    chunks compute it once.
    """
    setup = build_setup(config, algo)
    env = make_vector_env(config.env_id, config.env_kwargs, 1)
    n_cfg = configuration_bound(setup, env.max_steps) if configurations is None else \
        int(configurations) + 1
    item = q_dtype(setup.hyper).itemsize  # 8 (float64) or 4 (q_dtype=float32)
    per_cfg_seed = env.n_obs * env.n_actions * item + 1 + 16  # Q row, seen flag, a pair
    if setup.hierarchical:  # up to one option per label, each with a low and a high row
        per_cfg_seed = setup.machine.num_labels * (env.n_obs * (env.n_actions + 1) * item
                                                   + 16) + 1
    lanes_per_seed = 1 + config.eval_episodes
    tables = n_cfg * setup.machine.num_labels * 17 * 2
    return MemoryModel(int(tables + RANDOM_BLOCK * 32),
                       int(n_cfg * per_cfg_seed + lanes_per_seed * 64),
                       bool(setup.fixed) or configurations is not None, int(n_cfg),
                       setup.machine.horizon or setup.horizon)


def memory_bytes(config: Any, algo: str, n_seeds: int, configurations: int | None = None) -> int:
    """Upper bound on the engine's memory for `n_seeds` seeds of `algo` (so callers can chunk).

    Dominated by Q: seeds × configurations × observations × actions × 8 bytes (float64, 4 with
    `q_dtype=float32`; HCRA/HRM:
    up to one option per label and configuration, each a row of both tables).  The union
    configuration count is bounded by those reachable within one episode plus one step, or is
    `configurations` when the caller knows better (e.g. from an earlier run's curves).  The
    reachability bound is tight for LetterWorld (203 for anbcn) but very loose for counting
    machines over long episodes (OfficeWorldMail: millions, where runs meet a few hundred).
    """
    model = memory_model(config, algo, configurations)
    return model.fixed + n_seeds * model.per_seed


def seeds_that_fit(config: Any, algo: str, budget_bytes: int,
                   configurations: int | None = None,
                   model: MemoryModel | None = None) -> int:
    """The largest number of seeds whose `memory_bytes` stays within `budget_bytes` (>= 0)."""
    m = model or memory_model(config, algo, configurations)
    return max(0, int((budget_bytes - m.fixed) // max(m.per_seed, 1)))


class LockstepQ:
    """QL / CQL / CRM (+RS) for S seeds at once; see the module docstring.

    Storage: Q lives as one array [seed, observation, configuration, action] (`q_store`), so a
    step's updates of one seed — every configuration at one observation — touch one contiguous
    block instead of one page per configuration (CRM over OfficeWorldMail's emulating RM:
    1,919 configurations, 2.6 GB of float64 Q for 100 seeds).  `q` is the same memory viewed
    as [seed, configuration, observation, action]; `qf` / `qa` are flat / per-row views.
    """

    def __init__(self, setup: Setup, seeds: Sequence[int], env: VectorLabelledEnv,
                 total_steps: int, *, memory_budget: int | None = None):
        h = setup.hyper
        self.memory_budget = memory_budget
        self.setup, self.seeds = setup, np.asarray(list(seeds), dtype=np.int64)
        self.S, self.O, self.A = len(self.seeds), env.n_obs, env.n_actions
        self.gamma, self.lr, self.q_init = float(h.gamma), float(h.lr), float(h.q_init)
        self.dtype = q_dtype(h)
        self.eps = EpsilonSchedule(float(h.eps_start), float(h.eps_end),
                                   int(h.eps_decay_fraction * total_steps))
        sg = h.gamma if h.shaping_gamma is None else h.shaping_gamma
        self.index, self.n_fixed = _initial_index(setup)
        self.trans = Transitions(setup.machine, self.index, setup.potential, sg,
                                 discount=self.gamma, dtype=self.dtype)
        self.labels = label_table(setup.machine, env.propositions)
        self.cap = 0
        self.q_store = np.empty(0, dtype=self.dtype)
        self.seen = np.zeros((self.S, 0), dtype=bool)
        self._ar_s = np.arange(self.S, dtype=np.int64)
        self._seed_obs = self._ar_s * self.O  # seed -> its first [seed, obs] row
        self._grow()
        u0, c0 = setup.machine.initial()
        self.init_id = int(self.index.lookup(np.array([u0]),
                                             np.array([c0], dtype=np.int64).reshape(1, -1))[0])
        self.cur = np.full(self.S, self.init_id, dtype=np.int64)
        self.flux = np.zeros(self.S)
        self._updates = np.zeros(self.S, dtype=np.int64)
        self._pending, self._pending_steps = self._updates, 0  # counts added per step, lazily
        self._ones = np.ones(self.S, dtype=np.int64)
        # operands as 1-element arrays: numpy takes them faster than Python scalars (and a
        # float32 one rounds lr as float32 arithmetic with the Python float would)
        self._L1 = np.array([self.trans.n_labels], dtype=np.int64)
        self._lr1 = np.array([self.lr], dtype=self.dtype)
        self._init_pairs()
        self._draws = ActDraws(stream_keys(self.seeds, PURPOSE_ACT), self.A, self.eps)

    # ------------------------------------------------------------------ storage
    def _grow(self) -> None:
        """Make Q (and the seen masks) cover every id of the union index (capacity doubling)."""
        n = len(self.index)
        if n <= self.cap:
            return
        cap = max(n, 2 * self.cap, 8)
        item = self.dtype.itemsize
        check_memory(self.S * cap * (self.O * self.A * item + 1), self.memory_budget, self.S,
                     "Q tables")
        shape = (self.S, self.O, cap, self.A)
        # q_init 0: calloc'd pages, zeroed by the kernel when first touched, not by a full pass
        q = np.zeros(shape, dtype=self.dtype) if self.q_init == 0.0 else \
            np.full(shape, self.q_init, dtype=self.dtype)
        seen = np.zeros((self.S, cap), dtype=bool)
        if self.cap:
            q[:, :, : self.cap] = self.q_store
            seen[:, : self.cap] = self.seen
        self.q_store, self.cap = q, cap
        self.q = q.transpose(0, 2, 1, 3)  # [seed, configuration, observation, action]
        self.qf, self.qa = q.reshape(-1), q.reshape(-1, self.A)
        self.seen, self.seenf = seen, seen.reshape(-1)
        self._seed_rows = self._ar_s * cap  # seed -> its first seen-mask entry
        self._cap1 = np.array([cap], dtype=np.int64)
        self._capA1 = np.array([cap * self.A], dtype=np.int64)
        self._pair_cache = None

    def _init_pairs(self) -> None:
        """Counterfactual sources: (seed, configuration) pairs, per seed in first-seen order."""
        live = ~self.trans.is_terminal
        if self.setup.fixed:
            ids = np.flatnonzero(live[: self.n_fixed])
            self.pair_seed = np.repeat(self._ar_s, ids.size)
            self.pair_cfg = np.tile(ids, self.S)
            self._fixed_ids = ids  # every seed has the same sources: a (seed, id) grid
        else:
            self.seen[:, self.init_id] = True
            ok = bool(live[self.init_id])
            self.pair_seed = self._ar_s.copy() if ok else np.empty(0, dtype=np.int64)
            self.pair_cfg = np.full(self.pair_seed.size, self.init_id, dtype=np.int64)
            self._fixed_ids = None
        self._pair_cache = None

    def _pairs(self) -> tuple[Any, Any, Any, Any]:
        """Index parts of the counterfactual pairs, cached until the pairs or Q's capacity change:
        (seed gather, transition-key base, Q offset within the seed's obs row, counts).

        For a fixed set (CRM) the pairs are the grid seeds x ids: the seed gather is None and
        the other parts broadcast as (1, ids) against per-seed (S, 1) columns, no gathers.
        """
        if self._pair_cache is None:
            L, counts = self.trans.n_labels, np.bincount(self.pair_seed, minlength=self.S)
            if self._fixed_ids is not None:
                ids = self._fixed_ids[None, :]
                self._pair_cache = (None, ids * L, ids * self.A, counts)
            else:
                self._pair_cache = (self.pair_seed, self.pair_cfg * L, self.pair_cfg * self.A,
                                    counts)
        return self._pair_cache

    # ------------------------------------------------------------------ acting
    def epsilon(self, step: int) -> float:
        return self.eps(step)

    def act(self, obs: np.ndarray, t: int) -> np.ndarray:
        """ε-greedy actions for step t (1-based, as the single learner's step count + 1).

        Seed s explores when u0 < ε(t - 1) and then takes floor(u1 · A); otherwise the greedy
        action, ties broken by u1 (the draws of (s, t): `ActDraws`).  Read-only result.
        """
        d = self._draws
        j = d.at(t)
        mode = d.mode[j]
        if mode == ActDraws.ALL:  # nothing greedy to compute (often, early, for few seeds)
            return d.random[j]
        rows = (self._seed_obs + obs) * self._cap1 + self.cur
        greedy = pick(self.qa.take(rows, axis=0), d.u1[j])
        if mode == ActDraws.NONE:
            return greedy
        return np.where(d.explore[j], d.random[j], greedy)

    # ------------------------------------------------------------------ learning
    def learn(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray,
              label_masks: np.ndarray, terminated: np.ndarray,
              truncated: np.ndarray | None = None) -> np.ndarray:
        """One step for every seed; returns whether each seed's machine is now terminal."""
        lab = self.labels[label_masks]
        trans = self.trans
        key = self.cur * self._L1 + lab
        nxt = trans.next_ids(key)
        self._grow()
        if not self.setup.fixed:  # seen now, so a source already in this step (as today)
            self._see(nxt)
        if self.setup.counterfactual:
            self._update_pairs(lab, obs, actions, next_obs, terminated)
        else:
            if self.setup.fixed:  # outside the fixed set: no update (as the single learner)
                ps = (self.cur < self.n_fixed).nonzero()[0]
                self._update(ps, self.cur[ps], nxt[ps], key[ps], obs, actions, next_obs,
                             terminated)
            else:
                self._update(self._ar_s, self.cur, nxt, key, obs, actions, next_obs, terminated)
        self.last_reward = trans.reward[key]
        self.cur = nxt
        return trans.is_terminal[nxt]

    def _target(self, boot: np.ndarray, keys: Any, rew: np.ndarray,
                stop_env: np.ndarray | None) -> np.ndarray:
        """r + γ·(0 if the episode stops else boot) for transition `keys` (`boot` is consumed).

        Written as boot·γ[not terminal] + r, equal bit for bit (Transitions stores +0.0 for a
        zero reward, and finite boot·0 + r == r then).  `rew`: the rewards at `keys` (float64).
        Small arrays (a few seeds) take out-of-place expressions, which numpy runs faster
        than in-place ones at these sizes; large ones (CRM's pairs) work in place.
        """
        if stop_env is not None:
            boot[stop_env] = 0.0
        tr = self.trans
        factor = tr.factor[keys]
        rew = rew if tr.reward_q is tr.reward else tr.reward_q[keys]
        if boot.size < INPLACE_MIN:
            return boot * factor + rew
        boot *= factor
        boot += rew
        return boot

    def _apply(self, idx: Any, target: np.ndarray) -> None:
        """Q[idx] += lr (target - Q[idx]) (no index repeats: one pair per (seed, config));
        the same operations in place or not (see `_target`)."""
        cur = self.qf[idx]
        if target.size < INPLACE_MIN:
            self.qf[idx] = (target - cur) * self._lr1 + cur
            return
        target -= cur
        target *= self.lr
        target += cur
        self.qf[idx] = target

    def _count(self, counts: np.ndarray) -> None:
        """Add `counts` to the per-seed update counts (summed lazily while they repeat)."""
        if counts is not self._pending:
            self._flush_counts()
            self._pending = counts
        self._pending_steps += 1

    def _flush_counts(self) -> None:
        if self._pending_steps:
            self._updates += self._pending * self._pending_steps
            self._pending_steps = 0

    @property
    def updates(self) -> np.ndarray:
        """Per seed: Q updates so far (as the single learner counts them)."""
        self._flush_counts()
        return self._updates

    def _update_pairs(self, lab, obs, actions, next_obs, terminated) -> None:
        """The counterfactual update: every (seed, source configuration) pair at once."""
        gather, kbase, cfg_a, counts = self._pairs()
        grid = gather is None  # the fixed set: per-seed columns broadcast against the ids
        keys = kbase + (lab[:, None] if grid else lab[gather])
        nid = self.trans.next_ids(keys)
        self._grow()  # new successors may grow Q: offsets below use the capacity after it
        so = self._seed_obs
        nrow = (so + next_obs) * self._cap1  # per seed: [seed, next obs, config 0] row
        orow = (so + obs) * self._capA1 + actions  # flat [seed, obs, config 0, action]
        stop = None
        if grid:
            nrow, orow = nrow[:, None], orow[:, None]
            if np.count_nonzero(terminated):  # (count_nonzero: cheaper than any())
                stop = np.broadcast_to(terminated[:, None], keys.shape)
        else:
            nrow, orow = nrow[gather], orow[gather]
            if np.count_nonzero(terminated):
                stop = terminated[gather]
        rew = self.trans.reward[keys]
        boot = rowmax(self.qa.take(nrow + nid, axis=0))
        self._apply(orow + cfg_a, self._target(boot, keys, rew, stop))
        if np.count_nonzero(rew):  # all-zero adds nothing (flux starts at +0.0)
            w = rew.reshape(-1) if grid else rew
            self.flux = self.flux + np.bincount(self.pair_seed, weights=w, minlength=self.S)
        self._count(counts)

    def _update(self, ps, pc, nid, keys, obs, actions, next_obs, terminated) -> None:
        """Q[s, c, obs_s, a_s] += lr (target - Q) for the seeds ps in configurations pc."""
        so = self._seed_obs
        if ps is not self._ar_s:  # a subset of the seeds (outside a fixed set: no update)
            so, obs, actions, next_obs, terminated = so[ps], obs[ps], actions[ps], \
                next_obs[ps], terminated[ps]
        boot = rowmax(self.qa.take((so + next_obs) * self._cap1 + nid, axis=0))
        stop = terminated if np.count_nonzero(terminated) else None
        rew = self.trans.reward[keys]
        idx = ((so + obs) * self._cap1 + pc) * self.A + actions
        self._apply(idx, self._target(boot, keys, rew, stop))
        if np.count_nonzero(rew):
            self.flux += np.bincount(ps, weights=rew, minlength=self.S)
        self._count(self._ones if ps is self._ar_s else np.bincount(ps, minlength=self.S))

    def _see(self, ids: np.ndarray) -> None:
        """Mark each seed's new configuration seen; live ones become counterfactual sources."""
        flat = self._seed_rows + ids
        was = self.seenf[flat]
        if np.count_nonzero(was) == was.size:  # the usual step: nothing new
            return
        self.trans.sync()
        fresh = (~was).nonzero()[0]
        self.seenf[flat[fresh]] = True
        if self.setup.counterfactual:
            src = fresh[~self.trans.is_terminal[ids[fresh]]]
            if src.size:
                self.pair_seed = np.concatenate([self.pair_seed, src])
                self.pair_cfg = np.concatenate([self.pair_cfg, ids[src]])
                self._pair_cache = None

    def begin(self, mask: np.ndarray) -> None:
        self.cur[mask] = self.init_id

    def q_bytes(self) -> np.ndarray:
        """Per seed: bytes of the Q rows of its configurations (as the single learner counts)."""
        return self.configurations() * (self.O * self.A * self.dtype.itemsize)

    def configurations(self) -> np.ndarray:
        """Per seed: configurations in its set (seen ones, or the whole fixed set)."""
        if self.setup.fixed:
            return np.full(self.S, self.n_fixed, dtype=np.int64)
        return self.seen.sum(axis=1)

    # ------------------------------------------------------------------ greedy evaluation
    def greedy_policy(self, lane_seed: np.ndarray) -> GreedyLanes:
        return GreedyLanes(self, lane_seed)


class GreedyLanes:
    """The greedy policies of a `LockstepQ`, one evaluation lane per (seed, episode)."""

    draws = 1  # uniforms per lane and step: the tie-break

    def __init__(self, agent: LockstepQ, lane_seed: np.ndarray):
        self.agent, self.lane_seed = agent, lane_seed
        self.lane_obs = lane_seed * agent.O
        self.cfg = np.full(lane_seed.shape[0], agent.init_id, dtype=np.int64)

    def act(self, lanes: np.ndarray, obs: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Greedy actions of `lanes` (ties broken by u[:, 0]); Q is only read."""
        a = self.agent
        rows = (self.lane_obs[lanes] + obs) * a.cap + self.cfg[lanes]
        return pick(a.qa.take(rows, axis=0), u[:, 0])

    def advance(self, lanes: np.ndarray, label_masks: np.ndarray) -> None:
        a = self.agent
        nxt, _, _ = a.trans.lookup(self.cfg[lanes], a.labels[label_masks])
        a._grow()
        self.cfg[lanes] = nxt


class TaskTracker:
    """The task machine's configurations (success, return), batched, for any lane set."""

    def __init__(self, task: Machine, propositions: Sequence[str]):
        self.task = task
        self.index = ConfigurationIndex(task)
        u0, c0 = task.initial()
        self.init_id = int(self.index.add(np.array([u0]),
                                          np.array([c0], dtype=np.int64).reshape(1, -1))[0])
        self.trans = Transitions(task, self.index)
        self.labels = label_table(task, propositions)

    def step(self, ids: np.ndarray, label_masks: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(next ids, rewards, terminal, accepting) of one step of the given lanes."""
        nid, r, term = self.trans.lookup(ids, self.labels[label_masks])
        self.trans.sync()
        return nid, r, term, self.task.accepting[self.index.states[nid]]

    def advance(self, ids: np.ndarray, label_masks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(next ids, rewards) of one step of the given lanes: what a training step needs."""
        key = ids * self.trans.n_labels + self.labels[label_masks]
        return self.trans.next_ids(key), self.trans.reward[key]


def _evaluate(agent: Any, tracker: TaskTracker, env: VectorLabelledEnv,
              eval_seeds: np.ndarray, episodes: int, t: int) -> dict[str, np.ndarray]:
    """Greedy episodes for every seed on its evaluation seeds, all lanes batched."""
    S, n = agent.S, env.num_envs
    lane_seed = np.repeat(np.arange(S, dtype=np.int64), episodes)
    keys = subkeys(subkeys(stream_keys(agent.seeds, PURPOSE_EVAL), t)[lane_seed],
                   np.tile(np.arange(episodes), S))
    obs = env.reset(seeds=eval_seeds)
    policy = agent.greedy_policy(lane_seed)
    tcfg = np.full(n, tracker.init_id, dtype=np.int64)
    ret, length = np.zeros(n), np.zeros(n, dtype=np.int64)
    ok, active = np.zeros(n, dtype=bool), np.ones(n, dtype=bool)
    j = 0
    while active.any():
        lanes = np.flatnonzero(active)
        k = policy.draws
        u = uniforms(keys[lanes], np.arange(k * j, k * (j + 1)))
        actions = np.zeros(n, dtype=np.int64)
        actions[lanes] = policy.act(lanes, obs[lanes], u)
        obs, masks, term, trunc = env.step(actions, mask=active)
        j += 1
        tn, r, tterm, acc = tracker.step(tcfg[lanes], masks[lanes])
        tcfg[lanes] = tn
        ret[lanes] += r
        length[lanes] += 1
        policy.advance(lanes, masks[lanes])
        fin = tterm | term[lanes] | trunc[lanes]
        ok[lanes[fin]] = (acc[fin] if not tracker.task.continuing  # success by return
                          else tracker.task.succeeded(None, ret[lanes[fin]]))
        active[lanes[fin]] = False
    okm = ok.reshape(S, episodes)
    lens = length.reshape(S, episodes).astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        succ_len = np.where(okm.any(1), (lens * okm).sum(1) / okm.sum(1), np.nan)
    return {"success": okm.mean(1), "ret": ret.reshape(S, episodes).mean(1),
            "length": lens.mean(1), "success_length": succ_len}


class _Curves:
    """Per-seed learning curves in `cra_lang.experiments.run.train_run`'s layout."""

    KEYS = ("steps", "success", "eval_return", "eval_length", "eval_success_length",
            "train_return", "train_success", "episodes", "wall", "flux")

    def __init__(self, S: int):
        self.S = S
        self.data = [{k: [] for k in self.KEYS} for _ in range(S)]
        self.ret_sum, self.succ_sum = np.zeros(S), np.zeros(S)
        self.count, self.episodes = np.zeros(S, dtype=np.int64), np.zeros(S, dtype=np.int64)
        self.last_flux, self.last_step = np.zeros(S), 0

    def episode_ends(self, lanes: np.ndarray, returns: np.ndarray, success: np.ndarray) -> None:
        """Episodes of `lanes` (distinct seed indices) ended with these returns and successes."""
        self.ret_sum[lanes] += returns
        self.succ_sum[lanes] += success
        self.count[lanes] += 1
        self.episodes[lanes] += 1

    def record(self, t: int, res: dict[str, np.ndarray], flux: np.ndarray, wall: float) -> None:
        span = max(t - self.last_step, 1)
        fl = (flux - self.last_flux) / span
        for s, c in enumerate(self.data):
            n = int(self.count[s])
            sl = float(res["success_length"][s])
            c["steps"].append(t)
            c["success"].append(float(res["success"][s]))
            c["eval_return"].append(float(res["ret"][s]))
            c["eval_length"].append(float(res["length"][s]))
            c["eval_success_length"].append(None if np.isnan(sl) else sl)
            c["train_return"].append(float(self.ret_sum[s] / n) if n else None)
            c["train_success"].append(float(self.succ_sum[s] / n) if n else None)
            c["episodes"].append(int(self.episodes[s]))
            c["wall"].append(wall)
            c["flux"].append(float(fl[s]))
        self.last_flux, self.last_step = flux.copy(), t
        self.ret_sum[:], self.succ_sum[:], self.count[:] = 0.0, 0.0, 0


def train_lockstep(config: Any, algo: str, seeds: Sequence[int],
                   progress: Callable[[int], None] | None = None, *,
                   batched_env: bool = True,
                   memory_budget: int | None = None) -> list[dict[str, Any]]:
    """Train `algo` for every seed in lockstep; one curve dict per seed (train_run's layout).

    `config` is a `cra_lang.experiments.run.ExperimentConfig` (read: spec_text, spec_path,
    env_id, env_kwargs, hypers[algo], steps, eval_every, eval_episodes).  `progress(t)` is
    called after each evaluation with the step every seed has reached.  `batched_env=False`
    steps ordinary gymnasium environments (`GenericVectorEnv`) even where a batched one exists
    (slower; the same results, which the tests check).  `memory_budget` (bytes) caps the Q
    tables as they grow: past it, `LockstepMemoryError` says how many seeds would fit.
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        return []
    setup = build_setup(config, algo)
    S, E = len(seeds), int(config.eval_episodes)
    env = make_vector_env(config.env_id, config.env_kwargs, S, batched=batched_env)
    eval_env = make_vector_env(config.env_id, config.env_kwargs, S * E, batched=batched_env)
    if setup.hierarchical:
        from cra_lang.rl.tabular.lockstep_hier import LockstepHierarchical

        agent: Any = LockstepHierarchical(setup, seeds, env, config.steps,
                                          memory_budget=memory_budget)
    else:
        agent = LockstepQ(setup, seeds, env, config.steps, memory_budget=memory_budget)
    tracker = TaskTracker(setup.task, env.propositions)
    eval_seeds = np.array([EVAL_SEED_BASE + s * E + i for s in seeds for i in range(E)])
    curves = _Curves(S)
    start = time.perf_counter()

    def record(t: int) -> None:
        res = _evaluate(agent, tracker, eval_env, eval_seeds, E, t)
        curves.record(t, res, agent.flux, time.perf_counter() - start)
        if progress is not None and t > 0:
            progress(t)

    record(0)
    _train_steps(agent, env, tracker, setup, curves, env.reset(seeds=seeds), int(config.steps),
                 int(config.eval_every), record)
    wall = time.perf_counter() - start
    return _finish(config, algo, seeds, agent, curves, wall)


def _train_steps(agent: Any, env: VectorLabelledEnv, tracker: TaskTracker, setup: Setup,
                 curves: _Curves, obs: np.ndarray, steps: int, eval_every: int,
                 record: Callable[[int], None]) -> None:
    """Steps 1..`steps` of every seed from `obs`: act, env step, learn, episode ends and
    resets, `record(t)` every `eval_every` steps and at the last."""
    S = agent.S
    # the task machine is the learned one (QL, CQL): its rewards and configurations are shared
    shared = setup.machine is setup.task and setup.potential is None
    tcfg = np.full(S, tracker.init_id, dtype=np.int64)
    ep_ret = np.zeros(S)
    act, env_step, learn, terminates = agent.act, env.step, agent.learn, env.terminates
    for t in range(1, steps + 1):
        actions = act(obs, t)
        nxt, masks, term, trunc = env_step(actions)
        m_done = learn(obs, actions, nxt, masks, term, trunc)
        if shared:
            r = agent.last_reward
        else:
            tcfg, r = tracker.advance(tcfg, masks)
        if np.count_nonzero(r):  # + 0.0 changes no return (returns are never -0.0)
            ep_ret += r
        done = m_done | trunc
        if terminates:
            done |= term
        d = done.nonzero()[0]
        if d.size:
            states = agent.index.states[agent.cur[d]] if shared else \
                tracker.index.states[tcfg[d]]
            r = ep_ret[d]
            curves.episode_ends(d, r, setup.task.succeeded(states, r))
            nxt[d] = env.reset_lanes(d)
            agent.begin(d)
            tcfg[d] = tracker.init_id
            ep_ret[d] = 0.0
        obs = nxt
        if t % eval_every == 0 or t == steps:
            record(t)


def _finish(config: Any, algo: str, seeds: list[int], agent: Any, curves: _Curves,
            wall: float) -> list[dict[str, Any]]:
    n_cfg, q_bytes = agent.configurations(), agent.q_bytes()
    out = []
    for s, seed in enumerate(seeds):
        c = curves.data[s]
        out.append({
            "algo": algo, "seed": seed, "complete": True, **c,
            "steps_to_solve": steps_to_solve(c["steps"], c["success"]),
            "final_success": c["success"][-1],
            "auc": area_under_curve(c["steps"], c["success"]),
            "wall_time": wall,  # of the whole batch: every seed ran for all of it
            "steps_per_second": config.steps / wall if wall > 0 else None,
            "agent": {"configurations": int(n_cfg[s]),
                      "q_bytes": int(q_bytes[s]),
                      "updates": int(agent.updates[s]), "engine": "lockstep"},
        })
    return out


__all__ = [
    "LockstepQ",
    "MemoryModel",
    "Setup",
    "build_setup",
    "lockstep_variant",
    "memory_bytes",
    "memory_model",
    "seeds_that_fit",
    "train_lockstep",
]
