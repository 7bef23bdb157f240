"""Run the test suite as other CPUs would: once per persona of tests/isa.py.

Each persona forces the instruction sets this CPU can force for torch's ATen, MKL, numpy and
numpy's OpenBLAS (tests/isa.py says which and why), so a bitwise pin that only holds on one
kind of CPU fails here, on the developer's own machine, instead of on the next CI host.
CI runs the K-independence tests and the regression grid this way
(tests/test_cpu_independence.py); this script runs everything, for an audit.

Usage: .venv/bin/python scripts/test_as_other_cpus.py [--persona NAME ...] [PYTEST ARGS ...]
(default: every persona but native, `-n auto -q`; e.g. `-- -m "not slow"`).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests import isa  # noqa: E402

CLEAN = ("MKL_CBWR", "ATEN_CPU_CAPABILITY", "CRA_NUMERICS", "CRA_NUMERICS_SET")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--persona", action="append", default=None,
                    help="persona to run (repeatable; default: all but native)")
    args, pytest_args = ap.parse_known_args()
    if pytest_args[:1] == ["--"]:
        pytest_args = pytest_args[1:]
    personas = isa.personas()
    chosen = args.persona or [p for p in personas if p != "native"]
    unknown = [p for p in chosen if p not in personas]
    if unknown:
        print(f"error: this CPU cannot play {unknown}; it can play {sorted(personas)}",
              file=sys.stderr)
        return 2
    print(f"CPU: {isa.describe()}")
    results = {}
    for name in chosen:
        env = {k: v for k, v in os.environ.items() if k not in CLEAN} | personas[name]
        cmd = [sys.executable, "-m", "pytest", "-p", "no:cacheprovider",
               *(pytest_args or ["-n", "auto", "-q"])]
        print(f"== {name}: {personas[name]}", flush=True)
        t0 = time.perf_counter()
        done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
        tail = (done.stdout.strip().splitlines() or ["(no output)"])[-1]
        results[name] = (done.returncode, tail, time.perf_counter() - t0)
        print(f"   exit {done.returncode} in {results[name][2]:.0f} s: {tail}", flush=True)
        if done.returncode != 0:
            print("\n".join(line for line in done.stdout.splitlines()
                            if line.startswith(("FAILED", "ERROR"))))
    return 0 if all(r[0] == 0 for r in results.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
