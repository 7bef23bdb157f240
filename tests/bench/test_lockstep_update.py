"""The bare-numpy CRM update of `cra bench lockstep` does the engine's update, no less."""

from __future__ import annotations

import numpy as np
import pytest

from cra_lang.bench.lockstep_update import BareUpdate, case_config, crm_update
from cra_lang.envs.vector import make_vector_env
from cra_lang.rl.tabular.lockstep import LockstepQ, build_setup


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_the_bare_update_gives_the_engines_q(dtype):
    cfg = case_config("LetterWorld anbcn", "crm", 200, q_dtype=dtype)
    env = make_vector_env(cfg.env_id, cfg.env_kwargs, 3)
    agent = LockstepQ(build_setup(cfg, "crm"), [0, 1, 2], env, cfg.steps)
    obs = env.reset(seeds=[0, 1, 2])
    bare = None
    for t in range(1, 60):
        actions = agent.act(obs, t)
        nxt, masks, term, trunc = env.step(actions)
        if t == 30:
            bare = BareUpdate(agent)
        agent.learn(obs, actions, nxt, masks, term, trunc)
        if bare is not None:
            bare.step(agent.labels[masks], obs, actions, nxt)
            assert np.array_equal(bare.q, agent.q_store)
        d = (term | trunc).nonzero()[0]
        if d.size:
            nxt[d] = env.reset_lanes(d)
            agent.begin(d)
        obs = nxt
    assert np.any(agent.q_store != 0)


def test_crm_update_reports_both_sides():
    res = crm_update("LetterWorld anbcn", 2, 5, 5)
    assert res["pairs_per_step"] > 0 and res["engine_s_per_step"] > 0
    assert res["bare_s_per_step"] > 0 and res["engine_over_bare"] > 0
