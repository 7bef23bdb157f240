"""Counterfactual outcomes agree with stepping the scalar machine from each configuration."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cra_lang
from cra_lang.machine.counterfactual import (
    ConfigurationSet,
    ReachableConfigurations,
    SeenConfigurations,
    counterfactual_outcomes,
)

ROOT = Path(__file__).resolve().parents[2]
ANBCN = ROOT / "specs/letterworld/anbcn.cra"
MAIL = ROOT / "specs/officeworld/mail_coffee.cra"
DENSE = ROOT / "specs/puckworld/t1t2t3_dense.cra"


def _spec(path: Path):
    if not path.exists():
        pytest.skip(f"spec {path.relative_to(ROOT)} is missing")
    return cra_lang.load_machine(path)


def _check_against_scalar(machine, configs, out, label, features=None):
    assert len(out) == out.states.shape[0] == out.next_counters.shape[0]
    for i in range(len(out)):
        cid = int(out.config_ids[i])
        u, c = int(configs.states[cid]), tuple(int(x) for x in configs.counters[cid])
        assert (u, c) == (int(out.states[i]), tuple(out.counters[i].tolist()))
        nu, nc, r = machine.step(u, c, label, features)
        assert nu == out.next_states[i]
        assert nc == tuple(out.next_counters[i].tolist())
        assert r == pytest.approx(float(out.rewards[i]))
        assert bool(machine.terminal[nu]) == bool(out.terminal[i])
        nid = int(out.next_config_ids[i])
        if nid >= 0:
            assert int(configs.states[nid]) == nu
            assert tuple(configs.counters[nid].tolist()) == nc


@pytest.mark.parametrize("path", [ANBCN, MAIL])
def test_reachable_matches_scalar_steps(path):
    m = _spec(path)
    configs = ReachableConfigurations(m, 12)
    assert isinstance(configs, ConfigurationSet)
    for label in range(m.num_labels):
        out = counterfactual_outcomes(m, configs, label)
        assert not m.terminal[out.states].any()
        assert len(out) == int((~m.terminal[configs.states]).sum())
        _check_against_scalar(m, configs, out, label)


def test_reachable_marks_successors_past_the_horizon():
    m = _spec(ANBCN)
    configs = ReachableConfigurations(m, 5)
    out = counterfactual_outcomes(m, configs, m.label_index({"A"}))
    # A from the deepest u0 configuration raises n beyond what 5 steps can reach
    assert (out.next_config_ids == -1).any()
    inside = out.next_config_ids >= 0
    assert (configs.index.lookup(out.next_states[inside], out.next_counters[inside])
            == out.next_config_ids[inside]).all()


def test_exclude_terminal_keeps_all_configurations_when_off():
    m = _spec(ANBCN)
    configs = ReachableConfigurations(m, 6)
    out = counterfactual_outcomes(m, configs, 0, exclude_terminal=False)
    assert len(out) == len(configs)
    term = m.terminal[out.states]
    assert term.any()
    # terminal states self-loop with reward 0 and no counter change
    assert (out.next_states[term] == out.states[term]).all()
    assert (out.rewards[term] == 0).all()
    assert (out.next_counters[term] == out.counters[term]).all()


def test_seen_set_grows_with_observations_and_successors():
    m = _spec(ANBCN)
    seen = SeenConfigurations(m)
    assert len(seen) == 1
    u, c = m.initial()
    rng = np.random.default_rng(0)
    for _ in range(40):
        label = int(rng.integers(m.num_labels))
        out = counterfactual_outcomes(m, seen, label)
        _check_against_scalar(m, seen, out, label)
        assert (out.next_config_ids >= 0).all()
        u, c, _ = m.step(u, c, label)
        assert seen.observe(u, c)[0] >= 0
        if m.terminal[u]:
            u, c = m.initial()
    # every configuration seen is reachable from the start within 40 steps
    reach = ReachableConfigurations(m, 40)
    assert (reach.index.lookup(seen.states, seen.counters) >= 0).all()


def test_seen_without_successors_leaves_unseen_ones_out():
    m = _spec(ANBCN)
    seen = SeenConfigurations(m, add_successors=False)
    out = counterfactual_outcomes(m, seen, m.label_index({"A"}))
    assert len(seen) == 1 and (out.next_config_ids == -1).all()
    assert seen.observe(out.next_states, out.next_counters)[0] == 1
    out2 = counterfactual_outcomes(m, seen, m.label_index({"A"}))
    # from n = 0, A leads to the now-seen n = 1; from n = 1 to the unseen n = 2
    assert out2.next_config_ids.tolist() == [1, -1]


def test_reward_terms_use_the_transition_features():
    m = _spec(DENSE)
    seen = SeenConfigurations(m)
    rng = np.random.default_rng(1)
    for _ in range(30):
        feats = {name: rng.random(2) for name in ("agent", "t1", "t2", "t3")}
        label = int(rng.integers(m.num_labels))
        out = counterfactual_outcomes(m, seen, label, feats)
        _check_against_scalar(m, seen, out, label, feats)


def test_label_given_as_propositions():
    m = _spec(ANBCN)
    configs = ReachableConfigurations(m, 4)
    a = counterfactual_outcomes(m, configs, frozenset({"B"}))
    b = counterfactual_outcomes(m, configs, m.label_index({"B"}))
    assert (a.next_states == b.next_states).all() and (a.rewards == b.rewards).all()


def test_machine_without_horizon_needs_one():
    m = _spec(ANBCN)
    if m.horizon is None:
        with pytest.raises(ValueError, match="horizon"):
            ReachableConfigurations(m)
    else:
        assert len(ReachableConfigurations(m)) > 0


def test_constant_reward_outcomes_are_cached_until_the_set_grows():
    m = _spec(ANBCN)
    configs = ReachableConfigurations(m, 8)
    a = counterfactual_outcomes(m, configs, 0)
    assert counterfactual_outcomes(m, configs, 0) is a
    assert not a.rewards.flags.writeable and not a.next_states.flags.writeable
    seen = SeenConfigurations(m)
    label_a = m.label_index({"A"})
    first = counterfactual_outcomes(m, seen, label_a)  # adds n = 1: the set grew
    second = counterfactual_outcomes(m, seen, label_a)
    assert second is not first and len(second) == len(first) + 1
    _check_against_scalar(m, seen, second, label_a)
