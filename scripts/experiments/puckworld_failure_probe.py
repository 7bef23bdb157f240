"""How do CDQN's greedy PuckWorld episodes end?  A failure-cause probe (issue 13).

Trains CDQN on `specs/puckworld/t1t2t3_dense.cra` in the deep lockstep trainer with the search's
best point (A.4 + target_update_interval 250, learning_rate 1e-3, obs_normalize box — the
`dense_tui250_lr1e-3_norm` point of docs/deep.md, same seeds, so its curve is that point's) and,
at every evaluation, plays `--episodes` further greedy episodes per seed and records how each
ended:

* ``done``: the task completed;
* ``<state>:<propositions>``: the machine rejected in `<state>` (u0 = T1 due, u1 = T2 due,
  u2 = T3 due) on a step where those propositions held — ``E`` the enemy, ``T2``/``T3`` a
  target touched before it was due;
* ``<state>:timeout``: 1,000 steps passed in `<state>` without an ending.

The scripted controller (`cra_lang.envs.puckworld_controller`) is classified the same way on the
same episode seeds, as the ceiling's own failure profile.

    PYTHONPATH=. python scripts/experiments/puckworld_failure_probe.py --seeds 0 1 2 \
        --steps 100000 --out docs/results/puckworld/failure_probe/cdqn.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from cra_lang.envs.puckworld_controller import controller_actions  # noqa: E402
from cra_lang.envs.vector_puck import VectorPuckWorld  # noqa: E402
from cra_lang.rl.deep.lockstep import EVAL_SEED_BASE, build, run  # noqa: E402
from cra_lang.rl.presets import deep_hyper  # noqa: E402

SPEC = ROOT / "specs" / "puckworld" / "t1t2t3_dense.cra"
PROPS = ("T1", "T2", "T3", "E")  # VectorPuckWorld's label bits, in order

Policy = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def config(spec: Path, algo: str, steps: int, eval_every: int,
           overrides: dict[str, Any]) -> Any:
    """The search point's settings as `cra train` builds them."""
    hyper = deep_hyper("a4-dense", **overrides)
    return SimpleNamespace(spec_text=spec.read_text(), spec_path=str(spec), env_id="PuckWorld-v0",
                           env_kwargs={}, hypers={algo: hyper.to_dict()}, steps=steps,
                           eval_every=eval_every, eval_episodes=10, device="cpu")


def outcomes(machine: Any, env: Any, label_of: Callable, policy: Policy, seeds: list[int],
             features: bool) -> tuple[list[str], np.ndarray]:
    """The ending of one greedy episode per seed (see the module doc) and its length."""
    n = len(seeds)
    obs = env.reset(seeds=seeds)
    u0, c0 = machine.initial()
    u = np.full(n, u0, dtype=np.int64)
    c = np.tile(np.asarray(c0, dtype=np.int64), (n, 1))
    live, length = np.ones(n, dtype=bool), np.zeros(n, dtype=np.int64)
    ends: list[str] = [""] * n
    while live.any():
        obs, masks, _, trunc = env.step(policy(obs, u, c))
        feats = env.features() if features else None
        nu, nc, _, term = machine.step_batch(u, c, label_of(masks), feats)
        length += live
        for i in np.flatnonzero(live & (term | trunc)):
            state = machine.states[u[i]]
            if machine.accepting[nu[i]]:
                ends[i] = "done"
            elif machine.rejecting[nu[i]]:
                held = [p for b, p in enumerate(PROPS) if masks[i] >> b & 1]
                ends[i] = f"{state}:{'+'.join(held)}"
            else:
                ends[i] = f"{state}:timeout"
        u, c = np.where(live, nu, u), np.where(live[:, None], nc, c)
        live &= ~(term | trunc)
    return ends, length


def tally(ends: list[str]) -> dict[str, int]:
    return dict(sorted(Counter(ends).items(), key=lambda kv: (-kv[1], kv[0])))


def controller_profile(machine: Any, label_of: Callable, seeds: list[int]) -> dict[str, Any]:
    env = VectorPuckWorld(len(seeds))
    ends, length = outcomes(machine, env, label_of,
                            lambda obs, u, c: controller_actions(obs, np.minimum(u, 2)),
                            seeds, not machine.is_constant)
    return {"ends": tally(ends), "mean_length": round(float(length.mean()), 1)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algo", default="cdqn")
    p.add_argument("--spec", type=Path, default=SPEC, help="a t1t2t3 spec (default: dense)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--steps", type=int, default=100_000)
    p.add_argument("--eval-every", type=int, default=5_000)
    p.add_argument("--episodes", type=int, default=30, help="probe episodes per seed (< 100)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=INT|FLOAT|WORD",
                   help="a further numeric or word field override (e.g. gamma=0.95)")
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args(argv)
    overrides: dict[str, Any] = {"target_update_interval": 250, "learning_rate": 1e-3,
                                 "obs_normalize": "box"}
    for kv in a.set:
        key, _, value = kv.partition("=")
        try:
            overrides[key] = int(value)
        except ValueError:
            try:
                overrides[key] = float(value)
            except ValueError:
                overrides[key] = value
    torch.set_num_threads(1)
    agent = build(config(a.spec, a.algo, a.steps, a.eval_every, overrides), a.algo, a.seeds,
                  torch.device("cpu"))
    m, k, e = agent.machine, len(agent.seeds), a.episodes
    ep_seeds = [EVAL_SEED_BASE + 100 * s + j for s in agent.seeds for j in range(e)]
    probes: list[dict[str, Any]] = []

    def on_eval(t: int) -> None:
        ends, length = outcomes(m, agent.env_factory(k * e), agent.gen.label_of,
                                agent.greedy_policy(e), ep_seeds, bool(agent.features))
        per_seed = [tally(ends[i * e:(i + 1) * e]) for i in range(k)]
        rec = {"t": t, "ends": tally(ends), "per_seed": per_seed,
               "mean_length": round(float(length.mean()), 1)}
        probes.append(rec)
        print(json.dumps(rec), flush=True)

    t0 = time.process_time()
    evals, wall, _ = run(agent, a.eval_every, 10, on_eval)
    out = {"spec": str(a.spec.resolve().relative_to(ROOT)), "algo": a.algo, "seeds": a.seeds,
           "steps": a.steps, "overrides": overrides,
           "episodes_per_seed": e, "episode_seeds": "10,000 + 100*seed + e, e < episodes",
           "cpu_s": round(time.process_time() - t0, 1), "wall_s": round(wall, 1),
           "success": [[t, ev["success"].tolist()] for t, ev in evals],
           "controller": controller_profile(m, agent.gen.label_of, ep_seeds),
           "probes": probes}
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
