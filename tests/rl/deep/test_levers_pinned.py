"""The learner levers at their defaults train what both deep trainers trained before them.

`levers_pinned.json` holds the hashes `levers_probe` printed on the code before action repeat,
n-step returns and counter encodings existed (issue 29), in the portable numerics mode (the
same bits on every x86-64 CPU with AVX2): final networks and greedy curves of CDQN, CRM-DQN,
DQN, CDQN+RS and HCRA-DQN in the deep lockstep trainer (PuckWorld and the press-three toy) and
of CDQN, CRM-DQN, DQN and HCRA-DQN on the SB3 path.  With the levers left out of the config
(as every older experiment's config.json) and written in at their defaults, every hash must
be the same.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

ROOT = Path(__file__).resolve().parents[3]
PINNED = Path(__file__).with_name("levers_pinned.json")
CLEAN = ("MKL_CBWR", "ATEN_CPU_CAPABILITY", "CRA_NUMERICS", "CRA_NUMERICS_SET")


@pytest.mark.slow
@pytest.mark.parametrize("explicit", [False, True], ids=["left-out", "explicit-defaults"])
def test_levers_at_their_defaults_reproduce_the_pinned_runs(explicit: bool) -> None:
    env = {k: v for k, v in os.environ.items() if k not in CLEAN}
    env |= {"CRA_NUMERICS": "portable", "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-m", "tests.rl.deep.levers_probe",
                          *(["--explicit"] if explicit else [])], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout)
    if not got["numerics"].startswith("portable: MKL CNR COMPATIBLE, ATen AVX2"):
        pytest.skip(f"the pins are portable-mode bits; this host ran {got['numerics']}")
    assert got["runs"] == json.loads(PINNED.read_text())
