"""`cra bench machine|env|cql|cdqn|emulating-rm|check|lockstep|deep|ltlf`: benchmarks
(cra_lang.bench).

`check` (check-time scaling), `lockstep` (the many-seed tabular engine), `deep` (the many-seed
deep trainer) and `ltlf` (the LTLf construction, vs ltlf2dfa + MONA) have their own flags,
passed through to their module's `main`.

Each benchmark checks that its two sides agree (or do equal work) before timing, and times in
interleaved rounds reported by their median.  Only argparse is imported here; a benchmark, numpy
and pycrm load inside `run`, so building the CLI stays fast.  A progress line goes to stderr
when it is a terminal.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from typing import Any

from cra_lang.cli.progress import ProgressLine
from cra_lang.extras import EXIT_USAGE, missing_extra

HELP = "benchmark against pyrewardmachines (machine, env, cql, cdqn) and emulating-RM build"

# benchmark -> (module, help, [(modules, extra)] it needs beyond the base install)
BENCHMARKS: dict[str, tuple[str, str, list[tuple[tuple[str, ...], str]]]] = {
    "machine": ("machine", "scalar and counterfactual stepping vs pycrm 1.1.1",
                [(("pycrm",), "bench")]),
    "env": ("env", "product-MDP steps/s and counterfactual experiences/s vs pycrm",
            [(("gymnasium",), "rl"), (("pycrm",), "bench")]),
    "cql": ("cql", "tabular CQL training steps/s vs pycrm's CounterfactualQLearningAgent",
            [(("gymnasium",), "rl"), (("pycrm",), "bench")]),
    "cdqn": ("cdqn", "CDQN on PuckWorld env steps/s vs pycrm's CounterfactualDQN",
             [(("torch", "stable_baselines3"), "deep"), (("pycrm",), "bench")]),
    "emulating-rm": ("emulating_rm", "emulating-RM materialisation rate and peak memory", []),
}
# benchmark -> (module, help, extras): these parse their own flags (`main(argv)`)
PASS_THROUGH: dict[str, tuple[str, str, list[tuple[tuple[str, ...], str]]]] = {
    "check": ("check", "cra check wall time on generated large specs (chains, props x "
              "counters, imported RMs)", []),
    "lockstep": ("lockstep", "many-seed lockstep engine vs one seed of the process runner",
                 [(("gymnasium",), "rl")]),
    "deep": ("deep", "the deep lockstep trainer (1 and K seeds) vs pycrm's CounterfactualDQN",
             [(("torch", "stable_baselines3"), "deep"), (("pycrm",), "bench")]),
    "ltlf": ("ltlf", "LTLf -> minimal DFA: construction time and states per formula family, "
             "vs ltlf2dfa + MONA where installed", []),
}
DEFAULT_REPEATS = {"machine": 7, "env": 5, "cql": 3, "cdqn": 2, "emulating-rm": 5}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="bench", metavar="BENCHMARK")
    sub.required = True
    for name, (_, text, _) in BENCHMARKS.items():
        p = sub.add_parser(name, help=text, description=text)
        p.add_argument("--repeats", type=int, default=DEFAULT_REPEATS[name],
                       help="interleaved rounds; figures are their median "
                            f"(default {DEFAULT_REPEATS[name]})")
        p.add_argument("--json", action="store_true", help="print the full JSON result")
        if name != "cdqn":  # both CDQN models are seeded 0, as in the recorded figures
            p.add_argument("--seed", type=int, default=0,
                           help="seed of the recorded workload and the checks (default 0)")
        ADD[name](p)
    for name, (_, text, _) in PASS_THROUGH.items():
        p = sub.add_parser(name, help=text, add_help=False,
                           description=f"{text}; its own flags go after --: "
                                       f"cra bench {name} -- -h")
        p.add_argument("rest", nargs=argparse.REMAINDER, help="the benchmark's own flags")


def _machine_args(m: argparse.ArgumentParser) -> None:
    m.add_argument("--min-time", type=float, default=0.2, metavar="S",
                   help="least seconds per measurement (default 0.2)")
    m.add_argument("--steps", type=int, default=10_000,
                   help="recorded transitions in the scalar workload (default 10000)")
    m.add_argument("--configs", type=int, default=10_000,
                   help="configurations in the large counterfactual set (default 10000)")
    m.add_argument("--label", default="C",
                   help="label of the counterfactual step: '-', A, B or C (default C)")
    m.add_argument("--profile", action="store_true",
                   help="instead, print a cProfile of our scalar step on the workload")


def _env_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--steps", type=int, default=20_000,
                   help="wrapped steps per run (default %(default)s)")
    p.add_argument("--cf-steps", type=int, default=2_000,
                   help="ground transitions replayed for counterfactual generation "
                        "(default %(default)s)")
    p.add_argument("--verify-steps", type=int, default=5_000,
                   help="steps of pycrm's cross product checked against ours before "
                        "timing (default %(default)s)")


def _cql_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--steps", type=int, default=20_000,
                   help="training steps per case and round (default %(default)s)")
    p.add_argument("--verify-steps", type=int, default=5_000,
                   help="steps of pycrm's cross product checked against ours before "
                        "timing (default %(default)s)")


def _cdqn_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--steps", type=int, default=4_000,
                   help="env steps per run (default %(default)s)")
    p.add_argument("--no-learning", action="store_true",
                   help="learning_starts past the run: times everything but the gradient steps")
    p.add_argument("--profile", action="store_true", help="also cProfile one run of each side")


def _emulating_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--horizon", type=int, default=1415,
                   help="H; mail_coffee has about H^2/2 reachable configurations "
                        "(default %(default)s)")
    p.add_argument("--verify-samples", type=int, default=100_000,
                   help="RM states whose every transition is checked against the CRA "
                        "(default %(default)s)")


ADD = {"machine": _machine_args, "env": _env_args, "cql": _cql_args, "cdqn": _cdqn_args,
       "emulating-rm": _emulating_args}


def _kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """The benchmark's `run_benchmark` keyword arguments from its flags."""
    name = args.bench
    kw: dict[str, Any] = {"repeats": args.repeats}
    if name != "cdqn":
        kw["seed"] = args.seed
    if name == "machine":
        kw |= {"min_time": args.min_time, "steps": args.steps, "configs": args.configs,
               "label": args.label}
    elif name == "env":
        kw |= {"steps": args.steps, "cf_steps": args.cf_steps, "verify_steps": args.verify_steps}
    elif name == "cql":
        kw |= {"steps": args.steps, "verify_steps": args.verify_steps}
    elif name == "cdqn":
        kw |= {"steps": args.steps, "learning": not args.no_learning,
               "with_profile": args.profile}
    else:
        kw |= {"horizon": args.horizon, "verify_samples": args.verify_samples}
    return kw


