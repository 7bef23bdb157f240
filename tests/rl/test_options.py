"""Options and the option reward, shared by the tabular and deep hierarchical learners."""

from __future__ import annotations

import numpy as np

from cra_lang import load_machine
from cra_lang.machine.counterfactual import ReachableConfigurations
from cra_lang.rl.options import Options, configuration_options, option_reward, state_options
from tests.rl.tabular.corridor import SPEC


def test_configuration_options_are_the_distinct_one_step_changes():
    m = load_machine(SPEC)
    cfg = ReachableConfigurations(m)
    n = len(cfg)
    src, dst, dst_s, dst_c = configuration_options(m, cfg.states, cfg.counters, np.arange(n),
                                                   cfg.ids_of)
    assert (src != dst).all() and not m.terminal[cfg.states[src]].any()
    np.testing.assert_array_equal(dst_s, cfg.states[dst])
    np.testing.assert_array_equal(dst_c, cfg.counters[dst])
    # brute force: every label from every live configuration, self-loops removed
    want = set()
    for i in np.flatnonzero(~m.terminal[cfg.states]):
        for lab in range(m.num_labels):
            u, c, _ = m.step(int(cfg.states[i]), tuple(cfg.counters[i].tolist()), lab)
            j = int(cfg.ids_of(np.array([u]), np.array([c]))[0])
            if j != i and j >= 0:
                want.add((int(i), j))
    assert set(zip(src.tolist(), dst.tolist(), strict=True)) == want


def test_state_options_follow_the_transition_graph():
    m = load_machine(SPEC)
    src, dst = state_options(m)
    u0, u1 = m.state_index("u0"), m.state_index("u1")
    pairs = set(zip(src.tolist(), dst.tolist(), strict=True))
    assert (u0, u1) in pairs and (u1, m.state_index("done")) in pairs
    assert all(a != b and not m.terminal[a] for a, b in pairs)


def test_option_table_grows_per_node_and_expands_in_batches():
    opts = Options()
    opts.add(np.array([3, 3]), np.array([1, 4]))  # node 3's options first
    opts.add(np.array([0]), np.array([3]))
    assert len(opts) == 3 and opts.of(3).tolist() == [0, 1] and opts.of(0).tolist() == [2]
    assert opts.span(1) == slice(0, 0) and opts.max_slots == 2
    assert opts.option(3, 5) == 1 and opts.option(2, 0) == -1
    rows, ids = opts.expand(np.array([0, -1, 3]))
    assert rows.tolist() == [0, 2, 2] and ids.tolist() == [2, 0, 1]


def test_option_reward_is_r_plus_on_the_target_r_minus_elsewhere():
    r, ended = option_reward(np.array([0.5, 0.5, 0.5]), np.array([1, 1, 1]),
                             np.array([2, 3, 1]), np.array([2, 2, 2]), 1.0, -1.0)
    assert r.tolist() == [1.5, -0.5, 0.5] and ended.tolist() == [True, True, False]


def test_without_reject_options_no_option_targets_a_rejecting_terminal():
    """reward_machines' HRM reading: falling off (the spec's `fail`) is no option; every other
    option stays."""
    m = load_machine(SPEC)
    cfg = ReachableConfigurations(m)
    ids = np.arange(len(cfg))
    every = configuration_options(m, cfg.states, cfg.counters, ids, cfg.ids_of)
    src, dst, dst_s, _ = configuration_options(m, cfg.states, cfg.counters, ids, cfg.ids_of,
                                               reject_options=False)
    rejecting = m.rejecting[every[2]]
    assert rejecting.any() and not m.rejecting[dst_s].any()
    assert set(zip(src.tolist(), dst.tolist(), strict=True)) == set(
        zip(every[0][~rejecting].tolist(), every[1][~rejecting].tolist(), strict=True))
    s_src, s_dst = state_options(m)
    k_src, k_dst = state_options(m, reject_options=False)
    keep = ~m.rejecting[s_dst]
    assert (~keep).any() and k_src.tolist() == s_src[keep].tolist()
    assert k_dst.tolist() == s_dst[keep].tolist()
