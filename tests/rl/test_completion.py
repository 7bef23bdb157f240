"""Completion probability of a random agent: Wilson interval, exact small cases, Figure 4.9."""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest

import cra_lang
from cra_lang.envs import LetterWorld
from cra_lang.rl.completion import completion_probability, wilson_interval
from cra_lang.rl.product import CRAEnv

ROOT = Path(__file__).resolve().parents[2]
ANBCN = ROOT / "specs/letterworld/anbcn.cra"

# C before A or B, within the horizon
C_FIRST = """machine c_first
horizon 4
propositions A, B, C exclusive
states u
start u
accept done
reject fail
u -> done on C reward 1
u -> fail on A or B
u -> u otherwise
"""


def test_wilson_interval_properties():
    lo, hi = wilson_interval(0, 100)
    assert lo == 0.0 and 0 < hi < 0.05
    lo, hi = wilson_interval(100, 100)
    assert hi == 1.0 and 0.95 < lo < 1
    lo, hi = wilson_interval(30, 100)
    assert lo < 0.3 < hi and hi - lo < 0.2
    narrow = wilson_interval(300, 1000)
    assert narrow[1] - narrow[0] < hi - lo
    with pytest.raises(ValueError):
        wilson_interval(0, 0)


def exact_probability(machine, horizon):
    """Enumerate every action sequence of a deterministic env (LetterWorld) and count."""
    env = CRAEnv(LetterWorld(), machine)
    hits = 0
    for seq in itertools.product(range(4), repeat=horizon):
        env.reset(seed=0, options={"n": 1})
        for a in seq:
            _, _, term, _, _ = env.step(a)
            if term:
                break
        hits += bool(machine.accepting[env.state])
    return hits / 4 ** horizon


@pytest.mark.parametrize("horizon", [2, 4])
def test_estimate_agrees_with_exhaustive_enumeration(horizon):
    machine = cra_lang.load_machine(C_FIRST)
    exact = exact_probability(machine, horizon)
    assert exact > 0
    p, lo, hi = completion_probability(machine, "LetterWorld-v0", episodes=4000,
                                       horizon=horizon, seed=1, reset_options={"n": 1})
    assert lo <= exact <= hi
    assert abs(p - exact) < 0.03


def test_two_steps_right_is_the_only_way():
    machine = cra_lang.load_machine(C_FIRST)
    assert exact_probability(machine, 2) == pytest.approx(1 / 16)


@pytest.mark.slow
def test_probability_falls_with_task_complexity():
    """Figure 4.9: the more A's (and C's) the task asks for, the less a random agent succeeds."""
    ests = [completion_probability(ANBCN, "LetterWorld-v0", episodes=3000, seed=0,
                                   reset_options={"n": n}) for n in (1, 4)]
    assert ests[0].ci_low > ests[1].ci_high
    assert ests[1].p > 0


def test_seed_reproduces_estimate():
    a = completion_probability(ANBCN, "LetterWorld-v0", episodes=300, seed=5)
    b = completion_probability(ANBCN, "LetterWorld-v0", episodes=300, seed=5)
    assert a == b


def test_accepts_env_instance_and_spec_text():
    p, lo, hi = completion_probability(C_FIRST, LetterWorld(), episodes=200, seed=0)
    assert 0 <= lo <= p <= hi <= 1


def test_bad_arguments_raise_clear_errors():
    with pytest.raises(ValueError, match="episodes"):
        completion_probability(ANBCN, "LetterWorld-v0", episodes=0)
    with pytest.raises(ValueError, match="NoSuchWorld"):
        completion_probability(ANBCN, "NoSuchWorld-v0", episodes=10)
    with pytest.raises(ValueError, match="env_kwargs"):
        completion_probability(ANBCN, LetterWorld(), episodes=10, env_kwargs={"width": 5})


# the continuing version: every arrival at C pays 1, success at a return of 2
C_TWICE = """machine c_twice
horizon 4
continuing success >= 2
propositions A, B, C exclusive
states u
start u
u -> u on C reward 1
u -> u otherwise
"""


def exact_return_probability(machine, horizon, target):
    """Every action sequence, counting those whose return reaches `target`."""
    env = CRAEnv(LetterWorld(), machine)
    hits = 0
    for seq in itertools.product(range(4), repeat=horizon):
        env.reset(seed=0, options={"n": 1})
        ret = 0.0
        for a in seq:
            _, r, term, _, _ = env.step(a)
            ret += r
            if term:
                break
        hits += ret >= target
    return hits / 4 ** horizon


def test_continuing_completion_is_decided_by_the_return():
    machine = cra_lang.load_machine(C_TWICE)
    assert not machine.accepting.any()
    exact = exact_return_probability(machine, 4, 2.0)
    assert exact > 0  # right, right (C), left, right (C again)
    p, lo, hi = completion_probability(machine, "LetterWorld-v0", episodes=4000, seed=1,
                                       reset_options={"n": 1})
    assert lo <= exact <= hi and abs(p - exact) < 0.03