MAX_BUDGET = 10_000_000  # per budget flag: ~1 GB of recorded steps, minutes of timing


def _usage_error(args: argparse.Namespace) -> str | None:
    """A one-line message for a budget flag out of range, before anything is imported."""
    budget = {k: getattr(args, k.replace("-", "_")) for k in
              ("repeats", "steps", "cf-steps", "verify-steps", "horizon", "verify-samples")
              if hasattr(args, k.replace("-", "_"))}
    bad = [f"--{k}" for k, v in budget.items() if v < 1]
    if args.bench == "machine":
        if args.configs < 2:
            bad.append("--configs (>= 2)")
        if not args.min_time > 0:
            bad.append("--min-time (> 0)")
    if bad:
        return f"error: {', '.join(bad)} must be positive"
    huge = [f"--{k}" for k, v in budget.items() if v > MAX_BUDGET]
    if huge:  # the benchmarks record their steps and traces in memory first
        return f"error: {', '.join(huge)} must be at most {MAX_BUDGET:,}"
    return None


def _run_pass_through(args: argparse.Namespace) -> int:
    module_name, _, needs = PASS_THROUGH[args.bench]
    missing = [m for modules, extra in needs
               if (m := missing_extra(modules, extra, f"cra bench {args.bench}")) is not None]
    missing = [f"error: {m}" for m in missing]
    if missing:
        print("\n".join(missing), file=sys.stderr)
        return EXIT_USAGE
    rest = [a for a in args.rest if a != "--"]
    mod = importlib.import_module(f"cra_lang.bench.{module_name}")
    try:
        return int(mod.main(rest) or 0)
    except SystemExit as exc:  # argparse inside the benchmark: its own usage message
        return int(exc.code or 0)


def run(args: argparse.Namespace) -> int:
    if args.bench in PASS_THROUGH:
        return _run_pass_through(args)
    message = _usage_error(args)
    if message is not None:
        print(message, file=sys.stderr)
        return EXIT_USAGE
    module_name, _, needs = BENCHMARKS[args.bench]
    missing = [m for modules, extra in needs
               if (m := missing_extra(modules, extra, f"cra bench {args.bench}")) is not None]
    missing = [f"error: {m}" for m in missing]
    if missing:  # every missing extra at once, one line each
        print("\n".join(missing), file=sys.stderr)
        return EXIT_USAGE
    mod = importlib.import_module(f"cra_lang.bench.{module_name}")
    from cra_lang.bench.common import BenchError

    try:
        if args.bench == "machine" and args.profile:
            print(mod.profile_scalar(steps=args.steps, seed=args.seed))
            return 0
        with ProgressLine(f"cra bench {args.bench}") as line:
            res = mod.run_benchmark(**_kwargs(args), say=line.say,
                                    on_round=lambda d, t: line.say(f"timing round {d}/{t}"))
    except BenchError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(json.dumps(res, indent=2) if args.json else mod.format_report(res))
    return 0
