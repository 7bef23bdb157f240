"""`cra bench BENCHMARK`: each runs on a tiny budget, names a missing extra, shows progress
only on a terminal.  No timing assertions: figures depend on the host."""

from __future__ import annotations

import json
import sys

import pytest

from cra_lang.cli.main import main
from tests.cli.tty import TTY

TINY = {
    "env": ["--steps", "100", "--cf-steps", "10", "--verify-steps", "100"],
    "cql": ["--steps", "100", "--verify-steps", "100"],
    "emulating-rm": ["--horizon", "30"],
}


@pytest.mark.parametrize("name", sorted(TINY))
def test_each_benchmark_runs_on_a_tiny_budget(name, capsys):
    if name != "emulating-rm":
        pytest.importorskip("pycrm.automaton")
    assert main(["bench", name, "--repeats", "1", "--json", *TINY[name]]) == 0
    out, err = capsys.readouterr()
    res = json.loads(out)
    assert res["benchmark"] == name and res["repeats"] == 1 and res["verified"]
    assert err == ""  # stderr is not a terminal here: no progress line


def test_cdqn_runs_on_a_tiny_budget(capsys):
    pytest.importorskip("pycrm.automaton")
    pytest.importorskip("stable_baselines3")
    assert main(["bench", "cdqn", "--repeats", "1", "--steps", "40", "--no-learning"]) == 0
    assert "verified equal work" in capsys.readouterr().out


def test_machine_report_keeps_its_lines(capsys):
    pytest.importorskip("pycrm.automaton")
    assert main(["bench", "machine", "--repeats", "1", "--min-time", "1e-4", "--steps", "50",
                 "--configs", "10"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("machine benchmark: specs/letterworld/anbcn.cra vs pyrew")
    assert [ln.split()[0] for ln in lines[1:]] == ["verified:", "scalar", "counterfactual",
                                                   "counterfactual", "ours"]


def test_progress_line_on_a_terminal(monkeypatch, capsys):
    fake = TTY()
    monkeypatch.setattr(sys, "stderr", fake)
    assert main(["bench", "emulating-rm", "--repeats", "2", "--horizon", "20"]) == 0
    shown = fake.getvalue()
    assert "\rcra bench emulating-rm: timing round 1/2" in shown and "round 2/2" in shown
    assert shown.endswith("\r")  # the line is erased before the report
    assert "table fill" in capsys.readouterr().out


@pytest.mark.parametrize("name, module, extra", [
    ("machine", "pycrm", "pip install 'cra-lang[bench]'"),
    ("cql", "pycrm", "pip install 'cra-lang[bench]'"),
    ("env", "gymnasium", "pip install 'cra-lang[rl]'"),
    ("cdqn", "stable_baselines3", "pip install torch==2.13.0 && pip install 'cra-lang[deep]'"),
])
def test_a_missing_extra_is_named_with_its_pip_line(name, module, extra, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, module, None)
    assert main(["bench", name, "--repeats", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and extra in err and module in err
    assert "internal error" not in err


def test_every_missing_extra_is_named_at_once(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    monkeypatch.setitem(sys.modules, "pycrm", None)
    assert main(["bench", "env"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2 and "[rl]" in lines[0] and "[bench]" in lines[1]


@pytest.mark.parametrize("argv", [
    ["env", "--repeats", "0"], ["cql", "--steps", "-1"], ["emulating-rm", "--horizon", "0"],
    ["machine", "--configs", "1"], ["cdqn", "--steps", "0"],
])
def test_bad_budgets_are_usage_errors(argv, capsys):
    assert main(["bench", *argv]) == 2
    assert "must be positive" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [
    ["machine", "--steps", "99999999999999999999999"], ["cql", "--verify-steps", "10000001"],
    ["env", "--repeats", "100000000"],
])
def test_huge_budgets_are_usage_errors(argv, capsys):
    """A budget recorded in memory before timing (10^23 steps grew a list until memory ran
    out) is refused in one line."""
    assert main(["bench", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "must be at most 10,000,000" in err
