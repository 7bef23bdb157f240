"""Benchmark (not a test): env steps/s of tabular CQL, cra-lang vs pycrm 1.1.1.

    .venv/bin/python scripts/bench_cql.py [--steps 20000] [--repeats 3]

pycrm's `CounterfactualQLearningAgent` trains on its own LetterWorld cross product (re-created in
scripts/bench_env.py from the pycrm repository: 12 counterfactual experiences per step, one
Python-level Q update each).  Ours is `cra_lang.rl.registry` CQL (one batched numpy update over the
seen configurations per step) on LetterWorld-v0 with specs/letterworld/anbcn.cra, and QL/CQL on
OfficeWorld.  Both sides run in this process, alternating; medians of the repeats are reported
with the number of counterfactual updates per env step.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("TQDM_DISABLE", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

from bench_env import (  # noqa: E402
    PycrmLetterCRM,
    PycrmLetterCrossProduct,
    PycrmLetterLabels,
    PycrmLetterWorld,
)
from pycrm.agents.tabular.cql import CounterfactualQLearningAgent  # noqa: E402

from cra_lang.experiments.run import load_task, make_env  # noqa: E402
from cra_lang.rl.presets import get_preset  # noqa: E402
from cra_lang.rl.registry import get_algorithm  # noqa: E402


class Counting:
    """Counts env steps and counterfactual experiences of pycrm's cross product."""

    def __init__(self, cp):
        self.cp, self.steps, self.updates = cp, 0, 0
        step, cf = cp.step, cp.generate_counterfactual_experience

        def counted_step(action):
            self.steps += 1
            return step(action)

        def counted_cf(*a):
            out = cf(*a)
            self.updates += len(out[0])
            return out

        cp.step, cp.generate_counterfactual_experience = counted_step, counted_cf
        # the example's observation is ground (3) + u + c: its ground part is obs[:-2]
        # (pycrm's default strips a one-hot state encoding this example does not use)
        cp.to_ground_obs = lambda obs: obs[:-2]


def pycrm_rate(steps: int, seed: int) -> tuple[float, float]:
    np.random.seed(seed)
    cp = PycrmLetterCrossProduct(PycrmLetterWorld(), PycrmLetterCRM(), PycrmLetterLabels(),
                                 max_steps=100)
    counter = Counting(cp)
    agent = CounterfactualQLearningAgent(cp, epsilon=0.1, learning_rate=0.01)
    t0 = time.perf_counter()
    while counter.steps < steps:
        agent.learn(total_episodes=1)
    secs = time.perf_counter() - t0
    return counter.steps / secs, counter.updates / counter.steps


def ours_rate(spec: str, env_id: str, algo: str, steps: int, seed: int) -> tuple[float, float]:
    task = load_task(Path(spec).read_text(), spec)
    env = make_env(env_id, {})
    hyper = get_preset("thesis-letterworld").hyper(algo)
    agent = get_algorithm(algo).factory(task, env, hyper, np.random.default_rng(seed), steps)
    obs, _ = env.reset(seed=seed)
    agent.begin(obs)
    t0 = time.perf_counter()
    for _ in range(steps):
        a = agent.act(obs)
        nxt, _, term, trunc, info = env.step(a)
        done = agent.learn(obs, a, nxt, info["labels"], info.get("features"), term, trunc)
        if done or term or trunc:
            obs, _ = env.reset()
            agent.begin(obs)
        else:
            obs = nxt
    secs = time.perf_counter() - t0
    return steps / secs, agent.updates / steps


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cases = {
        "pycrm CQL, its LetterWorld": lambda s: pycrm_rate(args.steps, s),
        "cra-lang CQL, LetterWorld anbcn": lambda s: ours_rate(
            "specs/letterworld/anbcn.cra", "LetterWorld-v0", "cql", args.steps, s),
        "cra-lang CRM, LetterWorld anbcn": lambda s: ours_rate(
            "specs/letterworld/anbcn.cra", "LetterWorld-v0", "crm", args.steps, s),
        "cra-lang QL, OfficeWorld t3": lambda s: ours_rate(
            "specs/officeworld/rm_t3_coffee_mail.cra", "OfficeWorld-v0", "ql", args.steps, s),
        "cra-lang CQL, OfficeWorld t3": lambda s: ours_rate(
            "specs/officeworld/rm_t3_coffee_mail.cra", "OfficeWorld-v0", "cql", args.steps, s),
        "cra-lang QL, OfficeWorldMail counting": lambda s: ours_rate(
            "specs/officeworld/mail_coffee.cra", "OfficeWorldMail-v0", "ql", args.steps, s),
        "cra-lang CQL, OfficeWorldMail counting": lambda s: ours_rate(
            "specs/officeworld/mail_coffee.cra", "OfficeWorldMail-v0", "cql", args.steps, s),
    }
    results: dict[str, list[tuple[float, float]]] = {k: [] for k in cases}
    for r in range(args.repeats):  # interleaved, so load changes hit every case alike
        for name, fn in cases.items():
            results[name].append(fn(r))
    table = {name: {"steps_per_s": statistics.median(x[0] for x in v),
                    "updates_per_step": statistics.median(x[1] for x in v)}
             for name, v in results.items()}
    base = table["pycrm CQL, its LetterWorld"]["steps_per_s"]
    for name, row in table.items():
        row["vs_pycrm"] = row["steps_per_s"] / base
        print(f"{name:<40} {row['steps_per_s']:>10.0f} steps/s  "
              f"{row['updates_per_step']:>6.1f} updates/step  {row['vs_pycrm']:>6.1f}x")
    print(json.dumps(table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
