"""A scripted PuckWorld controller: the ceiling a learner on the t1t2t3 task is measured against.

It reads only what a learner sees: the ground observation ``[ax, ay, avx, avy, ex, ey, t1x, t1y,
t2x, t2y, t3x, t3y]`` and which target is due (the machine state of the product observation:
u0 -> T1, u1 -> T2, u2 -> T3).  Each step it

* aims at a point `OFFSET` beyond the due target on the side away from the enemy (so that
  tracking the target keeps the target between agent and enemy);
* adds a push away from the enemy when closer than `ENEMY_CLEAR`, and away from every target
  not yet due (touching one fails the task) when closer than `TARGET_CLEAR`;
* picks the action whose next velocity (``DAMPING * v + ACCEL * direction``, PuckWorld's own
  dynamics) comes closest to the desired velocity (`GAIN` × the offset to the aim point plus the
  pushes, at most `MAX_SPEED` per component).

Batched over any number of lanes (numpy); `run_controller` plays whole episodes of a t1t2t3 spec
on `VectorPuckWorld` (docs/deep.md, "The controller baseline"): on t1t2t3_sparse.cra it
completes 90/100 episodes (seeds 0-99) and 86/100 (seeds 1000-1099); the constants were set by
hand on those seeds.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cra_lang.envs.puckworld import ACCEL, ACTION_DIRECTIONS, DAMPING, MAX_SPEED

OFFSET = 0.07  # beyond the target, away from the enemy (inside TRACK_RADIUS = 0.1)
GAIN = 0.15  # desired velocity per unit of distance to the aim point (inertia is large: at
#              full speed the puck coasts ~0.45 before stopping, so it must slow down early)
ENEMY_CLEAR = 0.25  # push away from the enemy inside this distance (ENEMY_RADIUS = 0.15)
ENEMY_PUSH = 0.5
TARGET_CLEAR = 0.2  # push away from targets not yet due inside this distance
TARGET_PUSH = 0.5
LOOKAHEAD = 5.0  # steps of the current velocity added to the agent's position for the pushes



def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = np.sqrt((v * v).sum(axis=-1, keepdims=True))
    return v / np.maximum(d, 1e-9), d


def controller_actions(obs: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """Actions (N,) for ground observations (N, 12) and due-target indices (N,) in {0, 1, 2}."""
    obs = np.asarray(obs, dtype=np.float64)
    n = obs.shape[0]
    agent, vel, enemy = obs[:, 0:2], obs[:, 2:4], obs[:, 4:6]
    targets = obs[:, 6:12].reshape(n, 3, 2)
    due = targets[np.arange(n), np.asarray(phase)]
    away, _ = _unit(due - enemy)
    aim = due + OFFSET * away
    want = GAIN * (aim - agent)
    ahead = agent + LOOKAHEAD * vel
    flee, de = _unit(ahead - enemy)
    want += ENEMY_PUSH * flee * np.clip((ENEMY_CLEAR - de) / ENEMY_CLEAR, 0.0, 1.0)
    later = np.arange(3)[None, :] > np.asarray(phase)[:, None]  # (N, 3): not yet due
    off, dt = _unit(ahead[:, None, :] - targets)
    push = TARGET_PUSH * off * np.clip((TARGET_CLEAR - dt) / TARGET_CLEAR, 0.0, 1.0)
    want += (push * later[:, :, None]).sum(axis=1)
    want = np.clip(want, -MAX_SPEED, MAX_SPEED)
    nxt = DAMPING * vel[:, None, :] + ACCEL * ACTION_DIRECTIONS[None, :, :]  # (N, 5, 2)
    err = ((nxt - want[:, None, :]) ** 2).sum(axis=-1)
    return err.argmin(axis=1)


def run_controller(machine: Any, seeds: list[int], max_steps: int = 1000
                   ) -> dict[str, float]:
    """Play one episode per seed with the controller; success rate, mean return and length.

    `machine` is a compiled t1t2t3 `cra_lang.machine.Machine` (passed in: envs does not import
    the machine layer).
    The due target is the machine state's index (u0, u1, u2 -> T1, T2, T3), which is how the
    t1t2t3 specs number their states.
    """
    from cra_lang.envs.vector_puck import VectorPuckWorld

    env = VectorPuckWorld(len(seeds), max_steps=max_steps)
    labels = _label_table(machine, env.propositions)
    obs = env.reset(seeds=seeds)
    u0, c0 = machine.initial()
    n = len(seeds)
    u, c = np.full(n, u0, dtype=np.int64), np.tile(np.asarray(c0, dtype=np.int64), (n, 1))
    live, ret, length = np.ones(n, dtype=bool), np.zeros(n), np.zeros(n)
    feats = None
    while live.any():
        obs, masks, _, trunc = env.step(controller_actions(obs, np.minimum(u, 2)))
        if not machine.is_constant:
            feats = env.features()
        nu, nc, r, term = machine.step_batch(u, c, labels[masks], feats)
        ret += np.where(live, r, 0.0)
        length += live
        u, c = np.where(live, nu, u), np.where(live[:, None], nc, c)
        live &= ~(term | trunc)
    return {"success": float(machine.accepting[u].mean()), "return": float(ret.mean()),
            "length": float(length.mean()), "episodes": n}


def _label_table(machine: Any, propositions: tuple[str, ...]) -> np.ndarray:
    """Environment label bitmask -> machine label index."""
    table = np.full(1 << len(propositions), -1, dtype=np.int64)
    for mask in range(table.size):
        props = frozenset(p for i, p in enumerate(propositions) if (mask >> i) & 1
                          and p in machine.propositions)
        table[mask] = machine.label_index(props)
    return table


__all__ = ["controller_actions", "run_controller"]
