"""The lockstep engine's CRM update against the bare-numpy limit for the same batch (issue 11).

CRM updates every seed's Q at every configuration of the emulating RM's reachable set on every
step.  The limit is that update with nothing else: the transition gathers and one vectorised
Q-learning update, on arrays of the engine's shapes ([seed, observation, configuration,
action] Q of the same dtype, the engine's own per-entry transition tables) fed the engine's
own per-step observations, actions and labels (replayed), written in the fastest numpy forms
measured (row gathers by `take(axis=0)`, a column-loop max, in-place arithmetic), so the two
do the same arithmetic on the same memory layout; the ratio is the engine's overhead
(label reading, the fill checks, flux and update counts, Python).  Both are timed step by step
in turn and summarised by medians, so load bursts hit both alike.
"""

from __future__ import annotations

import os
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from cra_lang.rl.tabular.lockstep_tables import rowmax

ROOT = Path(__file__).resolve().parents[2]
CASES = {  # name -> (spec, env id, preset, extra hyperparameters)
    "LetterWorld anbcn": ("specs/letterworld/anbcn.cra", "LetterWorld-v0",
                          "thesis-letterworld", {}),
    "OfficeWorldMail mail_coffee": ("specs/officeworld/mail_coffee.cra", "OfficeWorldMail-v0",
                                    "thesis-officeworld", {"rm_horizon": 60}),
}


def case_config(case: str, algo: str, steps: int, **hyper: Any) -> Any:
    """The ExperimentConfig of one case (its preset, plus `hyper`)."""
    from cra_lang.experiments.run import ExperimentConfig
    from cra_lang.rl.presets import get_preset

    spec, env_id, preset_name, extra = CASES[case]
    path = ROOT / spec
    preset = get_preset(preset_name)
    h = preset.hyper(algo).to_dict()
    h.update(extra)
    h.update(hyper)
    return ExperimentConfig(str(path), path.read_text(encoding="utf-8"), env_id, (algo,),
                            preset.name, {algo: h}, steps, 1, eval_every=1000, eval_episodes=10)


class BareUpdate:
    """The CRM update alone, on its own copy of the engine's arrays (see the module doc)."""

    def __init__(self, agent: Any):
        tr = agent.trans
        self.q = np.array(agent.q_store)  # same shape, dtype and layout, its own memory
        self.qf, self.qa = self.q.reshape(-1), self.q.reshape(-1, agent.A)
        self.trans = tr  # read at each step: the engine's fill (just before) may regrow them
        ids = np.flatnonzero(~tr.is_terminal[: agent.n_fixed])[None, :]
        self.kbase, self.cfg_a = ids * tr.n_labels, ids * agent.A
        self.seed_obs, self.cap, self.A, self.lr = agent._seed_obs, agent.cap, agent.A, agent.lr

    def step(self, lab: np.ndarray, obs: np.ndarray, actions: np.ndarray,
             next_obs: np.ndarray) -> None:
        tr = self.trans
        keys = self.kbase + lab[:, None]
        nrow = ((self.seed_obs + next_obs) * self.cap)[:, None] + tr.next_id[keys]
        target = rowmax(self.qa.take(nrow, axis=0))  # the fastest max over 4 actions
        target *= tr.factor[keys]
        target += tr.reward_q[keys]
        idx = ((self.seed_obs + obs) * (self.cap * self.A) + actions)[:, None] + self.cfg_a
        cur = self.qf[idx]
        target -= cur  # in place: no temporaries
        target *= self.lr
        target += cur
        self.qf[idx] = target


def crm_update(case: str, seeds: int, steps: int, warm: int, **hyper: Any) -> dict[str, Any]:
    """Median seconds per step of the engine's CRM `learn` and of `BareUpdate`, in turn."""
    from cra_lang.envs.vector import make_vector_env
    from cra_lang.rl.tabular.lockstep import LockstepQ, build_setup

    cfg = case_config(case, "crm", warm + steps, **hyper)
    setup = build_setup(cfg, "crm")
    env = make_vector_env(cfg.env_id, cfg.env_kwargs, seeds)
    agent = LockstepQ(setup, range(seeds), env, cfg.steps)
    obs = env.reset(seeds=list(range(seeds)))
    bare: BareUpdate | None = None
    engine_s, bare_s = [], []
    cpu = time.process_time()
    for t in range(1, warm + steps + 1):
        actions = agent.act(obs, t)
        nxt, masks, term, trunc = env.step(actions)
        if t == warm + 1:
            bare = BareUpdate(agent)  # the transition tables are filled by now
        start = time.perf_counter()
        done = agent.learn(obs, actions, nxt, masks, term, trunc)
        mid = time.perf_counter()
        if bare is not None:
            bare.step(agent.labels[masks], obs, actions, nxt)
            engine_s.append(mid - start)
            bare_s.append(time.perf_counter() - mid)
        d = (done | term | trunc).nonzero()[0]
        if d.size:
            nxt[d] = env.reset_lanes(d)
            agent.begin(d)
        obs = nxt
    pairs = int(agent.pair_seed.size)
    e, b = statistics.median(engine_s), statistics.median(bare_s)
    return {"case": case, "seeds": seeds, "steps": steps, "warm": warm, "hyper": hyper,
            "pairs_per_step": pairs, "q_bytes": int(agent.q_store.nbytes),
            "engine_s_per_step": e, "bare_s_per_step": b, "engine_over_bare": e / b,
            "engine_ns_per_update": e / pairs * 1e9, "bare_ns_per_update": b / pairs * 1e9,
            "cpu_s": time.process_time() - cpu, "load": os.getloadavg()}
