"""The tabular-learning benchmark: env steps/s of CQL, cra-lang vs pycrm 1.1.1.

pycrm's `CounterfactualQLearningAgent` trains on its LetterWorld example around the one
machine port (cra_lang.bench.pycrm_letterworld: 12 counterfactual experiences per step, one
Python-level Q update each).  Ours is the registry's CQL (one batched numpy update over the
seen configurations per step) on `LetterWorld-v0` with specs/letterworld/anbcn.cra, plus CRM
on LetterWorld and QL/CQL on OfficeWorld for scale.  Before timing, the machine pair and the
LetterWorld cross product are verified as in the machine and env benchmarks, so pycrm learns
the same task our agents do.  Training steps only (no evaluation), ε-greedy; each case is a
fresh agent per round, seeded by the round, in interleaved rounds.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from cra_lang.bench.common import BenchError, Say, environment, quiet, spec_path
from cra_lang.bench.env import load_letterworld, verify_letterworld
from cra_lang.bench.machine import verify
from cra_lang.bench.timing import Progress, interleaved_runs

PYCRM_CASE = "pycrm CQL, its LetterWorld"
# name -> (spec, env id, algorithm) of our cases
OURS = {
    "cra-lang CQL, LetterWorld anbcn": ("specs/letterworld/anbcn.cra", "LetterWorld-v0", "cql"),
    "cra-lang CRM, LetterWorld anbcn": ("specs/letterworld/anbcn.cra", "LetterWorld-v0", "crm"),
    "cra-lang QL, OfficeWorld t3": ("specs/officeworld/rm_t3_coffee_mail.cra",
                                    "OfficeWorld-v0", "ql"),
    "cra-lang CQL, OfficeWorld t3": ("specs/officeworld/rm_t3_coffee_mail.cra",
                                     "OfficeWorld-v0", "cql"),
    "cra-lang QL, OfficeWorldMail counting": ("specs/officeworld/mail_coffee.cra",
                                              "OfficeWorldMail-v0", "ql"),
    "cra-lang CQL, OfficeWorldMail counting": ("specs/officeworld/mail_coffee.cra",
                                               "OfficeWorldMail-v0", "cql"),
}


class Counting:
    """Counts env steps and counterfactual experiences of pycrm's cross product."""

    def __init__(self, cp: Any) -> None:
        self.cp, self.steps, self.updates = cp, 0, 0
        step, cf = cp.step, cp.generate_counterfactual_experience

        def counted_step(action: Any) -> Any:
            self.steps += 1
            return step(action)

        def counted_cf(*a: Any) -> Any:
            out = cf(*a)
            self.updates += len(out[0])
            return out

        cp.step, cp.generate_counterfactual_experience = counted_step, counted_cf


@contextmanager
def no_progress_bars() -> Iterator[None]:
    """pycrm's agent wraps every `learn` in a tqdm bar: build it disabled.

    TQDM_DISABLE only works when set before tqdm is first imported (SB3 may have imported it
    already), so the bar the agent's module builds is given `disable=True` instead.
    """
    import pycrm.agents.tabular.cql as agent_module

    original = agent_module.tqdm
    agent_module.tqdm = functools.partial(original, disable=True)
    try:
        yield
    finally:
        agent_module.tqdm = original


def pycrm_run(lw: ModuleType, steps: int, seed: int, stats: dict) -> float:
    """Seconds per env step of pycrm's CQL agent training for at least `steps` steps."""
    from pycrm.agents.tabular.cql import CounterfactualQLearningAgent

    np.random.seed(seed)
    cp = lw.make_cross_product()
    counter = Counting(cp)
    agent = CounterfactualQLearningAgent(cp, epsilon=0.1, learning_rate=0.01)
    with no_progress_bars():
        t0 = time.perf_counter()
        while counter.steps < steps:
            agent.learn(total_episodes=1)
        secs = time.perf_counter() - t0
    stats[PYCRM_CASE] = counter.updates / counter.steps
    return secs / counter.steps


def ours_run(case: str, steps: int, seed: int, stats: dict) -> float:
    """Seconds per env step of one of our agents training for `steps` steps."""
    from cra_lang.experiments.run import load_task, make_env
    from cra_lang.rl.presets import get_preset
    from cra_lang.rl.registry import get_algorithm

    spec, env_id, algo = OURS[case]
    path = spec_path(spec)
    task = load_task(path.read_text(encoding="utf-8"), str(Path(spec)))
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
    stats[case] = agent.updates / steps
    return secs / steps


def run_benchmark(repeats: int = 3, steps: int = 20_000, verify_steps: int = 5_000,
                  seed: int = 0, say: Say = quiet,
                  on_round: Progress | None = None) -> dict[str, object]:
    """Verify pycrm's side learns our task, then time every case; a JSON-ready dict."""
    if repeats < 1 or steps < 1 or verify_steps < 1:
        raise BenchError("--repeats, --steps and --verify-steps must be >= 1")
    say("cql: verifying both sides agree")
    lw, pair = load_letterworld()
    checked = verify(pair, traces=200, seed=seed + 1, counter_values=64)
    checked |= verify_letterworld(lw, pair, verify_steps, seed)
    stats: dict[str, float] = {}
    runs: dict[str, Callable[[int], float]] = {
        PYCRM_CASE: lambda r: pycrm_run(lw, steps, r, stats)}
    for case in OURS:
        runs[case] = lambda r, case=case: ours_run(case, steps, r, stats)
    say("cql: timing")
    t = interleaved_runs(runs, repeats, on_round)
    base = t[PYCRM_CASE].median
    table = {name: {"steps_per_s": tm.rate, "updates_per_step": stats[name],
                    "vs_pycrm": base / tm.median} for name, tm in t.items()}
    return {"benchmark": "cql", "repeats": repeats, "steps": steps, "verified": checked,
            "cases": table, "samples_s_per_step": {k: list(v.samples) for k, v in t.items()},
            "environment": environment()}


def format_report(res: dict[str, Any]) -> str:
    """One line per case: steps/s, counterfactual updates per step, speed-up over pycrm."""
    lines = [f"cql benchmark: {res['steps']} training steps per case vs pyrewardmachines "
             f"{res['environment']['pyrewardmachines']} (median of {res['repeats']} "
             f"interleaved rounds)",
             f"verified: {res['verified']['trace_steps']} trace steps, "
             f"{res['verified']['configuration_label_pairs']} (configuration, label) pairs, "
             f"{res['verified']['letterworld_steps']} LetterWorld steps agree"]
    for name, row in res["cases"].items():
        lines.append(f"{name:<40} {row['steps_per_s']:>10,.0f} steps/s  "
                     f"{row['updates_per_step']:>6.1f} updates/step  {row['vs_pycrm']:>6.1f}x")
    return "\n".join(lines)
