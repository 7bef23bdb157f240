"""Benchmark of the lockstep engine (issue 11) on LetterWorld A^N B C^N, thesis preset.

Workloads, each timed as whole training runs (setup, evaluations and all):

* ``cql-lockstep``: CQL, S seeds (default 100) x T steps in one process;
* ``ql-lockstep``: QL at 1,000 seeds;
* ``cql-engine-1`` / ``cql-process-1``: one CQL seed in the engine and in today's single-seed
  learner (`cra_lang.experiments.run.train_run`, the process runner's unit of work) on the same
  config, interleaved round by round so load bursts hit both alike; the median of the rounds.

Aggregate throughput is env steps of all seeds per wall second.  Today's process-per-seed
runner on C cores cannot beat C x the single-seed throughput (one seed per process, no
sharing), so the comparison uses that optimistic bound (`--cores`, default 2).  The load
average is printed with the figures: on a shared machine it says what they are worth.

Run: ``python -m cra_lang.bench.lockstep [--quick] [--out bench.json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

SPEC = Path(__file__).resolve().parents[2] / "specs" / "letterworld" / "anbcn.cra"


def make_config(algo: str, steps: int, eval_every: int = 1000, eval_episodes: int = 10):
    """The study's config: anbcn, LetterWorld-v0, the thesis-letterworld preset."""
    from cra_lang.experiments.run import ExperimentConfig
    from cra_lang.rl.presets import get_preset

    preset = get_preset("thesis-letterworld")
    hyper = replace(preset.hyper(algo)).to_dict()
    return ExperimentConfig(str(SPEC), SPEC.read_text(encoding="utf-8"), "LetterWorld-v0",
                            (algo,), preset.name, {algo: hyper}, steps, 1,
                            eval_every=eval_every, eval_episodes=eval_episodes)


def _timed(fn: Callable[[], Any]) -> tuple[float, Any]:
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


def run_lockstep(algo: str, seeds: int, steps: int) -> dict[str, Any]:
    """One engine run: wall seconds, aggregate steps/s, how many seeds solved."""
    from cra_lang.rl.tabular.lockstep import memory_bytes, train_lockstep

    cfg = make_config(algo, steps)
    wall, curves = _timed(lambda: train_lockstep(cfg, algo, range(seeds)))
    solved = sum(c["steps_to_solve"] is not None for c in curves)
    return {"algo": algo, "seeds": seeds, "steps": steps, "wall_s": wall,
            "aggregate_steps_per_s": seeds * steps / wall, "solved": solved,
            "memory_bound_bytes": memory_bytes(cfg, algo, seeds), "load": os.getloadavg()}


def single_seed(algo: str, steps: int, rounds: int) -> dict[str, Any]:
    """One seed in the engine vs today's learner, interleaved; medians of steps/s."""
    from cra_lang.experiments.run import train_run
    from cra_lang.rl.tabular.lockstep import train_lockstep

    cfg = make_config(algo, steps)
    engine: list[float] = []
    process: list[float] = []
    for r in range(rounds):
        w, _ = _timed(lambda r=r: train_lockstep(cfg, algo, [r]))
        engine.append(steps / w)
        w, _ = _timed(lambda r=r: train_run(cfg, algo, r))
        process.append(steps / w)
    e, p = statistics.median(engine), statistics.median(process)
    return {"algo": algo, "steps": steps, "rounds": rounds, "engine_steps_per_s": engine,
            "process_steps_per_s": process, "engine_median": e, "process_median": p,
            "engine_over_process": e / p, "load": os.getloadavg()}


def run_benchmark(cql_seeds: int, cql_steps: int, ql_seeds: int, ql_steps: int,
                  single_steps: int, rounds: int, big_rounds: int, cores: int) -> dict[str, Any]:
    """Every workload; the big runs `big_rounds` times each (median), interleaved."""
    res: dict[str, Any] = {"load_start": os.getloadavg(), "cores": cores,
                           "cpu_count": os.cpu_count()}
    res["single"] = single_seed("cql", single_steps, rounds)
    cql, ql = [], []
    for _ in range(big_rounds):
        cql.append(run_lockstep("cql", cql_seeds, cql_steps))
        ql.append(run_lockstep("ql", ql_seeds, ql_steps))
    res["cql"], res["ql"] = cql, ql
    res["cql_median_aggregate"] = statistics.median(r["aggregate_steps_per_s"] for r in cql)
    res["cql_median_wall_s"] = statistics.median(r["wall_s"] for r in cql)
    res["ql_median_aggregate"] = statistics.median(r["aggregate_steps_per_s"] for r in ql)
    bound = cores * res["single"]["process_median"]
    res["process_per_seed_bound"] = bound
    res["cql_over_process_bound"] = res["cql_median_aggregate"] / bound
    res["load_end"] = os.getloadavg()
    return res


def format_report(res: dict[str, Any]) -> str:
    s = res["single"]
    cql0, ql0 = res["cql"][0], res["ql"][0]
    lines = [
        f"load average at start {res['load_start'][0]:.2f}, end {res['load_end'][0]:.2f} "
        f"({res['cpu_count']} CPUs)",
        f"CQL lockstep {cql0['seeds']} seeds x {cql0['steps']} steps: median wall "
        f"{res['cql_median_wall_s']:.1f} s, {res['cql_median_aggregate']:,.0f} aggregate "
        f"steps/s, solved {[r['solved'] for r in res['cql']]} of {cql0['seeds']}",
        f"  vs today's process-per-seed on {res['cores']} cores (bound: cores x single seed "
        f"{s['process_median']:,.0f}/s): {res['cql_over_process_bound']:.1f}x",
        f"QL lockstep {ql0['seeds']} seeds x {ql0['steps']} steps: "
        f"{res['ql_median_aggregate']:,.0f} aggregate steps/s, solved "
        f"{[r['solved'] for r in res['ql']]} of {ql0['seeds']}",
        f"one CQL seed, {s['steps']} steps, median of {s['rounds']}: engine "
        f"{s['engine_median']:,.0f}/s, today's learner {s['process_median']:,.0f}/s "
        f"(engine/today {s['engine_over_process']:.2f})",
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m cra_lang.bench.lockstep",
                                description=__doc__.splitlines()[0])
    p.add_argument("--cql-seeds", type=int, default=100)
    p.add_argument("--cql-steps", type=int, default=100_000)
    p.add_argument("--ql-seeds", type=int, default=1000)
    p.add_argument("--ql-steps", type=int, default=20_000)
    p.add_argument("--single-steps", type=int, default=20_000)
    p.add_argument("--rounds", type=int, default=3, help="rounds of the single-seed pair")
    p.add_argument("--big-rounds", type=int, default=1, help="rounds of the many-seed runs")
    p.add_argument("--cores", type=int, default=2)
    p.add_argument("--quick", action="store_true", help="tiny sizes (a smoke test)")
    p.add_argument("--out", type=Path, help="write the raw figures as JSON here")
    args = p.parse_args(argv)
    if min(args.cql_seeds, args.cql_steps, args.ql_seeds, args.ql_steps, args.single_steps,
           args.rounds, args.big_rounds, args.cores) <= 0:
        p.error("every size must be positive")
    if args.quick:
        args.cql_seeds, args.cql_steps, args.ql_seeds, args.ql_steps = 4, 2000, 8, 2000
        args.single_steps, args.rounds = 1000, 1
    res = run_benchmark(args.cql_seeds, args.cql_steps, args.ql_seeds, args.ql_steps,
                        args.single_steps, args.rounds, args.big_rounds, args.cores)
    print(format_report(res))
    if args.out is not None:
        args.out.write_text(json.dumps(res, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
