"""The machine benchmark (`cra bench machine`) runs on a tiny budget, reports every figure,
and refuses to time two machines that disagree.  No timing assertions: figures depend on the
host."""

from __future__ import annotations

import json
import sys

import pytest

pytest.importorskip("pycrm.automaton")

from cra_lang.bench import machine as bench
from cra_lang.cli.main import main

TINY = {"repeats": 2, "min_time": 1e-4, "steps": 300, "configs": 40, "verify_traces": 10}


def test_benchmark_reports_all_figures():
    res = bench.run_benchmark(**TINY)
    scalar, cf = res["scalar"], res["counterfactual"]
    for key in ("pycrm_transitions_per_s", "ours_transitions_per_s", "ratio", "ratio_min",
                "ratio_max"):
        assert scalar[key] > 0
    assert scalar["steps"] == 300 and isinstance(scalar["meets_target"], bool)
    assert cf["example_set"]["configurations"] == 2 * bench.EXAMPLE_COUNTER_VALUES
    assert cf["large_set"]["configurations"] == 40
    for s in ("example_set", "large_set"):
        assert cf[s]["pycrm_outcomes_per_s"] > 0 and cf[s]["ours_outcomes_per_s"] > 0
        assert cf[s]["ratio_min"] <= cf[s]["ratio"] <= cf[s]["ratio_max"]
    assert all(len(v) == 2 for v in res["samples_s_per_call"].values())
    assert res["verified"]["trace_steps"] > 0 and res["verified"]["large_set_outcomes"] == 40
    assert res["environment"]["pyrewardmachines"] == "1.1.1"
    assert "scalar step" in bench.format_report(res)


def test_the_two_machines_agree_on_every_configuration_and_label():
    pair = bench.make_pair()
    checked = bench.verify(pair, traces=50, seed=3, counter_values=20)
    assert checked["configuration_label_pairs"] == 2 * 20 * pair.ours.num_labels
    for label in range(pair.ours.num_labels):
        bench._check_cf(pair, 30, label)


class _WrongReward(bench.load_pycrm().AnBCnCountingRewardMachine):
    """The port with the accepting reward changed: verification must catch it."""

    def _get_reward_transition_function(self) -> dict:
        table = super()._get_reward_transition_function()
        table[1]["/ (Z)"] = 2
        return table


def test_disagreeing_machines_are_not_timed():
    good = bench.make_pair()
    bad = bench.Pair(good.ours, _WrongReward(), good.state_map, good.props)
    with pytest.raises(bench.BenchError, match="disagree"):
        bench.verify(bad, traces=50, seed=0, counter_values=8)
    with pytest.raises(bench.BenchError, match="differ"):
        bench._check_cf(bad, 8, good.ours.label_index([]))


def test_cli_json(capsys):
    rc = main(["bench", "machine", "--repeats", "1", "--min-time", "0.0001", "--steps", "100",
               "--configs", "20", "--json"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    assert {"scalar", "counterfactual", "verified", "environment"} <= res.keys()
    assert res["repeats"] == 1


def test_cli_rejects_bad_budget_and_label(capsys):
    assert main(["bench", "machine", "--repeats", "0"]) == 2
    assert main(["bench", "machine", "--label", "Q", "--repeats", "1", "--min-time", "1e-4",
                 "--steps", "10", "--configs", "4"]) == 1
    err = capsys.readouterr().err
    assert "--repeats" in err and "unknown proposition" in err


def test_missing_pycrm_is_a_clear_error(monkeypatch):
    import cra_lang.bench

    monkeypatch.delitem(sys.modules, "cra_lang.bench.pycrm_anbcn", raising=False)
    monkeypatch.delattr(cra_lang.bench, "pycrm_anbcn", raising=False)
    monkeypatch.setitem(sys.modules, "pycrm.automaton", None)
    with pytest.raises(bench.BenchError, match=r"cra-lang\[bench\]"):
        bench.load_pycrm()
