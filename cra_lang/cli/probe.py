"""`cra probe SPEC --env ID [--labels M:F]`: a labelling probe under a random policy.

How often each proposition held, which propositions the task needs (no accepting state is
reachable without them) never held, and the machine states reached: where a new task's
"it learns nothing" usually turns out to be a labelling mistake.  The environment is built
exactly as `cra train` builds it from the same flags (`cli/environment.py`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cra_lang.cli.environment import add_env_flags
from cra_lang.cli.params import add_param_argument

HELP = "run a random policy and report how often each proposition held (labelling check)"
DEFAULT_STEPS = 10_000
MAX_STEPS = 10_000_000


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC", help="the task, a .cra file")
    p.add_argument("--env", required=True, metavar="ENV_ID", help="e.g. FrozenLake-v1")
    add_env_flags(p)
    p.add_argument("--steps", type=int, default=DEFAULT_STEPS,
                   help=f"random steps (default {DEFAULT_STEPS:,})")
    p.add_argument("--seed", type=int, default=0, help="seed of the actions and resets")
    p.add_argument("--json", action="store_true", help="the report as JSON")
    add_param_argument(p)


def _error(msg: str, code: int) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return code


def run(args: argparse.Namespace) -> int:
    from cra_lang.cli.environment import (
        EnvFlagError,
        checked_env_kwargs,
        labelled_env,
        typed_env_kwargs,
    )
    from cra_lang.cli.params import overrides
    from cra_lang.envs.labelling import LabellingError
    from cra_lang.experiments.config import ExperimentError
    from cra_lang.experiments.run import load_task, make_env
    from cra_lang.rl.probe import probe

    if not 0 < args.steps <= MAX_STEPS:
        return _error(f"--steps must be in 1..{MAX_STEPS:,} (got {args.steps})", 2)
    if args.seed < 0:
        return _error(f"--seed must be a non-negative integer (got {args.seed})", 2)
    spec = Path(args.spec)
    if not spec.is_file():
        return _error(f"spec file {spec} not found", 1)
    task = load_task(spec.read_text(encoding="utf-8"), str(spec), overrides(args))
    try:
        env_id, env_kwargs = args.env, checked_env_kwargs(args.env,
                                                          typed_env_kwargs(args.env_arg))
        if args.labels is not None:
            env_id, env_kwargs = labelled_env(args.env, args.labels, task, str(spec),
                                              env_kwargs)
    except EnvFlagError as err:
        return _error(str(err), err.code)
    try:
        env = make_env(env_id, env_kwargs)
        if not hasattr(env, "propositions"):
            return _error(f"{args.env} reports no labels; pass --labels MODULE:FUNCTION "
                          f"(docs/own_environment.md)", 1)
        report = probe(env, task, args.steps, args.seed, name=args.env)
    except (ExperimentError, LabellingError, ValueError) as err:
        return _error(str(err), 1)
    if args.json:
        print(json.dumps(report.to_dict(), indent=1))
    else:
        print(report.table())
    return 0
