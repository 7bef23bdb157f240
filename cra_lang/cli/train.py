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
                   help="tabular: ql, cql, crm, hcra, hrm, ql+rs, cql+rs, crm+rs, hcra+rs, "
                        "hrm+rs; deep (needs the deep extra): dqn, crm-dqn, cdqn, cdqn+rs, "
                        "crm-dqn+rs, hcra-dqn, hrm-dqn; repeat (or comma-separate) to compare")
    p.add_argument("--preset", default=None,
                   help="tabular: thesis-letterworld, thesis-officeworld, reward-machines "
                        "(default: thesis-officeworld for OfficeWorld envs, else "
                        "thesis-letterworld); deep: a3-sparse, a4-dense (default: a4-dense "
                        "when the spec's rewards use features, else a3-sparse), smoke")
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


_DEEP_PRESETS = ("a3-sparse", "a4-dense", "smoke")


def run(args: argparse.Namespace) -> int:
    from datetime import datetime, timezone

    from cra_lang.experiments.run import ExperimentConfig, ExperimentError, run_experiment, versions
    from cra_lang.rl.presets import get_preset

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
    from cra_lang.rl.registry import DEEP_ALGORITHMS

    deep = [a for a in algos if a in DEEP_ALGORITHMS]
    tabular = [a for a in algos if a not in DEEP_ALGORITHMS]
    hypers: dict[str, dict] = {}
    preset = None
    try:
        if tabular:
            if args.preset in _DEEP_PRESETS:
                return _error(f"--preset {args.preset} is a deep preset, but "
                              f"{', '.join(tabular)} are tabular algorithms")
            preset = get_preset(args.preset or ("thesis-officeworld" if "Office" in args.env
                                                else "thesis-letterworld"))
            for a in tabular:
                try:
                    hypers[a] = preset.hyper(a).to_dict()
                except KeyError:
                    from cra_lang.rl.registry import get_algorithm

                    get_algorithm(a)  # unknown/reserved names get their own message
                    raise
    except KeyError as err:
        return _error(str(err).strip("'\""))
    deep_preset = None
    if deep:
        from dataclasses import asdict

        from cra_lang.rl.presets import deep_hyper

        name = args.preset if args.preset in _DEEP_PRESETS else None
        if name is None and args.preset is not None and not tabular:
            return _error(f"unknown deep preset {args.preset!r}; known: "
                          f"{', '.join(_DEEP_PRESETS)}")
        if name is None:  # Appendix A.4 for reward terms over features, else A.3
            from cra_lang.experiments.run import load_task
            from cra_lang.lang.diagnostics import CraError

            try:
                constant = load_task(spec.read_text(encoding="utf-8"), str(spec)).is_constant
            except CraError as err:
                print(err.render(), file=sys.stderr)
                return 1
            name = "a3-sparse" if constant else "a4-dense"
        deep_preset = deep_hyper(name)
        for a in deep:
            hypers[a] = asdict(deep_preset)
    for item in args.overrides:
        key, sep, val = item.partition("=")
        targets = [h for h in hypers.values() if key in h]
        if not sep or not targets:
            known = sorted({k for h in hypers.values() for k in h})
            return _error(f"--set {item!r}: not KEY=VALUE with a known hyperparameter "
                          f"({', '.join(known)})")
        for h in targets:
            h[key] = None if val == "none" else _value(val)
    steps = args.steps or (preset.steps if preset else 100_000)
    eval_every = args.eval_every or (preset.eval_every if preset else deep_preset.eval_every)
    eval_episodes = args.eval_episodes or (preset.eval_episodes if preset
                                           else deep_preset.eval_episodes)
    config = ExperimentConfig(
        spec_path=str(spec), spec_text=spec.read_text(encoding="utf-8"), env_id=args.env,
        algos=tuple(algos),
        preset="+".join(p.name for p in (preset, deep_preset) if p is not None),
        hypers=hypers, steps=steps, seeds=args.seeds, base_seed=args.seed,
        eval_every=eval_every, eval_episodes=eval_episodes, env_kwargs=env_kwargs,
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
