"""Benchmark of the lockstep engine (issue 11) on LetterWorld A^N B C^N, thesis preset.

Workloads, each timed as whole training runs (setup, evaluations and all):

* ``cql-lockstep``: CQL, S seeds (default 100) x T steps in one process;
* ``ql-lockstep``: QL at 1,000 seeds;
* ``cql-engine-1`` / ``cql-process-1``: one CQL seed in the engine and in today's single-seed
  learner (`cra_lang.experiments.run.train_run`, the process runner's unit of work) on the same
  config, interleaved round by round so load bursts hit both alike; the median of the rounds;
* ``process``: the process-per-seed runner measured: `--cores` processes, one CQL seed each
  (train_run, the same config and steps as the CQL lockstep run), aggregate steps/s;
* ``pycrm``: pyrewardmachines 1.1.1's CounterfactualQLearningAgent, one seed on its LetterWorld
  (`cra_lang.bench.cql.pycrm_run`: training steps only), steps/s and counterfactual updates/s;
* ``crm-update``: the CRM update over the emulating RM (LetterWorld anbcn and OfficeWorldMail
  mail_coffee, rm_horizon 60), S seeds, per step: the engine's `learn` against the bare-numpy
  limit -- the same gathers and vectorised Q update on arrays of the same shapes (Q, the
  transition tables, the step's observations, actions and labels replayed), no engine -- timed
  step by step in turn, medians; with `--q-dtype-float32` the float32 engine too;
* ``q_dtype``: the CQL lockstep run with float32 Q next to the float64 one.

Aggregate throughput is env steps of all seeds per wall second.  The load average and the
process's CPU seconds are printed with the figures: on a shared machine they say what the
figures are worth.

Run: ``cra bench lockstep -- [--quick] [--out bench.json]``.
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


def run_lockstep(algo: str, seeds: int, steps: int, **hyper: Any) -> dict[str, Any]:
    """One engine run: wall and CPU seconds, aggregate steps/s, how many seeds solved."""
    from cra_lang.rl.tabular.lockstep import memory_bytes, train_lockstep

    cfg = make_config(algo, steps)
    cfg.hypers[algo].update(hyper)
    cpu = time.process_time()
    wall, curves = _timed(lambda: train_lockstep(cfg, algo, range(seeds)))
    solved = [c["steps_to_solve"] for c in curves]
    return {"algo": algo, "seeds": seeds, "steps": steps, "hyper": hyper, "wall_s": wall,
            "cpu_s": time.process_time() - cpu,
            "aggregate_steps_per_s": seeds * steps / wall,
            "solved": sum(x is not None for x in solved), "steps_to_solve": solved,
            "memory_bound_bytes": memory_bytes(cfg, algo, seeds), "load": os.getloadavg()}


def _process_seed(args: tuple[str, int, int]) -> float:
    """One process-runner seed (train_run) in a worker process; its wall seconds."""
    from cra_lang.experiments.run import train_run

    algo, steps, seed = args
    cfg = make_config(algo, steps)
    start = time.perf_counter()
    train_run(cfg, algo, seed)
    return time.perf_counter() - start


def process_runner(algo: str, steps: int, cores: int) -> dict[str, Any]:
    """`cores` processes, one seed each, started together: today's aggregate, measured."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with ctx.Pool(cores) as pool:
        pool.map(abs, range(cores))  # workers up (imports happen in the timed map anyway)
        start = time.perf_counter()
        walls = pool.map(_process_seed, [(algo, steps, s) for s in range(cores)])
        wall = time.perf_counter() - start
    return {"algo": algo, "processes": cores, "steps": steps, "wall_s": wall,
            "seed_wall_s": walls, "aggregate_steps_per_s": cores * steps / wall,
            "load": os.getloadavg()}


def pycrm_cql(steps: int, seed: int) -> dict[str, Any]:
    """pycrm's CounterfactualQLearningAgent, one seed on its LetterWorld (training steps)."""
    from cra_lang.bench.cql import PYCRM_CASE, pycrm_run
    from cra_lang.bench.env import load_letterworld

    lw, _ = load_letterworld()
    stats: dict[str, float] = {}
    per_step = pycrm_run(lw, steps, seed, stats)
    return {"steps": steps, "steps_per_s": 1.0 / per_step,
            "updates_per_step": stats[PYCRM_CASE],
            "s_per_update": per_step / stats[PYCRM_CASE], "load": os.getloadavg()}


