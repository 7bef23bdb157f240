"""HCRA (Algorithm 5) step semantics, pinned on single hand-made steps of the corridor task.

The LetterWorld investigation (docs/results.md) traced HCRA's unstable greedy success to what
Algorithm 5 prescribes, so these tests pin that behaviour (and the one place we corrected it:
the high-level update when an episode is truncated while an option still runs).
"""

from __future__ import annotations

import numpy as np

from cra_lang.experiments.run import load_task
from cra_lang.rl.tabular.common import EpsilonSchedule
from cra_lang.rl.tabular.hierarchical import HierarchicalQ, HParams
from tests.rl.tabular.corridor import SPEC

GAMMA, LR = 0.9, 0.5


def agent() -> HierarchicalQ:
    task = load_task(SPEC, "corridor.cra")
    hp = HParams(GAMMA, LR, EpsilonSchedule(0.0, 0.0), r_plus=1.0, r_minus=-1.0)
    return HierarchicalQ(task, 5, 2, hp, np.random.default_rng(0))


def option(a: HierarchicalQ, src: tuple, dst: tuple) -> int:
    cfg = a.configs
    s, d = a.known_id(*src), int(cfg.index.lookup(np.array([dst[0]]), np.array([dst[1]]))[0])
    hits = np.flatnonzero((cfg.options.src == s) & (cfg.options.dst == d))
    assert hits.size == 1
    return int(hits[0])


def test_counterfactual_option_reward_is_r_plus_or_r_minus():
    a = agent()
    m = a.machine
    u0, c0 = m.initial()
    to_u1 = option(a, (u0, c0), (m.states.index("u1"), (1,)))
    to_fail = option(a, (u0, c0), (m.states.index("fail"), c0))
    a.act(1)
    a.learn(1, 0, 0, frozenset({"a"}), None, False)  # a: <u0,0> -> <u1,1>, the wanted change
    assert a.q_opt.data[to_u1, 1, 0] == LR * 1.0  # terminal target r+ (no bootstrap)
    assert a.q_opt.data[to_fail, 1, 0] == LR * -1.0  # the same change is r- for the other


def test_truncation_bootstraps_the_running_option_not_the_best_one():
    """An option that never terminates must not inherit the value of its siblings."""
    a = agent()
    m = a.machine
    u0, c0 = m.initial()
    to_u1 = option(a, (u0, c0), (m.states.index("u1"), (1,)))
    to_fail = option(a, (u0, c0), (m.states.index("fail"), c0))
    a.q_high.data[to_u1, :] = 1.0  # a sibling worth a lot everywhere
    a.q_high.data[to_fail, :] = 0.0
    a.option, a.opt_obs, a.opt_return, a.opt_t = to_fail, 2, 0.0, 0
    a.learn(2, 1, 3, frozenset(), None, False, truncated=True)  # nothing seen, time is up
    assert a.option == -1
    assert a.q_high.data[to_fail, 2] == 0.0  # old code: LR * GAMMA * 1.0 from the sibling


def test_option_change_bootstraps_from_the_next_configurations_options():
    a = agent()
    m = a.machine
    u0, c0 = m.initial()
    to_u1 = option(a, (u0, c0), (m.states.index("u1"), (1,)))
    a.option, a.opt_obs, a.opt_return, a.opt_t = to_u1, 1, 0.0, 0
    a.learn(1, 0, 0, frozenset({"a"}), None, False)
    nxt = a.configs.options.of(a.known_id(m.states.index("u1"), (1,)))
    assert nxt.size > 0 and a.option == -1
    a.q_high.data[nxt, 0] = 0.5
    a.option, a.opt_obs, a.opt_return, a.opt_t = to_u1, 1, 0.0, 0
    a.begin(1)
    a.option, a.opt_obs, a.opt_return, a.opt_t = to_u1, 1, 0.0, 0
    before = a.q_high.data[to_u1, 1]
    a.learn(1, 0, 0, frozenset({"a"}), None, False)
    assert np.isclose(a.q_high.data[to_u1, 1], before + LR * (GAMMA * 0.5 - before))
