"""Traces: parsed as `cra simulate` reads them, stepped as `Machine.step` steps."""

from __future__ import annotations

from pathlib import Path

import pytest

import cra_lang
from cra_lang.machine.trace import FeatureRewardError, TraceError, parse_trace, run_trace

ROOT = Path(__file__).resolve().parents[2]


def test_run_trace_records_rules_and_stops_at_a_terminal():
    m = cra_lang.load_machine(ROOT / "specs/letterworld/anbcn.cra")
    steps, left = run_trace(m, parse_trace(m.alphabet, "A A B C C - A A"))
    assert [m.states[s.state] for s in steps] == ["u0", "u0", "u1", "u1", "u1", "done"]
    assert left == 2 and steps[-1].terminal and steps[-1].reward == 1.0
    assert [m.rules[s.rule].line for s in steps[:3]] == [14, 14, 15]
    for s in steps:  # the rule that fired is the rule of the cell
        assert m.rules[s.rule].target == s.state and m.rules[s.rule].reward == s.reward_id


def test_feature_rewards_are_terms_only_when_asked():
    m = cra_lang.load_machine(ROOT / "specs/puckworld/t1t2t3_dense.cra")
    labels = parse_trace(m.alphabet, "T1 - E")
    with pytest.raises(FeatureRewardError, match="step 1: reward '-dist"):
        run_trace(m, labels)
    steps, _ = run_trace(m, labels, feature_terms=True)
    assert [s.reward for s in steps] == [None, None, -10.0]
    assert m.rewards[steps[0].reward_id].text == "-dist(agent, t1)"
    assert steps[0].counters == (9, 10, 10) and m.states[steps[-1].state] == "fail"


def test_parse_trace_names_the_bad_token():
    m = cra_lang.load_machine(ROOT / "specs/letterworld/anbcn.cra")
    with pytest.raises(TraceError, match="trace token 2 'A\\+B'"):
        parse_trace(m.alphabet, "A A+B")
