"""`cra bench check` and `cra bench lockstep` hand their own flags (after --) to the module."""

from __future__ import annotations

import pytest

from cra_lang.cli.main import main


def test_check_benchmark_help_is_its_own(capsys):
    assert main(["bench", "check", "--", "--help"]) == 0
    assert "--only" in capsys.readouterr().out


@pytest.mark.slow
def test_lockstep_benchmark_runs_a_tiny_budget(capsys):
    assert main(["bench", "lockstep", "--", "--quick"]) == 0
    out = capsys.readouterr().out
    assert "CQL lockstep" in out and "aggregate steps/s" in out


def test_a_bad_flag_is_the_benchmarks_usage_error(capsys):
    assert main(["bench", "lockstep", "--", "--no-such-flag"]) == 2
    assert "usage" in capsys.readouterr().err
