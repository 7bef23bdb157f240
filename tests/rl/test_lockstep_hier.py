"""The lockstep HCRA/HRM engine's batched steps equal their plain per-step formulas, bit for bit.

`Reference` is the engine with act and both updates written as the formulas read (every option
over all L label columns, the option reward and its end recomputed from the machine each step,
r_τ + γ·(0 if ended else max Q), Q indexed [seed, option, obs, action]); the engine gathers them
from per-option label tables, over `width` columns, in its [seed, obs, option, action] layout.
Driven on the same environments, both must choose the same actions and end with equal tables.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cra_lang.envs.vector import make_vector_env
from cra_lang.experiments.run import ExperimentConfig
from cra_lang.rl.presets import get_preset
from cra_lang.rl.tabular.lockstep import build_setup
from cra_lang.rl.tabular.lockstep_hier import LockstepHierarchical
from cra_lang.rl.tabular.lockstep_tables import pick

ROOT = Path(__file__).resolve().parents[2]


class Reference(LockstepHierarchical):
    """The engine's steps as plain formulas (see the module docstring)."""

    def act(self, obs: np.ndarray, t: int) -> np.ndarray:
        u, eps = self._uniforms(t), self.epsilon(t - 1)
        need = (self.option < 0).nonzero()[0]
        if need.size:
            c = self.cur[need]
            k = self.n_opts[c]
            opts = self.opt_table[c]  # all L columns, -1 padded
            vals = self.q_high[need[:, None], np.maximum(opts, 0), obs[need][:, None]]
            vals = np.where(opts >= 0, vals, -np.inf)
            kk = np.where(u[need, 0] < eps, (u[need, 1] * k).astype(np.int64),
                          pick(vals, u[need, 1]))
            chosen = opts[np.arange(need.size), np.minimum(kk, self.L - 1)]
            self.option[need] = np.where(k > 0, chosen, -1)
            self.opt_obs[need], self.opt_ret[need], self.opt_t[need] = obs[need], 0.0, 0
        has = self.option >= 0
        random = (u[:, 3] * self.A).astype(np.int64)
        if not has.any():
            return random
        greedy = pick(self.q_opt[self._ar_s, np.maximum(self.option, 0), obs], u[:, 3])
        return np.where((u[:, 2] < eps) | ~has, random, greedy)

    def _update_options(self, lab, obs, actions, next_obs, terminated) -> None:
        ps, po = self.pair_seed, self.pair_opt
        src, dst = self.opt_src[po], self.opt_dst[po]
        nx, rb, _ = self.trans.lookup(src, lab[ps])
        changed = nx != src
        r_opt = rb + np.where(changed, np.where(nx == dst, self.r_plus, self.r_minus), 0.0)
        cont = ~changed & ~terminated[ps]
        boot = np.where(cont, self.q_opt[ps, po, next_obs[ps]].max(axis=1), 0.0)
        at = (ps, po, obs[ps], actions[ps])
        cur = self.q_opt[at]
        self.q_opt[at] = cur + self.lr * (r_opt + self.gamma * boot - cur)
        self.updates += np.bincount(ps, minlength=self.S)
        self.flux += np.bincount(ps, weights=r_opt, minlength=self.S)

    def _update_high(self, nxt, done, r_high, next_obs, terminated, truncated) -> None:
        rs = (self.option >= 0).nonzero()[0]
        if rs.size == 0:
            return
        ret = self.opt_ret[rs] + self.gamma ** self.opt_t[rs] * r_high[rs]
        ends = (nxt[rs] != self.cur[rs]) | done[rs] | terminated[rs] | truncated[rs]
        go = rs[~ends]
        self.opt_ret[go], self.opt_t[go] = ret[~ends], self.opt_t[go] + 1
        e = rs[ends]
        if e.size == 0:
            return
        opt, nobs = self.option[e], next_obs[e]
        own = self.q_high[e, opt, nobs]
        opts = self.opt_table[nxt[e]]
        vals = np.where(opts >= 0, self.q_high[e[:, None], np.maximum(opts, 0), nobs[:, None]],
                        -np.inf)
        best = np.where((opts >= 0).any(1), vals.max(axis=1), 0.0)
        boot = np.where(done[e] | terminated[e], 0.0, np.where(nxt[e] == self.cur[e], own, best))
        target = ret[ends] + self.gamma ** (self.opt_t[e] + 1) * boot
        cur = self.q_high[e, opt, self.opt_obs[e]]
        self.q_high[e, opt, self.opt_obs[e]] = cur + self.lr_high * (target - cur)
        self.option[e] = -1


