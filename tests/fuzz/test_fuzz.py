"""Fuzzing the front end and the core commands (issue 10): no input ends in a traceback, an
internal error, an exit code outside {0, 1, 2} or a hang, and `check` ok => `compile` ok and
`simulate` ok.  The CI budget is a few hundred cases; `scripts/fuzz.py` runs more."""

from __future__ import annotations

import collections
import os
import random
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.fuzz.fuzzer import ROOT, cases, check_case, generate, run_cli
from tests.fuzz.reproducers import reproducers

CI_CASES = 300
CASE_LIMIT_S = 30.0  # generous: the CI machine may be shared; a real hang takes minutes


@pytest.mark.slow
def test_fuzz_ci_budget(tmp_path):
    codes: collections.Counter = collections.Counter()
    problems = []
    for name, text in cases(CI_CASES, seed=20261216):
        outcome = check_case(name, text, random.Random(name), CASE_LIMIT_S, tmp_path)
        codes[outcome.codes.get("check")] += 1
        if outcome.problem:
            problems.append(f"{name}: {outcome.problem}")
    assert not problems, "\n".join(problems)
    assert codes[0] >= CI_CASES // 10 and codes[1] >= CI_CASES // 10, codes  # both paths run


CASES = reproducers()


@pytest.mark.parametrize(("name", "data", "expected"), CASES, ids=[c[0] for c in CASES])
def test_issue_reproducers(name, data, expected, tmp_path):
    path = tmp_path / f"{name}.cra"
    path.write_bytes(data)
    code, out = run_cli(["check", str(path)])
    assert "Traceback" not in out and "internal error" not in out
    if expected == "ok":
        assert code == 0, out[:2000]
        assert run_cli(["compile", str(path), "--emit", "json"])[0] == 0
        code, out = run_cli(["simulate", str(path), "--trace", "A A B C C -"])
        assert code in (0, 2), out  # 2: the 3,000-proposition spec has no 'A'
        return
    assert code == 1
    assert f"{path}:" in out and f": error: {expected}" in out, out[:2000]
    assert len(out) < 5000  # a diagnostic never echoes a 5 MB line or a 1 MB name whole


@pytest.mark.slow
def test_a_handful_through_a_real_process(tmp_path):
    """Tracebacks that `main` could not catch (at import, in argparse) show only here."""
    picked = [c for c in CASES if c[0] in ("not-500", "reward-2^100000", "bom", "latin-1")]
    picked += [(n, t.encode("utf-8"), None) for n, t in cases(2, seed=7)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for name, data, _ in picked:
        path = tmp_path / "case.cra"
        path.write_bytes(data)
        for argv in (["check", str(path)], ["simulate", str(path), "--trace", "A+A"]):
            out = subprocess.run([sys.executable, "-m", "cra_lang.cli", *argv], cwd=ROOT,
                                 env=env, capture_output=True, text=True, timeout=120)
            assert out.returncode in (0, 1, 2), (name, argv, out.stderr[-500:])
            assert "Traceback" not in out.stderr and "internal error" not in out.stderr, name


@pytest.mark.slow
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), trace_seed=st.integers(0, 2**16))
def test_generated_specs_that_check_also_compile_and_simulate(seed, trace_seed, tmp_path_factory):
    """'ok' means usable: `generate` writes deterministic, complete specs whose numbers reach
    the edge of the counters' range; whatever `check` accepts must compile and simulate."""
    path: Path = tmp_path_factory.mktemp("prop") / "gen.cra"
    path.write_text(generate(random.Random(seed)), encoding="utf-8")
    code, out = run_cli(["check", str(path)])
    assert code in (0, 1) and "internal error" not in out
    if code == 1:
        assert ": error: " in out
        return
    for emit in ("summary", "json", "dot", "python"):
        code, out = run_cli(["compile", str(path), "--emit", emit])
        assert code == 0, out
    outcome = check_case("property", path.read_text(), random.Random(trace_seed))
    assert outcome.problem is None, outcome.problem
