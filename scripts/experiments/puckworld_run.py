"""Run deep algorithms on extended PuckWorld (sparse and/or dense) and save one curve per run.

Not a test: budgets are whatever the machine allows.  Example (what docs/deep.md reports):

    .venv/bin/python scripts/experiments/puckworld_run.py --spec sparse \
        --algos dqn crm-dqn cdqn cdqn+rs hcra-dqn hrm-dqn --seeds 0 1 2 --steps 30000

Each run writes docs/results/puckworld/<spec>/<algo>/seed<k>/{curve.csv,curve.json,progress.csv}.
Runs that already have a curve.json are skipped, so an interrupted sweep can be resumed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SPECS = {"sparse": ("specs/puckworld/t1t2t3_sparse.cra", "a3-sparse"),
         "dense": ("specs/puckworld/t1t2t3_dense.cra", "a4-dense")}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", choices=sorted(SPECS), required=True)
    ap.add_argument("--algos", nargs="+", required=True)
    ap.add_argument("--seeds", nargs="+", type=int, default=[0])
    ap.add_argument("--steps", type=int, required=True)
    ap.add_argument("--eval-every", type=int, default=5000)
    ap.add_argument("--eval-episodes", type=int, default=5)
    ap.add_argument("--out", default=str(ROOT / "docs/results/puckworld"))
    ap.add_argument("--set", nargs="*", default=[], metavar="FIELD=INT",
                    help="integer preset overrides, e.g. target_update_interval=1000")
    args = ap.parse_args(argv)
    overrides = {}
    for item in args.set:
        key, _, value = item.partition("=")
        try:
            overrides[key] = int(value)
        except ValueError:
            ap.error(f"--set {item!r}: expected FIELD=INT")

    from cra_lang.rl.deep.train import train_deep
    from cra_lang.rl.presets import deep_hyper

    spec, preset_name = SPECS[args.spec]
    try:
        preset = deep_hyper(preset_name, eval_every=args.eval_every,
                            eval_episodes=args.eval_episodes, **overrides)
    except TypeError as e:
        ap.error(f"--set: {e}")
    for seed in args.seeds:
        for algo in args.algos:
            out = Path(args.out) / args.spec / algo / f"seed{seed}"
            if (out / "curve.json").exists():
                continue
            curve = train_deep(algo, ROOT / spec, "PuckWorld-v0", args.steps, seed, out, preset)
            print(f"{args.spec} {algo} seed {seed}: final return {curve.returns[-1]:.2f} "
                  f"success {curve.success[-1]:.2f} ({curve.env_steps_per_s:.0f} steps/s)",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
