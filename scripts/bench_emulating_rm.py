"""Benchmark: materialising emulating reward machines (rate and peak memory).

    .venv/bin/python scripts/bench_emulating_rm.py [--horizon 1415] [--repeat 5]

Times the BFS (`cra_lang.machine.configurations.reachable`, not ours) and the table fill
(`cra_lang.analysis.emulating_rm.materialise`) separately on OfficeWorld's mail_coffee spec,
whose reachable set grows like H^2/2 (H = 1415 gives about 10^6 configurations), and reports
RM states per second and the process's peak resident memory (`resource.getrusage`).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import time
from pathlib import Path

import cra_lang
from cra_lang.analysis.emulating_rm import materialise
from cra_lang.machine.configurations import reachable

SPEC = Path(__file__).resolve().parents[1] / "specs" / "officeworld" / "mail_coffee.cra"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=int, default=1415)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    m = cra_lang.load_machine(SPEC)
    bfs, fill = [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        reach = reachable(m, args.horizon, max_configs=10**8)
        t1 = time.perf_counter()
        rm = materialise(m, args.horizon, reach)
        t2 = time.perf_counter()
        bfs.append(t1 - t0)
        fill.append(t2 - t1)
    n = rm.num_states
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    b, f = statistics.median(bfs), statistics.median(fill)
    print(f"spec {SPEC.name}, H = {args.horizon}: {n:,} RM states, "
          f"{rm.num_transitions:,} transitions (median of {args.repeat}; "
          f"load average {os.getloadavg()[0]:.1f})")
    print(f"  table fill (materialise): {f:.3f} s = {n / f:,.0f} RM states/s "
          f"({rm.num_transitions / f:,.0f} transitions/s); best {min(fill):.3f} s = "
          f"{n / min(fill):,.0f} RM states/s")
    print(f"  BFS (reachable):          {b:.3f} s")
    print(f"  end to end:               {b + f:.3f} s = {n / (b + f):,.0f} RM states/s")
    print(f"  peak RSS: {peak_mb:,.0f} MiB")


if __name__ == "__main__":
    main()
