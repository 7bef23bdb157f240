"""Results that do not depend on the CPU: the checks of issue 26, run as other CPUs would.

Each check runs in a fresh process under each persona of `tests/isa.py` (the instruction
sets this CPU can force for torch's ATen, MKL, numpy and its OpenBLAS):

* a seed's curve is the same alone or in a batch: the K-independence tests of the deep
  lockstep trainer (DQN family, options, SAC) and of the tabular lockstep engine;
* the regression grid (tabular curves on LetterWorld and OfficeWorld, the deep smoke curves)
  equals its golden file, which was written on one CPU;
* in the `portable` numerics mode a deep run's final networks are the same bits under every
  persona (`tests/rl/deep/numerics_probe.py`).

The failure these would have caught: on an AMD EPYC with AVX-512, MKL's batched SGEMM rounded
seed k of a batch differently from seed k alone (tests/rl/deep/test_numerics.py has the
unit checks of the fix).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests import isa

pytestmark = pytest.mark.slow
pytest.importorskip("stable_baselines3")

ROOT = Path(__file__).resolve().parent.parent
PERSONAS = isa.personas()
FORCED = sorted(n for n in PERSONAS if n != "native")  # native is the ordinary test run
K_INDEPENDENCE = [
    "tests/rl/deep/test_lockstep.py::test_seed_alone_equals_seed_in_a_batch_of_ten",
    "tests/rl/deep/test_lockstep.py::test_double_q_keeps_seeds_apart_and_changes_the_curve",
    "tests/rl/deep/test_lockstep_options.py::test_seed_alone_equals_seed_in_a_batch_of_three",
    "tests/rl/deep/test_lockstep_sac.py::test_seed_alone_equals_seed_in_a_batch_of_three",
    "tests/rl/deep/test_lockstep_generic.py",
    "tests/rl/test_lockstep.py::test_results_do_not_depend_on_batching",
    "tests/rl/test_lockstep_hier.py",
]
NUMERICS_KEYS = ("MKL_CBWR", "ATEN_CPU_CAPABILITY", "CRA_NUMERICS", "CRA_NUMERICS_SET")


def _env(persona: str, **extra: str) -> dict[str, str]:
    """This process's environment without numerics settings, plus the persona's."""
    env = {k: v for k, v in os.environ.items() if k not in NUMERICS_KEYS}
    env.pop("PYTEST_XDIST_WORKER", None)
    return env | PERSONAS[persona] | extra


def _pytest(persona: str, *targets: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "-p", "no:xdist", "-x", *targets], cwd=ROOT, env=_env(persona),
                          capture_output=True, text=True, timeout=900)


@pytest.mark.parametrize("persona", FORCED)
def test_a_seed_is_the_same_alone_or_in_a_batch_as_on_another_cpu(persona: str) -> None:
    out = _pytest(persona, *K_INDEPENDENCE)
    assert out.returncode == 0, (f"persona {persona} ({PERSONAS[persona]}) on "
                                 f"{isa.describe()}:\n{out.stdout[-4000:]}{out.stderr[-2000:]}")


# the grid under the two personas farthest from this CPU's own paths (a run is ~50 s each):
# an AVX2 Intel host's (the commonest CI host), and a CPU with neither AVX2 nor AVX-512
REGRESSION_PERSONAS = [p for p in ("avx2", "baseline") if p in PERSONAS]


@pytest.mark.parametrize("persona", REGRESSION_PERSONAS)
def test_the_regression_curves_are_those_of_another_cpu(persona: str) -> None:
    out = _pytest(persona, "tests/regression/test_regression_curves.py")
    assert out.returncode == 0, (f"persona {persona} ({PERSONAS[persona]}) on "
                                 f"{isa.describe()}:\n{out.stdout[-4000:]}{out.stderr[-2000:]}")


def _probe(persona: str, mode: str) -> dict:
    env = _env(persona, CRA_NUMERICS=mode)
    if mode == "portable":  # the mode pins ATen itself; the persona varies what it cannot pin
        env.pop("ATEN_CPU_CAPABILITY", None)
    out = subprocess.run([sys.executable, "-m", "tests.rl.deep.numerics_probe"], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_portable_numerics_give_the_same_bits_as_on_another_cpu() -> None:
    results = {p: _probe(p, "portable") for p in PERSONAS}
    for p, r in results.items():
        assert r["numerics"].startswith("portable: MKL CNR COMPATIBLE, ATen AVX2"), (p, r)
        for key, hashes in r["runs"].items():
            algo, k = key.split("/")
            if k == "1":  # seed 1 alone = seed 1 of three
                assert hashes["1"] == r["runs"][f"{algo}/3"]["1"], (p, key)
    first = results["native"]["runs"]
    for p, r in results.items():
        assert r["runs"] == first, f"persona {p} ({PERSONAS[p]}) gave other bits"
