"""`cra train`: run tabular and deep learners on a spec in an environment.

Top level imports nothing heavy: `cra check` builds this parser and must start fast.  The
algorithm and preset lists in `--help` come from `cra_lang.rl.registry` and
`cra_lang.rl.presets`, the only tables of names.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cra_lang.cli.environment import add_env_flags
from cra_lang.cli.params import add_param_argument

HELP = "train agents on a spec in an environment and write learning curves"


class TrainError(Exception):
    """A bad flag or input: one line on stderr and exit `code` (2 usage, 1 input)."""

    def __init__(self, message: str, code: int = 2) -> None:
        super().__init__(message)
        self.code = code


# ------------------------------------------------------------------------ arguments
def _epilog() -> str:
    from cra_lang.rl.presets import PRESETS
    from cra_lang.rl.registry import ALGORITHMS

    width = max(len(n) for n in [*ALGORITHMS, *PRESETS]) + 2
    lines = ["algorithms:"]
    lines += [f"  {n:<{width}}{s.family:<20}{s.description}" for n, s in ALGORITHMS.items()]
    lines += ["", "presets:"]
    lines += [f"  {n:<{width}}{p.family:<20}{p.description}" for n, p in PRESETS.items()]
    return "\n".join(lines)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from cra_lang.rl.presets import PRESETS
    from cra_lang.rl.registry import DEEP, DEFAULT_PRESET_RULE, TABULAR, names

    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = _epilog()
    presets = {f: ", ".join(n for n, x in PRESETS.items() if x.family == f)
               for f in (TABULAR, DEEP)}
    p.add_argument("spec", metavar="SPEC", help="the task, a .cra file")
    p.add_argument("--env", required=True, metavar="ENV_ID", help="e.g. LetterWorld-v0")
    p.add_argument("--algo", action="append", required=True, metavar="ALGO",
                   help=f"tabular: {', '.join(names(TABULAR))}; deep (needs the deep extra): "
                        f"{', '.join(names(DEEP))}; repeat (or comma-separate) to compare")
    p.add_argument("--preset", default=None,
                   help="; ".join(f"{f}: {presets[f]} (default: {DEFAULT_PRESET_RULE[f]})"
                                  for f in (TABULAR, DEEP)))
    p.add_argument("--steps", type=int, default=None, help="env steps per run (preset's)")
    p.add_argument("--seeds", type=int, default=5, help="independent runs per algorithm")
    p.add_argument("--seed", type=int, default=0, help="first seed (>= 0)")
    p.add_argument("--eval-every", type=int, default=None, help="steps between evaluations")
    p.add_argument("--eval-episodes", type=int, default=None, help="greedy episodes per eval")
    add_env_flags(p)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                   help="override a hyperparameter of every algorithm that has it (e.g. "
                        "lr=0.1; typed and range-checked, 'none' where allowed)")
    p.add_argument("--engine", choices=["auto", "lockstep", "process"], default="auto",
                   help="auto (default): tabular algorithms (constant-reward specs) and the "
                        "discrete deep algorithms (dqn, crm-dqn, cdqn, +rs, hcra-dqn, hrm-dqn; "
                        "on PuckWorld-v0 or any labelled Box-observation env) and sac, c-sac, "
                        "crm-sac (labelled envs with Box actions) run many seeds in lockstep "
                        "in one process, the rest one process per seed; "
                        "lockstep/process force one")
    p.add_argument("--device", choices=["auto", "cpu", "cuda"], default="auto",
                   help="where the deep lockstep trainer runs its networks (auto: a CUDA GPU "
                        "when present, else the CPU)")
    p.add_argument("--numerics", choices=["invariant", "portable", "native"],
                   default="invariant",
                   help="how torch rounds on the CPU in deep runs: invariant (default: a "
                        "seed's curve is the same bits in any batch on this machine), portable "
                        "(also on any x86-64 CPU with AVX2, at a cost: docs/benchmarks.md), "
                        "native (torch's own kernel choices)")
    p.add_argument("--backend", choices=["local", "ray"], default="local")
    p.add_argument("--workers", type=int, default=None, help="local processes (default: CPUs)")
    p.add_argument("--ray-address", default=None, help="join this Ray cluster (HOST:PORT)")
    p.add_argument("--out", default=None, help="output directory (default: runs/<spec>-<env>)")
    p.add_argument("--resume", action="store_true", help="skip runs that already finished")
    p.add_argument("--tensorboard", nargs="?", const="", default=None, metavar="DIR",
                   help="write TensorBoard events of every run (greedy success and return, "
                        "steps to solve, steps/s; runs named ALGO/seed_K) to DIR (default: "
                        "OUT/tensorboard); with --resume also for the runs already finished. "
                        "Needs the tensorboard extra")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    add_param_argument(p, sweep=True)


# ------------------------------------------------------------------------ flags
# Bounds on flags that would otherwise allocate without limit or overflow a seed.  Seeds derive
# others as up to 10,000 + 100·seed + episode (rl/deep/evaluation.py), which must fit in 32 bits.
MAX_SEEDS = 100_000
SEED_LIMIT = 10_000_000


def _error(msg: str, code: int = 2) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return code


def _check_flags(args: argparse.Namespace) -> None:
    """Ranges argparse's `type=int` does not check: one line, exit 2."""
    from cra_lang.rl.presets import MAX_EVAL_EPISODES

    positive = {"--steps": args.steps, "--seeds": args.seeds, "--eval-every": args.eval_every,
                "--eval-episodes": args.eval_episodes, "--workers": args.workers}
    for flag, value in positive.items():
        if value is not None and value <= 0:
            raise TrainError(f"{flag} must be a positive integer (got {value})")
    if args.seed < 0:
        raise TrainError(f"--seed must be a non-negative integer (got {args.seed})")
    if args.seeds > MAX_SEEDS:
        raise TrainError(f"--seeds {args.seeds:,} is more than the {MAX_SEEDS:,} one experiment "
                         f"runs; split it with --seed")
    if args.seed + args.seeds > SEED_LIMIT:
        raise TrainError(f"--seed + --seeds must be at most {SEED_LIMIT:,} (got "
                         f"{args.seed + args.seeds:,}): each run derives its environment and "
                         f"evaluation seeds from its own, and those must stay below 2^32")
    if args.eval_episodes is not None and args.eval_episodes > MAX_EVAL_EPISODES:
        raise TrainError(f"--eval-episodes {args.eval_episodes:,} is more than "
                         f"{MAX_EVAL_EPISODES:,}")
    if args.out is not None and Path(args.out).exists() and not Path(args.out).is_dir():
        raise TrainError(f"--out {args.out} exists and is not a directory")
    if args.tensorboard and Path(args.tensorboard).exists() and not Path(
            args.tensorboard).is_dir():
        raise TrainError(f"--tensorboard {args.tensorboard} exists and is not a directory")
    if args.ray_address is not None and args.backend != "ray":
        raise TrainError("--ray-address needs --backend ray")


