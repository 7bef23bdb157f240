"""One DQN gradient step (`StackedQ.update`) under MKL/ATen settings, by CPU time.

The breakdown behind docs/benchmarks.md "Numerics": which library setting the portable mode's
cost comes from.  Each setting runs in a fresh process (MKL and ATen read theirs once), rounds
interleaved, medians of 7 × 50 steps each, CPU time (a loaded host distorts it least).

Usage: PYTHONPATH=. python scripts/experiments/numerics_step_cost.py [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

SETTINGS = {
    "CNR off, ATen native": {"CRA_NUMERICS": "native"},
    "MKL CNR AUTO (invariant)": {"CRA_NUMERICS": "native", "MKL_CBWR": "AUTO"},
    "MKL CNR COMPATIBLE": {"CRA_NUMERICS": "native", "MKL_CBWR": "COMPATIBLE"},
    "ATen AVX2": {"CRA_NUMERICS": "native", "ATEN_CPU_CAPABILITY": "avx2"},
    "portable (COMPATIBLE + AVX2)": {"CRA_NUMERICS": "portable"},
}
CLEAN = ("MKL_CBWR", "ATEN_CPU_CAPABILITY", "CRA_NUMERICS", "CRA_NUMERICS_SET")


def child() -> dict[str, float | str]:
    import torch

    from cra_lang.rl.deep.numerics import ensure
    from cra_lang.rl.deep.stacked import Layout, StackedQ, UpdateConfig, init_params

    torch.set_num_threads(1)
    out: dict[str, float | str] = {"numerics": ensure().describe()}
    for hidden in (64, 256):
        for k in (1, 10):
            lay = Layout((20, hidden, hidden, 5))
            q = StackedQ(lay, init_params(lay, list(range(k))), UpdateConfig())
            g = torch.Generator().manual_seed(0)
            batch = (torch.rand(k, 96, 20, generator=g), torch.randint(0, 5, (k, 96), generator=g),
                     torch.randn(k, 96, generator=g), torch.rand(k, 96, 20, generator=g),
                     torch.zeros(k, 96))
            for _ in range(20):
                q.update(*batch)
            samples = []
            for _ in range(7):
                t = time.process_time()
                for _ in range(50):
                    q.update(*batch)
                samples.append((time.process_time() - t) / 50 * 1e6)
            out[f"{hidden}x{hidden}, K={k}"] = statistics.median(samples)
    return out


def main() -> int:
    if sys.argv[1:] == ["--child"]:
        print(json.dumps(child()))
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    runs: dict[str, list[dict]] = {name: [] for name in SETTINGS}
    base = {k: v for k, v in os.environ.items() if k not in CLEAN}
    for _ in range(args.rounds):
        for name, env in SETTINGS.items():
            done = subprocess.run([sys.executable, __file__, "--child"], env=base | env,
                                  capture_output=True, text=True, check=True)
            runs[name].append(json.loads(done.stdout.strip().splitlines()[-1]))
    keys = [k for k in runs["CNR off, ATen native"][0] if k != "numerics"]
    print("| setting | in effect | " + " | ".join(f"{k} (µs)" for k in keys) + " |")
    print("|---|---|" + "---:|" * len(keys))
    for name, xs in runs.items():
        cells = [f"{statistics.median(x[k] for x in xs):,.0f}" for k in keys]
        print(f"| {name} | {xs[0]['numerics']} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
