"""The emulating-RM benchmark: materialising Theorem 5's RM (rate and peak memory).

Times the BFS (`cra_lang.machine.configurations.reachable`) and the table fill
(`cra_lang.analysis.emulating_rm.materialise`) separately on OfficeWorld's mail_coffee spec,
whose reachable set grows like H^2/2 (H = 1415 gives about 10^6 configurations), and reports
RM states per second and the process's peak resident memory (`resource.getrusage`).  There is
no pycrm side; the two sides checked before timing are the RM's tables and the CRA they
emulate: for a seeded sample of RM states, every label's RM successor must be the
configuration `Machine.step_batch` reaches (unless cut at the horizon), with the same reward.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from cra_lang.bench.common import BenchError, Say, environment, quiet, spec_path
from cra_lang.bench.timing import Progress, interleaved_runs

SPEC = "specs/officeworld/mail_coffee.cra"
MAX_CONFIGS = 10**8


def verify_tables(rm: Any, samples: int, seed: int) -> dict[str, int]:
    """Check a seeded sample of RM rows against the CRA; BenchError at the first difference."""
    m = rm.cra
    rng = np.random.default_rng(seed)
    live = np.flatnonzero(~rm.terminal)
    rows = live if live.size <= samples else np.sort(rng.choice(live, samples, replace=False))
    const = np.array([r.constant if r.is_constant else np.nan for r in m.rewards])
    checked = 0
    for lab in range(m.num_labels):
        ns, nc, r, _ = m.step_batch(rm.states[rows], rm.counters[rows], lab,
                                    with_rewards=m.is_constant)
        keep = ~rm.cut[rows, lab]
        nxt = rm.next_state[rows, lab]
        same = (rm.states[nxt] == ns) & (rm.counters[nxt] == nc).all(axis=1)
        if m.is_constant:
            same &= const[rm.reward_id[rows, lab]] == r
        bad = np.flatnonzero(keep & ~same)
        if bad.size:
            i = int(rows[bad[0]])
            raise BenchError(f"emulating RM state {rm.names()[i]} on "
                             f"{m.alphabet.format(lab)} goes to {rm.names()[int(nxt[bad[0]])]}"
                             f", the CRA to ({m.states[int(ns[bad[0]])]}, "
                             f"{tuple(nc[bad[0]].tolist())})")
        checked += int(keep.sum())
    return {"rm_states_sampled": int(rows.size), "transitions_checked": checked}


def run_benchmark(horizon: int = 1415, repeats: int = 5, verify_samples: int = 100_000,
                  seed: int = 0, say: Say = quiet,
                  on_round: Progress | None = None) -> dict[str, object]:
    """Verify the RM, then time BFS and fill in interleaved rounds; a JSON-ready dict."""
    import resource

    import cra_lang
    from cra_lang.analysis.emulating_rm import materialise
    from cra_lang.machine.configurations import reachable

    if horizon < 1 or repeats < 1 or verify_samples < 1:
        raise BenchError("--horizon, --repeats and --verify-samples must be >= 1")
    m = cra_lang.load_machine(spec_path(SPEC))
    say("emulating-rm: materialising and verifying")
    reach = reachable(m, horizon, max_configs=MAX_CONFIGS)
    rm = materialise(m, horizon, reach)
    checked = verify_tables(rm, verify_samples, seed)

    def bfs(_round: int) -> float:
        t0 = time.perf_counter()
        reachable(m, horizon, max_configs=MAX_CONFIGS)
        return (time.perf_counter() - t0) / len(reach)

    def fill(_round: int) -> float:
        t0 = time.perf_counter()
        materialise(m, horizon, reach)
        return (time.perf_counter() - t0) / len(reach)

    say("emulating-rm: timing")
    t = interleaved_runs({"bfs": bfs, "fill": fill}, repeats, on_round)
    n = rm.num_states
    b, f = t["bfs"].median * n, t["fill"].median * n
    best = min(t["fill"].samples) * n
    return {"benchmark": "emulating-rm", "spec": SPEC, "horizon": horizon, "repeats": repeats,
            "rm_states": n, "rm_transitions": rm.num_transitions, "verified": checked,
            "fill_s": f, "fill_best_s": best, "fill_rm_states_per_s": n / f,
            "fill_best_rm_states_per_s": n / best, "fill_transitions_per_s":
            rm.num_transitions / f, "bfs_s": b, "end_to_end_s": b + f,
            "end_to_end_rm_states_per_s": n / (b + f),
            "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "environment": environment()}


def format_report(res: dict[str, Any]) -> str:
    """The fill, BFS and end-to-end rates and the peak memory, as the docs' table."""
    n = res["rm_states"]
    load = res["environment"]["load_average"]
    return "\n".join([
        f"spec {res['spec']}, H = {res['horizon']}: {n:,} RM states, "
        f"{res['rm_transitions']:,} transitions (median of {res['repeats']}"
        + (f"; load average {load:.1f})" if load is not None else ")"),
        f"verified: {res['verified']['transitions_checked']:,} transitions of "
        f"{res['verified']['rm_states_sampled']:,} sampled RM states agree with the CRA",
        f"  table fill (materialise): {res['fill_s']:.3f} s = "
        f"{res['fill_rm_states_per_s']:,.0f} RM states/s "
        f"({res['fill_transitions_per_s']:,.0f} transitions/s); best "
        f"{res['fill_best_s']:.3f} s = {res['fill_best_rm_states_per_s']:,.0f} RM states/s",
        f"  BFS (reachable):          {res['bfs_s']:.3f} s",
        f"  end to end:               {res['end_to_end_s']:.3f} s = "
        f"{res['end_to_end_rm_states_per_s']:,.0f} RM states/s",
        f"  peak RSS: {res['peak_rss_mib']:,.0f} MiB"])