def single_seed(algo: str, steps: int, rounds: int) -> dict[str, Any]:
    """One seed in the engine vs today's learner, interleaved; medians of steps/s.

    Both run once untimed first (500 steps: imports, compiled tables), then round r trains
    seed r in each; wall and CPU seconds of every run are kept.
    """
    from cra_lang.experiments.run import train_run
    from cra_lang.rl.tabular.lockstep import train_lockstep

    warm = make_config(algo, 500)
    train_lockstep(warm, algo, [0])
    train_run(warm, algo, 0)
    cfg = make_config(algo, steps)
    load = os.getloadavg()
    runs: dict[str, list[float]] = {k: [] for k in ("engine", "process", "engine_cpu",
                                                    "process_cpu")}
    for r in range(rounds):
        for name, fn in (("engine", lambda r=r: train_lockstep(cfg, algo, [r])),
                         ("process", lambda r=r: train_run(cfg, algo, r))):
            cpu = time.process_time()
            w, _ = _timed(fn)
            runs[f"{name}_cpu"].append(time.process_time() - cpu)
            runs[name].append(steps / w)
    e, p = statistics.median(runs["engine"]), statistics.median(runs["process"])
    return {"algo": algo, "steps": steps, "rounds": rounds, "engine_steps_per_s": runs["engine"],
            "process_steps_per_s": runs["process"], "engine_cpu_s": runs["engine_cpu"],
            "process_cpu_s": runs["process_cpu"], "engine_median": e, "process_median": p,
            "engine_over_process": e / p, "load_start": load, "load": os.getloadavg()}


def format_single(s: dict[str, Any]) -> str:
    """The report of a --single-only run: the one-seed pair with CPU seconds and load."""
    med = statistics.median
    return (f"load average at start {s['load_start'][0]:.2f}, end {s['load'][0]:.2f}\n"
            f"one {s['algo'].upper()} seed, {s['steps']:,} steps, median of {s['rounds']} "
            f"interleaved rounds: engine {s['engine_median']:,.0f} steps/s (runs "
            f"{[round(x) for x in s['engine_steps_per_s']]}, median CPU "
            f"{med(s['engine_cpu_s']):.2f} s), today's learner {s['process_median']:,.0f} "
            f"steps/s (runs {[round(x) for x in s['process_steps_per_s']]}, median CPU "
            f"{med(s['process_cpu_s']):.2f} s): engine/today {s['engine_over_process']:.3f}  "
            f"[target >= 0.5: {_target(s['engine_over_process'] >= 0.5)}]")


def run_benchmark(cql_seeds: int, cql_steps: int, ql_seeds: int, ql_steps: int,
                  single_steps: int, rounds: int, big_rounds: int, cores: int,
                  pycrm_steps: int = 20_000, crm_seeds: int = 100, crm_steps: int = 200,
                  crm_warm: int = 100, float32: bool = True) -> dict[str, Any]:
    """Every workload; the big runs `big_rounds` times each (median), interleaved."""
    res: dict[str, Any] = {"load_start": os.getloadavg(), "cores": cores,
                           "cpu_count": os.cpu_count(), "cpu_start": time.process_time()}
    res["single"] = _said("single seed", single_seed("cql", single_steps, rounds))
    res["crm"] = crm_updates(crm_seeds, crm_steps, crm_warm)  # before the long runs
    if big_rounds == 0:  # --crm-only
        return {**res, "load_end": os.getloadavg(), "cpu_s": time.process_time()
                - res.pop("cpu_start")}
    runs: dict[str, list[dict[str, Any]]] = {k: [] for k in
                                             ("cql", "cql32", "ql", "process", "pycrm")}
    for r in range(big_rounds):
        runs["cql"].append(_said("cql", run_lockstep("cql", cql_seeds, cql_steps)))
        if float32:
            runs["cql32"].append(_said("cql float32", run_lockstep(
                "cql", cql_seeds, cql_steps, q_dtype="float32")))
        runs["ql"].append(_said("ql", run_lockstep("ql", ql_seeds, ql_steps)))
        runs["process"].append(_said("process", process_runner("cql", cql_steps, cores)))
        runs["pycrm"].append(_said("pycrm", pycrm_cql(pycrm_steps, r)))
    res.update(runs)
    med = statistics.median
    for k in ("cql", "cql32", "ql", "process"):
        if runs[k]:
            res[f"{k}_median_aggregate"] = med(x["aggregate_steps_per_s"] for x in runs[k])
            res[f"{k}_median_wall_s"] = med(x["wall_s"] for x in runs[k])
    res["pycrm_median_steps_per_s"] = med(x["steps_per_s"] for x in runs["pycrm"])
    res["cql_over_process"] = res["cql_median_aggregate"] / res["process_median_aggregate"]
    res["cql_over_pycrm"] = res["cql_median_aggregate"] / res["pycrm_median_steps_per_s"]
    res["load_end"] = os.getloadavg()
    res["cpu_s"] = time.process_time() - res.pop("cpu_start")
    return res


