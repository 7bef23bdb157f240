"""PuckWorld-v0 batched: K independent copies stepped in a few numpy operations.

The deep lockstep trainer (`cra_lang.rl.deep.lockstep`) steps one PuckWorld per seed every
env step; K Python environments cost more than the batched learning step.  This class holds
every lane's bodies in arrays and follows `cra_lang.envs.puckworld.PuckWorld` exactly: the same
dynamics in the same floating-point order, and lane i reset with seed s draws the same values
from a generator made as gymnasium's `reset(seed=s)` makes it (tested step by step in
tests/envs/test_vector_puck.py).  Resets draw per lane (rejection sampling, as the single
environment does); steps are batched.

Interface (the `VectorLabelledEnv` contract with a Box observation): `reset(seeds, mask)`
returns float32 observations (K, 12); `step(actions)` returns (obs, label bitmasks over
`propositions`, terminated (never), truncated); `features()` the reward features of s' as
float64 arrays (K, 2) per name, the batched form of ``info["features"]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from cra_lang.envs.base import step_limit
from cra_lang.envs.puckworld import (
    ACCEL,
    ACTION_DIRECTIONS,
    ARENA,
    BOUNCE,
    DAMPING,
    ENEMY_RADIUS,
    ENEMY_SPEED,
    ENEMY_START_DIST,
    MAX_SPEED,
    TRACK_RADIUS,
    Dynamics,
    PuckWorld,
    check_frame,
    check_velocity_flag,
    observe,
    planar_norm,
)


def _any_label(agent: np.ndarray, enemy: np.ndarray, targets: np.ndarray,
               track_radius: float) -> bool:
    """Whether a proposition holds in one lane's state (`PuckWorld.current_labels`' tests)."""
    return (any(planar_norm(agent - t) <= track_radius for t in targets)
            or bool(planar_norm(agent - enemy) <= ENEMY_RADIUS))


class VectorPuckWorld:
    """K lanes of PuckWorld-v0; see the module docstring."""

    propositions: tuple[str, ...] = PuckWorld.propositions
    exclusive: bool = PuckWorld.exclusive
    obs_dim = 12  # 18 with target_velocity (set per instance)
    n_actions = 5

    def __init__(self, num_envs: int, max_steps: int = 1000,
                 observation: str = "absolute", enemy_speed: float = ENEMY_SPEED,
                 target_speed: float = 1.0, track_radius: float = TRACK_RADIUS,
                 target_velocity: bool = False) -> None:
        if num_envs < 1:
            raise ValueError("num_envs must be at least 1")
        self.frame = check_frame(observation)
        self.dynamics = Dynamics(enemy_speed, target_speed, track_radius)
        self.target_velocity = check_velocity_flag(target_velocity, self.dynamics)
        self.obs_dim = 18 if self.target_velocity else 12
        k = self.num_envs = int(num_envs)
        self.max_steps = step_limit(max_steps)
        self.agent = np.full((k, 2), 0.5)
        self.agent_vel = np.zeros((k, 2))
        self.enemy = np.zeros((k, 2))
        self.targets = np.zeros((k, 3, 2))
        self.target_vel = np.zeros((k, 3, 2))
        self.t = np.zeros(k, dtype=np.int64)
        self._gens: list[np.random.Generator] = [seeding.np_random(None)[0] for _ in range(k)]
        self._false = np.zeros(k, dtype=bool)
        self._false.setflags(write=False)

    # -- reset (per lane, the single environment's draws) -------------------------------------
    def _reset_lane(self, i: int) -> None:
        rng = self._gens[i]
        while True:
            agent = rng.uniform(0.0, ARENA, size=2)
            enemy = rng.uniform(0.0, ARENA, size=2)
            targets = rng.uniform(0.0, ARENA, size=(3, 2))
            if (planar_norm(agent - enemy) >= ENEMY_START_DIST
                    and not _any_label(agent, enemy, targets, self.dynamics.track_radius)):
                break
        headings = rng.uniform(0.0, 2 * np.pi, size=3)
        speeds = self.dynamics.target_speeds
        self.target_vel[i] = np.stack([np.cos(headings), np.sin(headings)], axis=1) \
            * speeds[:, None]
        self.agent[i], self.enemy[i], self.targets[i] = agent, enemy, targets
        self.agent_vel[i] = 0.0
        self.t[i] = 0

    def reset(self, seeds: Sequence[int] | None = None, mask: np.ndarray | None = None
              ) -> np.ndarray:
        """Reset the lanes in `mask` (all when None); seeded lanes start a new stream."""
        lanes = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        if seeds is not None and len(seeds) != self.num_envs:
            raise ValueError(f"need one seed per lane ({self.num_envs}), got {len(seeds)}")
        for i in lanes.tolist():
            if seeds is not None:
                self._gens[i] = seeding.np_random(int(seeds[i]))[0]
            self._reset_lane(i)
        return self.observation()

    # -- step (batched) ------------------------------------------------------------------------
    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Step every lane: (obs (K, 12), label bitmasks (K,), terminated, truncated)."""
        a = np.asarray(actions, dtype=np.int64)
        if a.shape != (self.num_envs,) or ((a < 0) | (a >= self.n_actions)).any():
            raise ValueError(f"need {self.num_envs} actions in [0, {self.n_actions})")
        vel = np.clip(DAMPING * self.agent_vel + ACCEL * ACTION_DIRECTIONS[a],
                      -MAX_SPEED, MAX_SPEED)
        pos = self.agent + vel
        out = (pos < 0.0) | (pos > ARENA)
        pos = np.minimum(np.maximum(pos, 0.0), ARENA)
        vel = np.where(out, -BOUNCE * vel, vel)
        self.agent, self.agent_vel = pos, vel

        tpos = self.targets + self.target_vel
        low, high = tpos < 0.0, tpos > ARENA
        tpos = np.where(low, -tpos, np.where(high, 2 * ARENA - tpos, tpos))
        self.target_vel = np.where(low | high, -self.target_vel, self.target_vel)
        self.targets = tpos

        chase = self.agent - self.enemy
        dist = planar_norm(chase)
        safe = np.where(dist > 0.0, dist, 1.0)
        move = np.where(dist > 0.0, np.minimum(1.0, self.dynamics.enemy_speed / safe), 0.0)
        self.enemy = self.enemy + chase * move[:, None]

        self.t += 1
        trunc = self.t >= self.max_steps
        labels = self._labels_of(self.agent, self.enemy, self.targets,
                                 self.dynamics.track_radius)
        return self.observation(), labels, self._false, trunc

    @staticmethod
    def _labels_of(agent: np.ndarray, enemy: np.ndarray, targets: np.ndarray,
                   track_radius: float = TRACK_RADIUS) -> np.ndarray:
        """Bitmask per lane: bit i for T(i+1) within `track_radius`, bit 3 for E."""
        near = planar_norm(agent[:, None, :] - targets) <= track_radius  # (K, 3)
        caught = planar_norm(agent - enemy) <= ENEMY_RADIUS
        return (near[:, 0] * 1 + near[:, 1] * 2 + near[:, 2] * 4 + caught * 8).astype(np.int64)

    def observation(self) -> np.ndarray:
        """[ax, ay, avx, avy, ex, ey, t1x, t1y, t2x, t2y, t3x, t3y] per lane, float32 (enemy
        and targets relative to the agent in the "relative" frame)."""
        return observe(self.agent, self.agent_vel, self.enemy, self.targets, self.frame,
                       self.target_vel if self.target_velocity else None)

    def features(self) -> dict[str, np.ndarray]:
        """The reward features of the current state per lane (float64, (K, 2) each)."""
        return {"agent": self.agent.copy(), "t1": self.targets[:, 0].copy(),
                "t2": self.targets[:, 1].copy(), "t3": self.targets[:, 2].copy(),
                "enemy": self.enemy.copy()}

    def set_state(self, lane: int, **bodies: Any) -> None:
        """Place one lane's bodies (tests, demos), as `PuckWorld.set_state`."""
        probe = PuckWorld()
        probe.set_state(**bodies)
        for name in ("agent", "agent_vel", "enemy", "targets"):
            if bodies.get(name) is not None:
                getattr(self, name)[lane] = getattr(probe, name)


__all__ = ["VectorPuckWorld"]