def _config(spec: str, env_id: str, algo: str, preset: str, steps: int, **hyper
            ) -> ExperimentConfig:
    path = ROOT / "specs" / spec
    h = replace(get_preset(preset).hyper(algo), **hyper).to_dict()
    return ExperimentConfig(str(path), path.read_text(), env_id, (algo,), preset, {algo: h},
                            steps, 1)


def _drive(cls: type, cfg: ExperimentConfig, algo: str, seeds: list[int]
           ) -> tuple[LockstepHierarchical, list[np.ndarray], int]:
    """Train `cls` as train_lockstep does (its own ε-greedy acts): the agent, every step's
    actions, and the seed-steps spent in configurations without options (the trap)."""
    setup = build_setup(cfg, algo)
    env = make_vector_env(cfg.env_id, {}, len(seeds))
    agent = cls(setup, seeds, env, cfg.steps)
    obs, acts, idle = env.reset(seeds=seeds), [], 0
    for t in range(1, cfg.steps + 1):
        idle += int((agent.n_opts[agent.cur] == 0).sum())
        a = agent.act(obs, t)
        acts.append(a)
        nxt, masks, term, trunc = env.step(a)
        d = (agent.learn(obs, a, nxt, masks, term, trunc) | term | trunc).nonzero()[0]
        if d.size:
            nxt[d] = env.reset_lanes(d)
            agent.begin(d)
        obs = nxt
    return agent, acts, idle


CASES = {
    "hcra+rs letterworld": ("letterworld/anbcn.cra", "LetterWorld-v0", "hcra+rs",
                            "thesis-letterworld", {"lr": 0.5}),
    "hcra officeworldmail": ("officeworld/mail_coffee.cra", "OfficeWorldMail-v0", "hcra",
                             "thesis-officeworld", {"steps": 3000, "lr": 0.5}),
    # reward_machines' HRM: every reachable configuration's options from the first step
    "hrm+rs eager": ("officeworld/mail_coffee.cra", "OfficeWorldMail-v0", "hrm+rs",
                     "reward-machines", {"steps": 500, "rm_horizon": 12}),
    # the trap-state machine: seeds sit in the trap (no options) for the rest of an episode
    "hcra+rs-longest trap": ("officeworld/mail_coffee.cra", "OfficeWorldMail-v0",
                             "hcra+rs-longest", "thesis-officeworld",
                             {"steps": 3000, "rm_horizon": 60, "lr": 0.5}),
    "hcra float32": ("letterworld/anbcn.cra", "LetterWorld-v0", "hcra", "thesis-letterworld",
                     {"lr": 0.5, "q_dtype": "float32"}),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_batched_steps_equal_the_formulas_bit_for_bit(case):
    spec, env_id, algo, preset, hyper = CASES[case]
    hyper = dict(hyper)
    cfg = _config(spec, env_id, algo, preset, hyper.pop("steps", 1500), **hyper)
    fast, fast_acts, idle = _drive(LockstepHierarchical, cfg, algo, [0, 1, 2, 3])
    ref, ref_acts, _ = _drive(Reference, cfg, algo, [0, 1, 2, 3])
    assert all(np.array_equal(a, b) for a, b in zip(fast_acts, ref_acts, strict=True))
    n = fast.opt_src.shape[0]
    assert n == ref.opt_src.shape[0]
    assert idle > 1000 if "trap" in case else fast.pair_seed.size > 8
    assert np.array_equal(fast.q_opt[:, :n], ref.q_opt[:, :n])
    assert np.array_equal(fast.q_high[:, :n], ref.q_high[:, :n])
    assert np.any(fast.q_opt[:, :n] != cfg.hypers[algo]["q_init"])
    assert np.array_equal(fast.flux, ref.flux) and np.array_equal(fast.updates, ref.updates)


def test_label_tables_hold_each_options_reward_and_end():
    """opt_rew / opt_fac over every (option, label): r_τ and γ·[source stays], from the machine."""
    cfg = _config("officeworld/mail_coffee.cra", "OfficeWorldMail-v0", "hrm",
                  "thesis-officeworld", 50, eager_options=1, rm_horizon=12)
    agent, _, _ = _drive(LockstepHierarchical, cfg, "hrm", [0, 1])
    n, L = agent.opt_src.shape[0], agent.L
    assert n > 3
    po, lab = np.repeat(np.arange(n), L), np.tile(np.arange(L), n)
    nx, rb, _ = agent.trans.lookup(agent.opt_src[po], lab)
    moved = nx != agent.opt_src[po]
    bonus = np.where(nx == agent.opt_dst[po], agent.r_plus, agent.r_minus)
    assert np.array_equal(agent.opt_rew[: n * L], rb + np.where(moved, bonus, 0.0))
    assert np.array_equal(agent.opt_fac[: n * L], np.where(moved, 0.0, agent.gamma))
    assert (agent.n_opts[: len(agent.index)] <= agent.width).all()
