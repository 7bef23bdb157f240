"""Why do c-SAC and CRM-SAC fail on HalfCheetah laps where SAC learns?  A critic probe.

Trains SAC-family learners on `specs/halfcheetah/laps.cra` in the deep lockstep trainer (the
`cra train ... --engine lockstep` run of docs/results/halfcheetah/laps_100k, same settings)
and, at every evaluation, asks each seed's networks about every live machine configuration
(u, c) from the evaluation start state s0:

* ``q``: the critics' value min(Q1, Q2)(s0, u, c, π(s0, u, c)) of the greedy action;
* ``g``: the discounted return γ^t r_t the greedy policy actually earns from (s0, u, c), the
  machine advancing as in an episode (1000 steps or the end) — ``q - g`` is the critic's
  overestimation there;
* ``vx``: the mean x velocity of the greedy policy over the first 300 steps with the machine
  frozen at (u, c), i.e. which way that configuration's policy runs (out wants +, back −).

SAC only ever trains on its real configurations, the counterfactual learners on all four; a
critic that is far above what its policy earns in the configurations the agent never visits is
the extrapolation error of off-policy actor-critic on data its policy did not collect.

    PYTHONPATH=. python scripts/experiments/halfcheetah_q_probe.py --algo c-sac --seeds 0 1 2 \
        --steps 40000 --out docs/results/halfcheetah/q_probe/c-sac.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from cra_lang import load_machine  # noqa: E402
from cra_lang.machine.counterfactual import ReachableConfigurations  # noqa: E402
from cra_lang.rl.deep.lockstep import EVAL_SEED_BASE, build, run  # noqa: E402
from cra_lang.rl.presets import deep_hyper  # noqa: E402

SPEC = ROOT / "specs" / "halfcheetah" / "laps.cra"
FROZEN = 300  # steps of the frozen-configuration rollout (gait direction)


def config(algo: str, steps: int, eval_every: int, batch: int, actor_rows: str) -> Any:
    """The laps_100k study's settings as the CLI builds them (sb3-continuous, 64x64)."""
    machine = load_machine(SPEC)
    hyper = deep_hyper("sb3-continuous", net_arch=(64, 64), batch_size=batch,
                       actor_rows=actor_rows)
    kwargs = {"env": "HalfCheetahPos-v5", "labels": "cra_lang.envs.halfcheetah_tasks:laps",
              "propositions": list(machine.propositions), "exclusive": True}
    return SimpleNamespace(spec_text=SPEC.read_text(), spec_path=str(SPEC),
                           env_id="LabelledGym-v0", env_kwargs=kwargs,
                           hypers={algo: hyper.to_dict()}, steps=steps, eval_every=eval_every,
                           eval_episodes=5, device="cpu")


def configurations(agent: Any) -> list[tuple[int, tuple[int, ...]]]:
    """The machine's live reachable configurations, the real start first, then by (u, c)."""
    m = agent.machine
    reach = ReachableConfigurations(m)
    ids = reach.live_ids()
    live = sorted((int(u), tuple(int(x) for x in c))
                  for u, c in zip(reach.states[ids], reach.counters[ids], strict=True))
    u0, c0 = m.initial()
    start = (int(u0), tuple(c0))
    return [start, *(cf for cf in live if cf != start)]


def probe(agent: Any, episode_seed: int = 0) -> dict[str, Any]:
    """q, g and vx (see the module doc) per seed and configuration."""
    m, k, gamma = agent.machine, len(agent.seeds), agent.hyper.gamma
    confs = configurations(agent)
    n = len(confs)
    lanes = agent.env_factory(2 * k * n)  # per seed: n advancing, then n frozen
    seeds = [EVAL_SEED_BASE + 100 * s + episode_seed for s in agent.seeds
             for _ in range(2 * n)]
    obs = lanes.reset(seeds=seeds)
    u = np.tile([cf[0] for cf in confs], 2 * k).astype(np.int64)
    c = np.tile(np.array([cf[1] for cf in confs], dtype=np.int64), (2 * k, 1))
    frozen = np.tile(np.repeat([False, True], n), k)
    x0 = agent.encode(obs.reshape(k, 2 * n, -1)[:, :n], u.reshape(k, 2 * n)[:, :n],
                      c.reshape(k, 2 * n, -1)[:, :n])
    with torch.no_grad():
        a0 = agent.sac.deterministic(x0)
        q0 = agent.sac.q(agent.sac.critic, x0, a0).min(dim=1).values.numpy()
    g = np.zeros(2 * k * n)
    vx = np.zeros(2 * k * n)
    live = np.ones(2 * k * n, dtype=bool)
    disc = 1.0
    for t in range(1000):
        x = agent.encode(obs.reshape(k, 2 * n, -1), u.reshape(k, 2 * n), c.reshape(k, 2 * n, -1))
        actions = agent.greedy_actions(x)
        obs, masks, ground_term, trunc = lanes.step(actions)
        feats = lanes.features()
        nu, nc, r, term = m.step_batch(u, c, agent.gen.label_of(masks), feats)
        if t < FROZEN:
            vx += np.where(frozen, feats["vx"], 0.0) / FROZEN
        g += np.where(live & ~frozen, disc * r, 0.0)
        disc *= gamma
        adv = live & ~frozen
        u, c = np.where(adv, nu, u), np.where(adv[:, None], nc, c)
        live &= ~((term | ground_term) & ~frozen) & ~trunc
        if not (live & ~frozen).any() and t >= FROZEN:
            break
    names = [f"{m.states[cu]}/{cc[0]}" for cu, cc in confs]
    g, vx = g.reshape(k, 2 * n), vx.reshape(k, 2 * n)
    return {"configs": names,
            "q": q0.astype(float).round(2).tolist(), "g": g[:, :n].round(2).tolist(),
            "vx": vx[:, n:].round(3).tolist()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algo", default="c-sac")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--steps", type=int, default=40_000)
    p.add_argument("--eval-every", type=int, default=5_000)
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--actor-rows", choices=("all", "real"), default="all")
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    agent = build(config(a.algo, a.steps, a.eval_every, a.batch, a.actor_rows), a.algo,
                  a.seeds, torch.device("cpu"))
    probes: list[dict[str, Any]] = []

    def on_eval(t: int) -> None:
        rec = {"t": t, **probe(agent)}
        probes.append(rec)
        print(json.dumps(rec), flush=True)

    t0 = time.process_time()
    evals, wall, _ = run(agent, a.eval_every, 5, on_eval)
    out = {"algo": a.algo, "seeds": a.seeds, "steps": a.steps, "batch": a.batch,
           "actor_rows": a.actor_rows,
           "cpu_s": round(time.process_time() - t0, 1), "wall_s": round(wall, 1),
           "success": [[t, e["success"].tolist()] for t, e in evals],
           "return": [[t, e["return"].round(1).tolist()] for t, e in evals],
           "probes": probes}
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
