"""`cra bench deep`: the deep lockstep trainer vs pycrm's CounterfactualDQN, one run, same work.

Both sides train CDQN on PuckWorld with the same MLP (64, 64), batch 96 (ours: 32 × |U| = 3
live states), β = 4 gradient steps per train_freq = 4 env steps, learning_starts 1000, and 33
counterfactual rows per env step (ours: the reachable live configurations of
t1t2t3_sparse.cra; pycrm: 3 states × 11 counter configurations, `cra_lang.bench.cdqn`).  The
work settings of both built models are compared before timing.  Timed, in interleaved rounds
(medians reported): pycrm's `learn(steps)`; our trainer's loop with 1 seed and with K seeds
(greedy evaluations excluded).  Reported: env steps/s of one seed and the aggregate over K
seeds (K × steps / time), each as a ratio to pycrm's from the same rounds.

`--levers` instead times our trainer alone under issue 29's learner levers: action repeat k = 1
and 4, n-step returns n = 1 and 3 (CDQN as above, K seeds; env steps on the decision clock, k
per decision), with the gradient steps each run took.

`--kernels` instead times one gradient step of K networks four ways (our hand-written batched
backward; autograd over the same stacked tensors; `torch.func` vmap over
`stack_module_state`; K separate SB3-style modules), eager and under `torch.compile`.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from types import SimpleNamespace
from typing import Any

from cra_lang.bench.common import BenchError, environment, spec_path
from cra_lang.bench.timing import interleaved_runs

SPEC = "specs/puckworld/t1t2t3_sparse.cra"
HYPER = {"learning_rate": 1e-4, "learning_starts": 1000, "batch_size": 32, "train_freq": 4,
         "gradient_steps": 1, "beta": 4, "target_update_interval": 10_000, "tau": 1.0,
         "exploration_fraction": 0.1, "exploration_final_eps": 0.01, "net_arch": [64, 64]}


def _config(steps: int, device: str, **levers: Any) -> SimpleNamespace:
    from pathlib import Path

    from cra_lang.rl.presets import deep_hyper

    path = spec_path(SPEC)
    h = deep_hyper("a3-sparse", **{k: tuple(v) if k == "net_arch" else v
                                   for k, v in HYPER.items()}, **levers).to_dict()
    h["net_arch"] = list(h["net_arch"])
    return SimpleNamespace(spec_text=Path(path).read_text(encoding="utf-8"), spec_path=str(path),
                           env_id="PuckWorld-v0", env_kwargs={}, hypers={"cdqn": h},
                           steps=steps, eval_every=steps, eval_episodes=1, device=device)


def build_ours(steps: int, seeds: list[int], device: str, **levers: Any) -> Any:
    from cra_lang.rl.deep.lockstep import build, resolve_device

    return build(_config(steps, device, **levers), "cdqn", seeds, resolve_device(device))


def our_work(agent: Any) -> dict[str, Any]:
    h = agent.hyper
    return {"batch_size": agent.plan.batch, "gradient_steps": agent.plan.gradient_steps,
            "train_freq": h.train_freq, "learning_starts": h.learning_starts,
            "target_update_interval": h.target_update_interval, "tau": h.tau,
            "net_arch": list(h.net_arch), "counterfactuals_per_step": agent.gen.n}


def pycrm_work(steps: int) -> dict[str, Any]:
    from cra_lang.bench.cdqn import build_pycrm, work_settings

    model, counterfactuals = build_pycrm(steps, work_settings(True))
    return {"batch_size": model.batch_size, "gradient_steps": model.gradient_steps,
            "train_freq": model.train_freq.frequency, "learning_starts": model.learning_starts,
            "target_update_interval": model.target_update_interval, "tau": model.tau,
            "net_arch": list(model.policy.net_arch), "counterfactuals_per_step": counterfactuals}


def verify_equal_work(steps: int, device: str) -> dict[str, Any]:
    ours, theirs = our_work(build_ours(steps, [0], device)), pycrm_work(steps)
    differ = {k: (ours[k], theirs.get(k)) for k in ours if ours[k] != theirs.get(k)}
    if differ:
        raise BenchError(f"the two CDQN setups do not do the same work (ours, pycrm): {differ}")
    return ours


def _ours_run(steps: int, k: int, device: str):
    def run(round_: int) -> float:
        from cra_lang.rl.deep.lockstep import run as train

        agent = build_ours(steps, [100 * round_ + i for i in range(k)], device)
        _, wall, eval_s = train(agent, steps, 1)
        return (wall - eval_s) / steps
    return run


def _levers_run(steps: int, k: int, device: str, updates: dict[str, int], name: str,
                **levers: Any):
    def run(round_: int) -> float:
        from cra_lang.rl.deep.lockstep import run as train

        agent = build_ours(steps, [100 * round_ + i for i in range(k)], device, **levers)
        _, wall, eval_s = train(agent, steps, 1)
        updates[name] = agent.updates
        return (wall - eval_s) / agent.decisions.env_steps(agent.decisions.total)
    return run


LEVER_POINTS = {"k1_n1": {}, "k4_n1": {"action_repeat": 4}, "k1_n3": {"n_step": 3},
                "k4_n3": {"action_repeat": 4, "n_step": 3}}


def levers_cost(repeats: int = 3, steps: int = 3000, seeds: int = 1,
                device: str = "cpu") -> dict[str, Any]:
    """Env steps/s of our CDQN under action repeat and n-step returns (`--levers`)."""
    if repeats < 1 or steps < 1 or seeds < 1:
        raise BenchError("--repeats, --steps and --seeds must be >= 1")
    import torch

    torch.set_num_threads(1)
    updates: dict[str, int] = {}
    t = interleaved_runs({name: _levers_run(steps, seeds, device, updates, name, **lv)
                          for name, lv in LEVER_POINTS.items()}, repeats)
    base = t["k1_n1"].median
    return {"benchmark": "deep-levers", "steps": steps, "repeats": repeats, "seeds": seeds,
            "device": device,
            "points": {n: {"levers": LEVER_POINTS[n], "env_steps_per_s": seeds * x.rate,
                           "speedup": base / x.median, "gradient_steps": updates[n],
                           "rounds": [seeds / v for v in x.samples]} for n, x in t.items()},
            "environment": environment()}


def format_levers(r: dict[str, Any]) -> str:
    lines = [f"deep levers: our CDQN on PuckWorld, {r['seeds']} seed(s), {r['steps']} env "
             f"steps per run, median of {r['repeats']} interleaved rounds, device {r['device']}"]
    for name, p in r["points"].items():
        lines.append(f"{name}: {p['env_steps_per_s']:.0f} env steps/s ({p['speedup']:.2f}x "
                     f"k1_n1), {p['gradient_steps']} gradient steps; rounds "
                     + ", ".join(f"{x:.0f}" for x in p["rounds"]))
    return "\n".join(lines)


def _pycrm_run(steps: int):
    def run(round_: int) -> float:
        from cra_lang.bench.cdqn import build_pycrm, work_settings

        model, _ = build_pycrm(steps, work_settings(True))
        t0 = time.perf_counter()
        model.learn(steps)
        return (time.perf_counter() - t0) / steps
    return run


def run_benchmark(repeats: int = 3, steps: int = 3000, seeds: int = 10,
                  device: str = "cpu") -> dict[str, Any]:
    if repeats < 1 or steps < 1 or seeds < 1:
        raise BenchError("--repeats, --steps and --seeds must be >= 1")
    import torch

    torch.set_num_threads(1)
    work = verify_equal_work(steps, device)
    t = interleaved_runs({"pycrm": _pycrm_run(steps), "ours_1": _ours_run(steps, 1, device),
                          f"ours_{seeds}": _ours_run(steps, seeds, device)}, repeats)
    p, o1, ok = t["pycrm"], t["ours_1"], t[f"ours_{seeds}"]
    return {"benchmark": "deep", "steps": steps, "repeats": repeats, "seeds": seeds,
            "device": device, "verified": work,
            "pycrm_steps_per_s": p.rate, "ours_1_steps_per_s": o1.rate,
            "ours_k_aggregate_steps_per_s": seeds * ok.rate,
            "ratio_1": p.median / o1.median, "ratio_k_aggregate": seeds * p.median / ok.median,
            "rounds": {n: [1 / s for s in x.samples] for n, x in t.items()},
            "environment": environment()}


NUMERICS_KEYS = ("MKL_CBWR", "ATEN_CPU_CAPABILITY", "CRA_NUMERICS", "CRA_NUMERICS_SET")


def _numerics_child(mode: str, steps: int, seeds: int, device: str, round_: int) -> dict[str, Any]:
    """Our trainer's seconds per env step, 1 seed and K seeds, in a fresh process under `mode`
    (MKL and ATen read their settings once per process, so each mode needs its own)."""
    import os
    import subprocess

    env = {k: v for k, v in os.environ.items() if k not in NUMERICS_KEYS}
    env["CRA_NUMERICS"] = mode
    code = ("import json, sys; from cra_lang.bench.deep import numerics_child_run; "
            "print(json.dumps(numerics_child_run(*map(int, sys.argv[1:4]), sys.argv[4])))")
    out = subprocess.run([sys.executable, "-c", code, str(steps), str(seeds), str(round_),
                          device], env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise BenchError(f"the {mode} child failed: {out.stderr.strip().splitlines()[-1:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def numerics_child_run(steps: int, seeds: int, round_: int, device: str) -> dict[str, Any]:
    """Seconds per env step of our trainer with 1 and K seeds: wall (evaluation excluded, as
    `run_benchmark`) and this process's CPU time (the final one-episode evaluation included),
    which a loaded host distorts less."""
    import torch

    from cra_lang.rl.deep.lockstep import run as train
    from cra_lang.rl.deep.numerics import ensure

    torch.set_num_threads(1)
    out: dict[str, Any] = {"numerics": ensure().describe()}
    for name, k in (("ours_1", 1), ("ours_k", seeds)):
        agent = build_ours(steps, [100 * round_ + i for i in range(k)], device)
        cpu = time.process_time()
        _, wall, eval_s = train(agent, steps, 1)
        out[name + "_cpu"] = (time.process_time() - cpu) / steps
        out[name] = (wall - eval_s) / steps
    return out


def numerics_cost(repeats: int = 3, steps: int = 3000, seeds: int = 10,
                  device: str = "cpu") -> dict[str, Any]:
    """Each numerics mode's speed, one fresh process per mode and round, rounds interleaved;
    ratios to `native` (torch's own kernel choices) taken within each round, then the median."""
    import statistics

    from cra_lang.rl.deep.numerics import MODES

    if repeats < 1 or steps < 1 or seeds < 1:
        raise BenchError("--repeats, --steps and --seeds must be >= 1")
    rounds: dict[str, list[dict[str, Any]]] = {m: [] for m in MODES}
    for r in range(repeats):
        for mode in MODES:
            rounds[mode].append(_numerics_child(mode, steps, seeds, device, r))
    out: dict[str, Any] = {"benchmark": "deep-numerics", "steps": steps, "repeats": repeats,
                           "seeds": seeds, "device": device, "modes": {}}
    def ratio(key: str, runs: list[dict[str, Any]]) -> float:
        return statistics.median(n[key] / x[key]
                                 for n, x in zip(rounds["native"], runs, strict=True))

    for mode, runs in rounds.items():
        out["modes"][mode] = {
            "numerics": runs[0]["numerics"],
            "ours_1_steps_per_s": 1 / statistics.median(x["ours_1"] for x in runs),
            "ours_k_aggregate_steps_per_s":
                seeds / statistics.median(x["ours_k"] for x in runs),
            "speed_vs_native_1": ratio("ours_1", runs),
            "speed_vs_native_k": ratio("ours_k", runs),
            "cpu_speed_vs_native_1": ratio("ours_1_cpu", runs),
            "cpu_speed_vs_native_k": ratio("ours_k_cpu", runs),
            "rounds_1": [1 / x["ours_1"] for x in runs],
            "rounds_k": [seeds / x["ours_k"] for x in runs]}
    out["environment"] = environment()
    return out


def format_numerics(r: dict[str, Any]) -> str:
    lines = [f"deep numerics: our CDQN trainer on PuckWorld, {r['steps']} env steps per run, "
             f"median of {r['repeats']} interleaved rounds (one process per mode and round)"]
    for mode, m in r["modes"].items():
        lines.append(f"{mode:9s} ({m['numerics']}): 1 seed {m['ours_1_steps_per_s']:.0f} "
                     f"steps/s ({m['speed_vs_native_1']:.2f}x native; CPU time "
                     f"{m['cpu_speed_vs_native_1']:.2f}x), {r['seeds']} seeds "
                     f"{m['ours_k_aggregate_steps_per_s']:.0f} aggregate "
                     f"({m['speed_vs_native_k']:.2f}x; CPU time "
                     f"{m['cpu_speed_vs_native_k']:.2f}x)")
    return "\n".join(lines)


def profile(steps: int, seeds: int, device: str, top: int = 25) -> str:
    """cProfile of one run of our trainer with the benchmark's settings (evaluations too)."""
    import cProfile
    import io
    import pstats

    import torch

    from cra_lang.rl.deep.lockstep import run as train

    if steps < 1 or seeds < 1:
        raise BenchError("--steps and --seeds must be >= 1")
    torch.set_num_threads(1)
    agent = build_ours(steps, list(range(seeds)), device)
    prof = cProfile.Profile()
    cpu, wall = time.process_time(), time.perf_counter()
    prof.runcall(train, agent, steps, 1)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(top)
    return (f"our trainer, {seeds} seeds, {steps} steps: CPU {cpu:.1f} s, wall {wall:.1f} s\n"
            + out.getvalue())


def format_report(r: dict[str, Any]) -> str:
    v = r["verified"]
    return "\n".join([
        f"deep benchmark: CDQN on PuckWorld, {r['steps']} env steps per run, median of "
        f"{r['repeats']} interleaved rounds, device {r['device']}",
        f"verified equal work: batch {v['batch_size']}, {v['gradient_steps']} gradient steps "
        f"per {v['train_freq']} env steps, net {v['net_arch']}, "
        f"{v['counterfactuals_per_step']} counterfactuals per step",
        f"pycrm CounterfactualDQN: {r['pycrm_steps_per_s']:.0f} env steps/s",
        f"ours, 1 seed:           {r['ours_1_steps_per_s']:.0f} env steps/s "
        f"({r['ratio_1']:.2f}x pycrm)",
        f"ours, {r['seeds']} seeds:         {r['ours_k_aggregate_steps_per_s']:.0f} env steps/s "
        f"aggregate ({r['ratio_k_aggregate']:.2f}x pycrm)",
        "rounds: " + "; ".join(f"{n}: {', '.join(f'{x:.0f}' for x in xs)}"
                               for n, xs in r["rounds"].items())])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="cra bench deep", description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=3000, help="env steps per run")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved rounds (median)")
    ap.add_argument("--seeds", type=int, default=10, help="K of the many-seed run")
    ap.add_argument("--device", default="cpu", choices=["cpu", "cuda", "auto"])
    ap.add_argument("--kernels", action="store_true",
                    help="instead, time one gradient step of K networks four ways")
    ap.add_argument("--profile", action="store_true",
                    help="instead, cProfile one run of our trainer (--seeds, --steps)")
    ap.add_argument("--numerics", action="store_true",
                    help="instead, time our trainer under each numerics mode (CRA_NUMERICS)")
    ap.add_argument("--levers", action="store_true",
                    help="instead, time our trainer at action repeat 1/4 and n-step 1/3 "
                         "(--seeds, --steps)")
    ap.add_argument("--json", action="store_true", help="print the full JSON result")
    args = ap.parse_args(argv)
    try:
        if args.levers:
            res = levers_cost(args.repeats, args.steps, args.seeds, args.device)
            print(json.dumps(res, indent=2) if args.json else format_levers(res))
            return 0
        if args.numerics:
            res = numerics_cost(args.repeats, args.steps, args.seeds, args.device)
            print(json.dumps(res, indent=2) if args.json else format_numerics(res))
            return 0
        if args.profile:
            print(profile(args.steps, args.seeds, args.device))
            return 0
        if args.kernels:
            from cra_lang.bench.deep_kernels import format_kernels, time_kernels

            res = time_kernels(repeats=args.repeats, seeds=args.seeds, device=args.device)
            print(json.dumps(res, indent=2) if args.json else format_kernels(res))
            return 0
        res = run_benchmark(args.repeats, args.steps, args.seeds, args.device)
    except BenchError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(json.dumps(res, indent=2) if args.json else format_report(res))
    return 0


__all__ = ["levers_cost", "main", "profile", "run_benchmark"]