def _said(what: str, figures: dict[str, Any]) -> dict[str, Any]:
    """Print one workload's raw figures to stderr as it finishes (a long run shows its way)."""
    import sys

    shown = {k: v for k, v in figures.items() if not isinstance(v, list) or len(v) <= 5}
    print(f"[lockstep bench] {what}: {json.dumps(shown, default=str)}", file=sys.stderr,
          flush=True)
    return figures


def crm_updates(seeds: int, steps: int, warm: int) -> list[dict[str, Any]]:
    """The CRM update vs the bare-numpy limit, each case, float64 and float32 Q."""
    from cra_lang.bench.lockstep_update import CASES, crm_update

    return [_said("crm update", crm_update(case, seeds, steps, warm,
                                           **({"q_dtype": d} if d else {})))
            for case in CASES for d in (None, "float32")]


def _target(ok: bool) -> str:
    return "met" if ok else "MISSED"


def format_report(res: dict[str, Any]) -> str:
    """The figures with their targets (issue 11), the load and CPU seconds."""
    s = res["single"]
    cql0, ql0, pc = res["cql"][0], res["ql"][0], res["pycrm"]
    lines = [
        f"load average at start {res['load_start'][0]:.2f}, end {res['load_end'][0]:.2f} "
        f"({res['cpu_count']} CPUs); benchmark process CPU {res['cpu_s']:.0f} s",
        f"CQL lockstep {cql0['seeds']} seeds x {cql0['steps']:,} steps: median wall "
        f"{res['cql_median_wall_s']:.1f} s (walls {[round(r['wall_s'], 1) for r in res['cql']]},"
        f" CPU {[round(r['cpu_s'], 1) for r in res['cql']]} s), "
        f"{res['cql_median_aggregate']:,.0f} aggregate steps/s, solved "
        f"{[r['solved'] for r in res['cql']]} of {cql0['seeds']}  [target <= 60 s: "
        f"{_target(res['cql_median_wall_s'] <= 60)}]",
        f"  process runner, {res['cores']} processes x 1 seed x {cql0['steps']:,} steps: "
        f"{res['process_median_aggregate']:,.0f} aggregate steps/s -> lockstep "
        f"{res['cql_over_process']:.1f}x  [target >= 8x: {_target(res['cql_over_process'] >= 8)}]",
        f"  pycrm CQL, one seed, {pc[0]['steps']:,} steps: {res['pycrm_median_steps_per_s']:,.0f} "
        f"steps/s ({pc[0]['updates_per_step']:.1f} updates/step) -> lockstep "
        f"{res['cql_over_pycrm']:.0f}x  [target >= 50x: {_target(res['cql_over_pycrm'] >= 50)}]",
    ]
    if res.get("cql32"):
        lines.append(f"  float32 Q: median wall {res['cql32_median_wall_s']:.1f} s, "
                     f"{res['cql32_median_aggregate']:,.0f} aggregate steps/s, solved "
                     f"{[r['solved'] for r in res['cql32']]}")
    lines += [
        f"QL lockstep {ql0['seeds']} seeds x {ql0['steps']:,} steps: "
        f"{res['ql_median_aggregate']:,.0f} aggregate steps/s, solved "
        f"{[r['solved'] for r in res['ql']]} of {ql0['seeds']}  [target >= 500k: "
        f"{_target(res['ql_median_aggregate'] >= 500_000)}]",
        f"one CQL seed, {s['steps']:,} steps, median of {s['rounds']}: engine "
        f"{s['engine_median']:,.0f}/s, today's learner {s['process_median']:,.0f}/s "
        f"(engine/today {s['engine_over_process']:.2f})  [target >= 0.5: "
        f"{_target(s['engine_over_process'] >= 0.5)}]",
    ]
    pycrm_ns = statistics.median(x["s_per_update"] for x in pc) * 1e9
    for c in res["crm"]:
        dtype = c["hyper"].get("q_dtype", "float64")
        lines.append(
            f"CRM update, {c['case']}, {c['seeds']} seeds, {dtype}: {c['pairs_per_step']:,} "
            f"updates/step, engine {c['engine_s_per_step'] * 1e3:.2f} ms/step "
            f"({c['engine_ns_per_update']:.1f} ns/update), bare numpy "
            f"{c['bare_s_per_step'] * 1e3:.2f} ms ({c['bare_ns_per_update']:.1f} ns/update): "
            f"{c['engine_over_bare']:.2f}x the limit  [target <= 2x: "
            f"{_target(c['engine_over_bare'] <= 2)}]; pycrm {pycrm_ns:,.0f} ns/update "
            f"({pycrm_ns / c['engine_ns_per_update']:,.0f}x the engine's)")
    return "\n".join(lines)


