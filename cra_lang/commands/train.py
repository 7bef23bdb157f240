"""`cra train`: run tabular (and later deep) learners on a spec in an environment.

Top level imports nothing heavy: `cra check` builds this parser and must start fast.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = "train agents on a spec in an environment and write learning curves"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC", help="the task, a .cra file")
    p.add_argument("--env", required=True, metavar="ENV_ID", help="e.g. LetterWorld-v0")
    p.add_argument("--algo", action="append", required=True, metavar="ALGO",
                   help="ql, cql, crm, hcra, hrm, ql+rs, cql+rs, crm+rs, hcra+rs, hrm+rs; "
                        "repeat (or comma-separate) to compare several")
    p.add_argument("--preset", default=None,
                   help="hyperparameters: thesis-letterworld, thesis-officeworld, "
                        "reward-machines (default: thesis-officeworld for OfficeWorld envs, "
                        "else thesis-letterworld)")
    p.add_argument("--steps", type=int, default=None, help="env steps per run (preset's)")
    p.add_argument("--seeds", type=int, default=5, help="independent runs per algorithm")
    p.add_argument("--seed", type=int, default=0, help="first seed")
    p.add_argument("--eval-every", type=int, default=None, help="steps between evaluations")
    p.add_argument("--eval-episodes", type=int, default=None, help="greedy episodes per eval")
    p.add_argument("--env-arg", action="append", default=[], metavar="KEY=VALUE",
                   help="environment constructor argument (int, float, or string)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                   help="override a hyperparameter of every algorithm (e.g. lr=0.1)")
    p.add_argument("--backend", choices=["local", "ray"], default="local")
    p.add_argument("--workers", type=int, default=None, help="local processes (default: CPUs)")
    p.add_argument("--ray-address", default=None, help="join this Ray cluster")
    p.add_argument("--out", default=None, help="output directory (default: runs/<spec>-<env>)")
    p.add_argument("--resume", action="store_true", help="skip runs that already finished")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def _value(text: str):
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def _error(msg: str, code: int = 2) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return code


def run(args: argparse.Namespace) -> int:
    from datetime import datetime, timezone

    from cra_lang.presets import get_preset
    from cra_lang.runner import ExperimentConfig, ExperimentError, run_experiment, versions

    algos: list[str] = []
    for a in args.algo:
        algos.extend(x.strip().lower() for x in a.split(",") if x.strip())
    algos = list(dict.fromkeys(algos))
    spec = Path(args.spec)
    if not spec.is_file():
        return _error(f"spec file {spec} not found", 1)
    env_kwargs = {}
    for item in args.env_arg:
        key, sep, val = item.partition("=")
        if not sep or not key:
            return _error(f"--env-arg {item!r} is not KEY=VALUE")
        env_kwargs[key] = _value(val)
    preset_name = args.preset or ("thesis-officeworld" if "Office" in args.env
                                  else "thesis-letterworld")
    try:
        preset = get_preset(preset_name)
        hypers = {}
        for a in algos:
            try:
                hypers[a] = preset.hyper(a).to_dict()
            except KeyError:
                from cra_lang.agents import get_algorithm

                get_algorithm(a)  # unknown/reserved names get their own message
                raise
    except KeyError as err:
        return _error(str(err).strip("'\""))
    for item in args.overrides:
        key, sep, val = item.partition("=")
        if not sep or key not in next(iter(hypers.values()), {}):
            known = ", ".join(next(iter(hypers.values()), {}))
            return _error(f"--set {item!r}: not KEY=VALUE with a known hyperparameter "
                          f"({known})")
        for h in hypers.values():
            h[key] = None if val == "none" else _value(val)
    config = ExperimentConfig(
        spec_path=str(spec), spec_text=spec.read_text(encoding="utf-8"), env_id=args.env,
        algos=tuple(algos), preset=preset.name, hypers=hypers,
        steps=args.steps or preset.steps, seeds=args.seeds, base_seed=args.seed,
        eval_every=args.eval_every or preset.eval_every,
        eval_episodes=args.eval_episodes or preset.eval_episodes, env_kwargs=env_kwargs,
        versions=versions(), created=datetime.now(timezone.utc).isoformat(timespec="seconds"))
    out = Path(args.out or f"runs/{spec.stem}-{args.env}")
    try:
        summaries = run_experiment(config, out, backend=args.backend, workers=args.workers,
                                   resume=args.resume, ray_address=args.ray_address,
                                   show_progress=not args.quiet)
    except ExperimentError as err:
        return _error(str(err), 1)
    except KeyboardInterrupt:
        print(f"interrupted: finished runs are saved in {out}; rerun with --resume",
              file=sys.stderr)
        return 130
    for algo, s in summaries.items():
        st = s["steps_to_solve"]
        fs = s["final_success"]
        print(f"{algo:>8}: steps to solve {st['mean']:.0f} [{st['low']:.0f}, {st['high']:.0f}]"
              f" ({s['solved_runs']}/{s['runs']} solved), final success {fs['mean']:.2f}"
              f" [{fs['low']:.2f}, {fs['high']:.2f}]")
    print(f"results in {out}")
    return 0
