"""The env benchmark verifies pycrm's cross product against ours step by step, then times."""

from __future__ import annotations

import pytest

pytest.importorskip("pycrm.automaton")
pytest.importorskip("gymnasium")

from cra_lang.bench import env
from cra_lang.bench.common import BenchError
from cra_lang.bench.pycrm_anbcn import AnBCnCountingRewardMachine


def test_tiny_run_reports_every_figure():
    res = env.run_benchmark(repeats=1, steps=200, cf_steps=20, verify_steps=300)
    lt, cf = res["letterworld_steps_per_s"], res["letterworld_counterfactual_experiences_per_s"]
    assert lt["pycrm"] > 0 and lt["cra_lang"] > 0 and lt["ratio"] > 0
    assert set(res["officeworld_steps_per_s"]) == set(env.OFFICE_SPECS)
    per = cf["experiences_per_ground_step"]
    assert per["pycrm"] == per["same_12_configs"] == 12  # the same configurations on both sides
    assert res["verified"]["counterfactual_experiences"] == 12 * 300
    assert "same_12_configs" in env.format_report(res)


def test_verification_walks_every_label():
    lw, pair = env.load_letterworld()
    checked = env.verify_letterworld(lw, pair, steps=1000, seed=1)  # a seed that meets C
    assert checked["distinct_labels"] == pair.ours.num_labels


class _NoCount(AnBCnCountingRewardMachine):
    """The port with u0 on A no longer counting: the env check must stop at the first A."""

    def _get_counter_transition_function(self) -> dict:
        table = super()._get_counter_transition_function()
        table[0]["A / (-)"] = (0,)
        return table


def test_disagreeing_sides_are_not_timed(monkeypatch):
    lw, pair = env.load_letterworld()
    bad = type(pair)(pair.ours, _NoCount(), pair.state_map, pair.props)
    with pytest.raises(BenchError, match="LetterWorld step"):
        env.verify_letterworld(lw, bad, steps=2000, seed=0)
    timed: list[str] = []
    monkeypatch.setattr(env, "load_letterworld", lambda: (lw, bad))
    monkeypatch.setattr(env, "interleaved_runs", lambda *a, **k: timed.append("x"))
    with pytest.raises(BenchError):
        env.run_benchmark(repeats=1, steps=10, cf_steps=5, verify_steps=2000)
    assert timed == []