def _algos(flags: list[str]) -> list[str]:
    """The --algo names, deduplicated, each known to the registry (did-you-mean otherwise)."""
    from cra_lang.rl.registry import get_algorithm

    algos: list[str] = []
    for a in flags:
        algos.extend(x.strip().lower() for x in a.split(",") if x.strip())
    algos = list(dict.fromkeys(algos))
    for a in algos:
        try:
            get_algorithm(a)
        except KeyError as err:
            raise TrainError(str(err)) from None
    return algos


def _env_kwargs(items: list[str]) -> dict[str, Any]:
    """--env-arg values, typed; checked per point in `_at_point`."""
    from cra_lang.cli.environment import EnvFlagError, typed_env_kwargs

    try:
        return typed_env_kwargs(items)
    except EnvFlagError as err:
        raise TrainError(str(err), err.code) from None


def _checked_env_kwargs(env_id: str, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    from cra_lang.cli.environment import EnvFlagError, checked_env_kwargs

    try:
        return checked_env_kwargs(env_id, env_kwargs)
    except EnvFlagError as err:
        raise TrainError(str(err), err.code) from None


def _check_extras(algos: list[str], backend: str, tensorboard: bool = False) -> None:
    """A missing optional dependency is named with its pip line (exit 1), never a traceback."""
    from cra_lang.extras import missing_extra
    from cra_lang.rl.registry import DEEP, get_algorithm

    deep = [a for a in algos if get_algorithm(a).family == DEEP]
    checks = [("rl", "cra train")]
    if deep:
        checks.append(("deep", ", ".join(deep)))
    if backend == "ray":
        checks.append(("ray", "--backend ray"))
    if tensorboard:
        checks.append(("tensorboard", "--tensorboard"))
    for extra, needed_by in checks:
        if msg := missing_extra(None, extra, needed_by):
            raise TrainError(msg, 1)


# ------------------------------------------------------------------------ presets
@dataclass
class Plan:
    """The resolved presets and each algorithm's hyperparameters (before --set)."""

    presets: list[Any] = field(default_factory=list)  # tabular first, then deep
    hypers: dict[str, dict[str, Any]] = field(default_factory=dict)
    families: dict[str, str] = field(default_factory=dict)
    reasons: list[str] = field(default_factory=list)  # per preset: which, for whom, and why


def _preset(name: str):
    from cra_lang.rl.presets import get_preset

    try:
        return get_preset(name)
    except KeyError as err:
        raise TrainError(str(err)) from None


def _plan(args: argparse.Namespace, algos: list[str], spec: Path,
          params: dict[str, int] | None = None, out: Path | None = None) -> Plan:
    from cra_lang.rl.registry import DEEP, TABULAR, choose_preset, deep_variant, get_algorithm

    families = {a: get_algorithm(a).family for a in algos}
    plan = Plan(families=families)
    chosen = _preset(args.preset) if args.preset is not None else None
    recorded = _recorded_presets(out) if chosen is None and args.resume and out else {}
    for family in (TABULAR, DEEP):
        members = [a for a in algos if families[a] == family]
        if not members:
            continue
        if chosen is not None and chosen.family == family:
            preset, why = chosen, "--preset"
        elif chosen is not None and (family == TABULAR or len(members) == len(algos)):
            raise TrainError(f"--preset {chosen.name} is a {chosen.family} preset, but "
                             f"{', '.join(members)} are {family} algorithms")
        elif family in recorded:
            preset = recorded[family]
            why = f"the one {out / 'config.json'} records, kept by --resume"
        else:
            constant = family == DEEP and _constant_rewards(spec, params)
            continuous = family == DEEP and any(deep_variant(a).continuous for a in members)
            ppo = family == DEEP and all(deep_variant(a).learner == "ppo" for a in members)
            choice = choose_preset(family, args.env, constant, continuous, ppo)
            preset, why = _preset(choice.name), f"default: {choice.why}; --preset to choose"
        plan.presets.append(preset)
        plan.reasons.append(f"preset {preset.name} for {', '.join(members)} ({why})")
        for a in members:  # JSON-shaped (tuples as lists) so resume compares like with like
            plan.hypers[a] = json.loads(json.dumps(preset.hyper(a).to_dict()))
    return plan


def _recorded_presets(out: Path) -> dict[str, Any]:
    """{family: preset} an existing experiment in `out` ran with (a sweep: its first point),
    so that `--resume` without `--preset` continues it even where the default has changed."""
    from cra_lang.rl.presets import PRESETS

    found = [out / "config.json"] if (out / "config.json").is_file() else sorted(
        out.glob("*/config.json"))
    if not found:
        return {}
    try:
        names = str(json.loads(found[0].read_text(encoding="utf-8")).get("preset", ""))
    except (OSError, ValueError, AttributeError):
        return {}  # an unreadable config is prepare_out's to report
    presets = [PRESETS[n] for n in names.split("+") if n in PRESETS]
    return {p.family: p for p in presets}


def _constant_rewards(spec: Path, params: dict[str, int] | None = None) -> bool:
    """Whether the spec's rewards are constants (CraError, rendered by main, otherwise)."""
    from cra_lang.experiments.run import load_task

    return load_task(spec.read_text(encoding="utf-8"), str(spec), params).is_constant


def _apply_overrides(plan: Plan, overrides: list[str]) -> None:
    """--set KEY=VALUE on every algorithm that has KEY, typed and ranged by the schema."""
    from cra_lang.lang.diagnostics import did_you_mean
    from cra_lang.rl.presets import PPO_FIELDS, schema
    from cra_lang.rl.registry import DEEP, deep_variant

    def reads(algo: str, key: str) -> bool:  # PPO's fields are PPO's alone
        ppo = plan.families[algo] == DEEP and deep_variant(algo).learner == "ppo"
        return key not in PPO_FIELDS or ppo

    for item in overrides:
        key, sep, val = item.partition("=")
        # the schema, not the preset's dict: fields added later are left out of that at their
        # defaults (TabularHyper.to_dict)
        targets = [a for a in plan.hypers if key in schema(plan.families[a])]
        if sep and targets and not any(reads(a, key) for a in targets):
            raise TrainError(f"--set {item!r}: {key} is read by --algo ppo only")
        targets = [a for a in targets if reads(a, key)]
        if not sep or not targets:
            known = sorted({k for a in plan.hypers for k in schema(plan.families[a])})
            raise TrainError(f"--set {item!r}: not KEY=VALUE with a known hyperparameter"
                             f"{did_you_mean(key, known)} ({', '.join(known)})")
        for a in targets:
            try:
                value = schema(plan.families[a])[key].parse(val)
            except ValueError as err:
                raise TrainError(f"--set {err}") from None
            plan.hypers[a][key] = list(value) if isinstance(value, tuple) else value


# ------------------------------------------------------------------------ run
def _labelled(config: Any, args: argparse.Namespace, spec: Path, point: dict[str, int]) -> Any:
    """The experiment of one point on LabelledGym-v0 around ``--env`` when --labels is given."""
    from cra_lang.cli.environment import EnvFlagError, labelled_env
    from cra_lang.experiments.run import load_task

    if args.labels is None:
        return config
    task = load_task(spec.read_text(encoding="utf-8"), str(spec), point)
    try:
        env_id, env_kwargs = labelled_env(args.env, args.labels, task, str(spec),
                                          config.env_kwargs)
    except EnvFlagError as err:
        raise TrainError(str(err), err.code) from None
    return dataclasses.replace(config, env_id=env_id, env_kwargs=env_kwargs)


def _config(args: argparse.Namespace, spec: Path, algos: list[str], plan: Plan,
            env_kwargs: dict[str, Any]):
    from datetime import datetime, timezone

    from cra_lang.experiments.config import ExperimentConfig, versions

    first = plan.presets[0]  # the tabular preset when there is one
    return ExperimentConfig(
        spec_path=str(spec), spec_text=spec.read_text(encoding="utf-8"), env_id=args.env,
        algos=tuple(algos), preset="+".join(p.name for p in plan.presets), hypers=plan.hypers,
        steps=args.steps if args.steps is not None else first.steps,
        seeds=args.seeds, base_seed=args.seed,
        eval_every=args.eval_every if args.eval_every is not None else first.eval_every,
        eval_episodes=(args.eval_episodes if args.eval_episodes is not None
                       else first.eval_episodes),
        env_kwargs=env_kwargs, versions=versions(), engine=args.engine, device=args.device,
        numerics=args.numerics, created=datetime.now(timezone.utc).isoformat(timespec="seconds"))


def _execute(config: Any, out: Path, args: argparse.Namespace) -> int:
    code, _ = _execute_one(config, out, args, _tensorboard_root(args, out))
    return code


def _tensorboard_root(args: argparse.Namespace, out: Path) -> Path | None:
    """--tensorboard's log directory: DIR, OUT/tensorboard for a bare flag, None without it."""
    from cra_lang.experiments.tensorboard import DIRNAME

    if args.tensorboard is None:
        return None
    return Path(args.tensorboard) if args.tensorboard else out / DIRNAME


def _execute_one(config: Any, out: Path, args: argparse.Namespace,
                 tensorboard: Path | None = None) -> tuple[int, dict[str, Any]]:
    """Run one experiment and print its summary: (exit code, summaries by algorithm)."""
    from cra_lang.envs.labelling import LabellingError
    from cra_lang.experiments.backends import run_experiment
    from cra_lang.experiments.config import ExperimentError

    try:
        summaries = run_experiment(config, out, backend=args.backend, workers=args.workers,
                                   resume=args.resume, ray_address=args.ray_address,
                                   show_progress=not args.quiet, tensorboard=tensorboard,
                                   on_probe=lambda report: _show_probe(report, args))
    except (ExperimentError, LabellingError) as err:
        return _error(str(err), 1), {}
    except KeyboardInterrupt:
        print(f"interrupted: finished runs are saved in {out}; rerun with --resume",
              file=sys.stderr)
        return 130, {}
    _print_summaries(summaries)
    _advise_on_failures(config, summaries, args)
    print(f"results in {out}")
    if tensorboard is not None:
        print(f"TensorBoard: tensorboard --logdir {tensorboard}")
    return 0, summaries


def _probe_command(args: argparse.Namespace) -> str:
    """The `cra probe` command for this spec and environment."""
    return " ".join(["cra probe", args.spec, "--env", args.env,
                     *(["--labels", args.labels] if args.labels else []),
                     *(f"--env-arg {a}" for a in args.env_arg)])


def _show_probe(report: Any, args: argparse.Namespace) -> None:
    """The probe's line (stdout) and its warning (stderr), before any run."""
    summary, *warnings = report.brief(_probe_command(args))
    print(summary, flush=True)
    for line in warnings:
        print(line, file=sys.stderr)


def _advise_on_failures(config: Any, summaries: dict[str, Any],
                        args: argparse.Namespace) -> None:
    """One line per algorithm whose every seed ended at greedy success 0: what to check.

    Most "it learns nothing" failures of a new task are a labelling mistake, a preset tuned
    for another world, or too small a budget; nothing else at run time says which.
    """
    from cra_lang.rl.presets import PRESETS
    from cra_lang.rl.registry import TABULAR, get_algorithm

    sys.stdout.flush()  # the notes follow the summary lines they are about
    presets = {PRESETS[n].family: n for n in config.preset.split("+") if n in PRESETS}
    probe = _probe_command(args)
    for algo, s in summaries.items():
        if not s["runs"] or s["final_success"]["mean"] > 0:
            continue
        family = get_algorithm(algo).family
        preset = presets.get(family, "?")
        other = ("; try --preset reward-machines" if family == TABULAR
                 and preset != "reward-machines" else "; cra train --help lists the others")
        print(f"note: {algo}: every seed ({s['runs']}) ended at greedy success 0; check the "
              f"labelling (`{probe}` shows whether the propositions the spec needs ever hold), "
              f"the preset ({preset}{other}) and the budget (--steps {config.steps})",
              file=sys.stderr)


def _print_summaries(summaries: dict[str, Any]) -> None:
    for algo, s in summaries.items():
        st, fs = s["steps_to_solve"], s["final_success"]
        print(f"{algo:>8}: steps to solve {st['mean']:.0f} [{st['low']:.0f}, {st['high']:.0f}]"
              f" ({s['solved_runs']}/{s['runs']} solved), final success {fs['mean']:.2f}"
              f" [{fs['low']:.2f}, {fs['high']:.2f}]")


def run(args: argparse.Namespace) -> int:
    try:
        _check_flags(args)
        algos = _algos(args.algo)
        spec = Path(args.spec)
        if not spec.is_file():
            raise TrainError(f"spec file {spec} not found", 1)
        _check_extras(algos, args.backend, args.tensorboard is not None)
        out = Path(args.out or f"runs/{spec.stem}-{args.env}")
        points = _sweep_points(args, spec)
        plan = _plan(args, algos, spec, points[0], out)
        _apply_overrides(plan, args.overrides)
        config = _config(args, spec, algos, plan, _env_kwargs(args.env_arg))
        configs = [_labelled(_at_point(config, spec, point), args, spec, point)
                   for point in points]
    except TrainError as err:
        return _error(str(err), err.code)
    for line in plan.reasons:
        print(line)
    if not any(len(v) > 1 for _, v in args.params):
        return _execute(configs[0], out, args)
    return _execute_sweep(configs, points, out, args)


# ------------------------------------------------------------------------ sweeps
def _sweep_points(args: argparse.Namespace, spec: Path) -> list[dict[str, int]]:
    """Every point of `--param` (one when nothing is swept), each checked before any run: an
    unknown name is a usage error, a value out of range a located error at its `param`."""
    from cra_lang.cli.params import grid
    from cra_lang.experiments.run import load_task

    points = grid(args)
    text = spec.read_text(encoding="utf-8")
    for point in points if points != [{}] else []:
        load_task(text, str(spec), point)
    return points


ENV_PARAM = re.compile(r"\{([A-Za-z_][A-Za-z0-9_]*)\}")
"""An --env-arg value `{N}`: the value of the spec's parameter N at each point of a sweep."""


def _at_point(config: Any, spec: Path, point: dict[str, int]) -> Any:
    """The experiment of one point: its parameter values, and `{N}` env args filled in."""
    from cra_lang.experiments.run import load_task

    env_kwargs = dict(config.env_kwargs)
    if any(isinstance(v, str) and ENV_PARAM.fullmatch(v) for v in env_kwargs.values()):
        values = dict(load_task(config.spec_text, str(spec), point).params)
        for key, v in env_kwargs.items():
            m = ENV_PARAM.fullmatch(v) if isinstance(v, str) else None
            if m is None:
                continue
            if m[1] not in values:
                raise TrainError(f"--env-arg {key}={v}: the spec declares no parameter "
                                 f"'{m[1]}' (its parameters: {', '.join(values) or 'none'})")
            env_kwargs[key] = values[m[1]]
    env_kwargs = _checked_env_kwargs(config.env_id, env_kwargs)
    return dataclasses.replace(config, params=point, env_kwargs=env_kwargs)


def _execute_sweep(configs: list[Any], points: list[dict[str, int]], out: Path,
                   args: argparse.Namespace) -> int:
    """One study: an experiment per point in OUT/NAME=V/, then one table across them."""
    from cra_lang.cli.params import folder_name
    from cra_lang.experiments.summary import write_sweep_summary

    rows: list[tuple[dict[str, int], str, dict[str, Any]]] = []
    tb_root = _tensorboard_root(args, out)  # one log directory, a folder per point
    for point, config in zip(points, configs, strict=True):
        sub = out / folder_name(point)
        print(f"== {folder_name(point)} -> {sub}")
        tb = None if tb_root is None else tb_root / folder_name(point)
        code, summaries = _execute_one(config, sub, args, tb)
        if code:
            return code
        rows.extend((point, algo, s) for algo, s in summaries.items())
    table = write_sweep_summary(out, rows)
    print(table, end="")
    print(f"sweep summary in {out / 'sweep.csv'} and {out / 'sweep.json'}")
    return 0
