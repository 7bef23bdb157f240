"""The CDQN benchmark checks that both models do the same work per step, then times them."""

from __future__ import annotations

import pytest

pytest.importorskip("pycrm.automaton")
pytest.importorskip("stable_baselines3")

from cra_lang.bench import cdqn
from cra_lang.bench.common import BenchError


@pytest.mark.slow
def test_tiny_run_without_learning():
    res = cdqn.run_benchmark(repeats=1, steps=40, learning=False)
    assert res["verified"]["counterfactuals_per_step"] == cdqn.COUNTERFACTUALS
    assert res["verified"]["batch_size"] == 96 and res["verified"]["gradient_steps"] == 4
    assert res["ours_steps_per_s"] > 0 and res["pycrm_steps_per_s"] > 0 and res["no_learning"]
    assert "ratio" in cdqn.format_report(res)


@pytest.mark.slow
def test_unequal_work_is_refused():
    settings = cdqn.work_settings(False)
    ours = cdqn.build_ours(40, settings)
    theirs = cdqn.build_pycrm(40, settings | {"batch_size": 32})
    with pytest.raises(BenchError, match="batch_size"):
        cdqn.verify_equal_work(ours, theirs)
