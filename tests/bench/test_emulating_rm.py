"""The emulating-RM benchmark checks the RM's tables against the CRA before timing."""

from __future__ import annotations

import pytest

import cra_lang
from cra_lang.analysis.emulating_rm import materialise
from cra_lang.bench import emulating_rm as bench
from cra_lang.bench.common import BenchError, spec_path
from cra_lang.machine.configurations import reachable


def test_tiny_run_reports_every_figure():
    res = bench.run_benchmark(horizon=40, repeats=2)
    assert res["rm_states"] > 100 and res["verified"]["transitions_checked"] > 0
    assert res["fill_s"] > 0 and res["bfs_s"] > 0 and res["peak_rss_mib"] > 0
    assert res["end_to_end_s"] == pytest.approx(res["fill_s"] + res["bfs_s"])
    assert "table fill" in bench.format_report(res)


def test_a_wrong_table_entry_is_found():
    m = cra_lang.load_machine(spec_path(bench.SPEC))
    rm = materialise(m, 30, reachable(m, 30))
    assert bench.verify_tables(rm, samples=10**6, seed=0)["transitions_checked"] > 0
    row = int((~rm.terminal).nonzero()[0][3])
    lab = int((~rm.cut[row]).nonzero()[0][0])
    rm.next_state[row, lab] = (rm.next_state[row, lab] + 1) % rm.num_states
    with pytest.raises(BenchError, match="emulating RM state"):
        bench.verify_tables(rm, samples=10**6, seed=0)