def format_crm(res: dict[str, Any]) -> str:
    """The report of a --crm-only run: the CRM update lines."""
    lines = [f"load average at start {res['load_start'][0]:.2f}, end {res['load_end'][0]:.2f}"]
    for c in res["crm"]:
        lines.append(f"CRM update, {c['case']}, {c['seeds']} seeds, "
                     f"{c['hyper'].get('q_dtype', 'float64')}: {c['pairs_per_step']:,} "
                     f"updates/step, engine {c['engine_s_per_step'] * 1e3:.2f} ms/step, bare "
                     f"numpy {c['bare_s_per_step'] * 1e3:.2f} ms: {c['engine_over_bare']:.2f}x")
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
    p.add_argument("--cores", type=int, default=2, help="processes of the process runner")
    p.add_argument("--pycrm-steps", type=int, default=20_000)
    p.add_argument("--crm-seeds", type=int, default=100)
    p.add_argument("--crm-steps", type=int, default=200, help="timed CRM update steps")
    p.add_argument("--crm-warm", type=int, default=100, help="CRM steps before timing")
    p.add_argument("--crm-only", action="store_true",
                   help="only the single-seed pair and the CRM update (no many-seed runs)")
    p.add_argument("--single-only", action="store_true",
                   help="only the single-seed pair (cql-engine-1 / cql-process-1)")
    p.add_argument("--no-float32", action="store_true",
                   help="skip the float32 CQL lockstep runs (the CRM update is timed in both)")
    p.add_argument("--quick", action="store_true", help="tiny sizes (a smoke test)")
    p.add_argument("--out", type=Path, help="write the raw figures as JSON here")
    args = p.parse_args(argv)
    if min(args.cql_seeds, args.cql_steps, args.ql_seeds, args.ql_steps, args.single_steps,
           args.rounds, args.big_rounds, args.cores, args.pycrm_steps, args.crm_seeds,
           args.crm_steps, args.crm_warm) <= 0:
        p.error("every size must be positive")
    if args.quick:
        args.cql_seeds, args.cql_steps, args.ql_seeds, args.ql_steps = 4, 2000, 8, 2000
        args.single_steps, args.rounds, args.pycrm_steps = 1000, 1, 1000
        args.crm_seeds, args.crm_steps, args.crm_warm = 3, 5, 5
    if args.single_only:
        single = _said("single seed", single_seed("cql", args.single_steps, args.rounds))
        print(format_single(single))
        if args.out is not None:
            args.out.write_text(json.dumps({"single": single}, indent=1), encoding="utf-8")
        return 0
    res = run_benchmark(args.cql_seeds, args.cql_steps, args.ql_seeds, args.ql_steps,
                        args.single_steps, args.rounds, 0 if args.crm_only else args.big_rounds,
                        args.cores,
                        args.pycrm_steps, args.crm_seeds, args.crm_steps, args.crm_warm,
                        not args.no_float32)
    print(format_report(res) if "cql" in res else format_crm(res))
    if args.out is not None:
        args.out.write_text(json.dumps(res, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
