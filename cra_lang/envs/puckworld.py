"""Extended PuckWorld (Bester 2024, Section 4.6.3, Figure 4.11): track three moving targets in
order while an adversary chases the agent.

The thesis gives the structure but no constants, so they are chosen here (all lengths in arena
units, all speeds per step) and documented in docs/environments.md:

* arena: the unit square [0, 1]^2; every body is a point whose centre stays inside it;
* agent: velocity ``v <- DAMPING * v + ACCEL * u`` with ``u`` the unit vector of the action
  (0 up, 1 right, 2 down, 3 left, 4 none), each component clipped to ``MAX_SPEED``, then
  ``p <- p + v``; at a wall the position is clamped and that velocity component reversed and
  halved (``BOUNCE``).  ACCEL = 0.005, DAMPING = 0.9, MAX_SPEED = 0.05 per component: the
  terminal speed ACCEL / (1 - DAMPING) equals MAX_SPEED and is reached in about ten steps;
* targets T1, T2, T3: constant speeds 0.004, 0.006 and 0.008 in a heading drawn uniformly at
  reset, reflected elastically off the walls, independent of each other and of the agent;
* enemy: moves ``ENEMY_SPEED`` = 0.002 straight towards the agent every step (slower than every
  target, so an agent that tracks well can outrun it);
* propositions: ``T_i`` when ``|agent - t_i| <= TRACK_RADIUS`` (0.1), ``E`` when
  ``|agent - enemy| <= ENEMY_RADIUS`` (0.15); evaluated on s', not exclusive;
* reset: agent, targets and enemy uniform in the arena, resampled until no proposition holds and
  the enemy is at least ``ENEMY_START_DIST`` (0.5) from the agent; the agent starts at rest;
* observation: ``Box(12,)`` float32 ``[ax, ay, avx, avy, ex, ey, t1x, t1y, t2x, t2y, t3x, t3y]``
  (agent position and velocity, enemy position, the three target positions); with
  ``observation="relative"`` the enemy and targets are given relative to the agent
  (``ex - ax`` …, in [-1, 1]), the egocentric frame of the original PuckWorld (REINFORCEjs):
  the same information, an invertible linear map of the default ``"absolute"`` frame;
* episode: truncated by the environment after ``max_steps`` (1000) steps; never terminated,
  because the enemy and the task order are the reward machine's business.

Three arguments vary the task for the barrier study (issue 29; the defaults are the task
above, bit for bit): ``enemy_speed`` (default ENEMY_SPEED; 0 leaves the enemy where it starts),
``target_speed`` (a factor on TARGET_SPEEDS; 0 makes the targets static) and ``track_radius``
(default TRACK_RADIUS: how near the agent must be for T_i to hold).  `Dynamics` checks them
once for the single and the batched environment.  ``target_velocity=True`` appends the
targets' velocities to the observation (6 more columns, each within its target's speed): the
targets' headings are otherwise hidden state, which the barrier study asks about.

The dynamics are deterministic given the reset; all randomness comes from ``self.np_random``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

from cra_lang.envs.base import FeatureSpec, LabelledEnv, feature_array, step_limit

ARENA = 1.0
ACCEL = 0.005
DAMPING = 0.9
MAX_SPEED = 0.05
BOUNCE = 0.5
TARGET_SPEEDS: tuple[float, float, float] = (0.004, 0.006, 0.008)
ENEMY_SPEED = 0.002
TRACK_RADIUS = 0.1
ENEMY_RADIUS = 0.15
ENEMY_START_DIST = 0.5

OBSERVATIONS: tuple[str, ...] = ("absolute", "relative")  # the observation frames

NOOP = 4
ACTION_DIRECTIONS = np.array(
    [[0.0, 1.0], [1.0, 0.0], [0.0, -1.0], [-1.0, 0.0], [0.0, 0.0]], dtype=np.float64
)


@dataclass(frozen=True)
class Dynamics:
    """The task-variant arguments of PuckWorld-v0, checked (a bad value fails when the env is
    made, where `cra train` reports it in one line)."""

    enemy_speed: float = ENEMY_SPEED
    target_speed: float = 1.0
    track_radius: float = TRACK_RADIUS

    def __post_init__(self) -> None:
        bounds = {"enemy_speed": (0.0, MAX_SPEED), "target_speed": (0.0, 10.0),
                  "track_radius": (1e-3, 0.5)}
        for name, (low, high) in bounds.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating) \
                    or not low <= float(value) <= high:
                raise ValueError(f"{name} must be a number in [{low:g}, {high:g}], "
                                 f"got {value!r}")
            object.__setattr__(self, name, float(value))

    @property
    def target_speeds(self) -> np.ndarray:
        """Each target's speed per step (TARGET_SPEEDS times `target_speed`)."""
        return np.asarray(TARGET_SPEEDS) * self.target_speed


def planar_norm(v: np.ndarray) -> np.ndarray:
    """Euclidean length over the last axis (of size 2): the same bits on every CPU.

    A BLAS norm (numpy's `linalg.norm` is sqrt of ddot) runs a kernel the CPU chooses:
    OpenBLAS's Haswell kernel (AVX2 hosts, AMD's included) rounds x*x + y*y as two products
    and a sum, its SkylakeX kernel (Intel AVX-512) fuses the second product into the sum, and
    the two differ in the last bit for ~17% of random vectors, so trajectories drifted apart
    between hosts.  Written out, this is the Haswell kernel's arithmetic on every CPU (numpy
    never fuses a multiply into an add), so curves from AVX2 hosts are unchanged.
    """
    x, y = v[..., 0], v[..., 1]
    return np.sqrt(x * x + y * y)


def check_frame(frame: str) -> str:
    """`frame` if it names an observation frame (ValueError otherwise: a constructor argument)."""
    if frame not in OBSERVATIONS:
        raise ValueError(f"observation must be one of {', '.join(OBSERVATIONS)}, got {frame!r}")
    return frame


def observation_bounds(frame: str, target_speeds: np.ndarray | None = None
                       ) -> tuple[np.ndarray, np.ndarray]:
    """The (low, high) float32 bounds of the observation in `frame`: 12 columns, and with
    `target_speeds` (the targets' velocities observed) 6 more, each within its target's speed."""
    lo = 0.0 if check_frame(frame) == "absolute" else -ARENA
    low = [0, 0, -MAX_SPEED, -MAX_SPEED] + [lo] * 8
    high = [ARENA, ARENA, MAX_SPEED, MAX_SPEED] + [ARENA] * 8
    if target_speeds is not None:
        for s in target_speeds:
            low += [-float(s)] * 2
            high += [float(s)] * 2
    return np.array(low, dtype=np.float32), np.array(high, dtype=np.float32)


def observe(agent: np.ndarray, vel: np.ndarray, enemy: np.ndarray, targets: np.ndarray,
            frame: str, target_vel: np.ndarray | None = None) -> np.ndarray:
    """The float32 observation of bodies with any leading batch shape (targets (..., 3, 2)),
    the targets' velocities (..., 3, 2) appended when given.

    One function for the single and the batched env, so their observations agree bit for bit.
    """
    if frame == "relative":
        enemy, targets = enemy - agent, targets - agent[..., None, :]
    parts = [agent, vel, enemy, targets.reshape(*targets.shape[:-2], 6)]
    if target_vel is not None:
        parts.append(target_vel.reshape(*target_vel.shape[:-2], 6))
    return np.concatenate(parts, axis=-1).astype(np.float32)


def check_velocity_flag(target_velocity: Any, dynamics: Dynamics) -> bool:
    """`target_velocity` as a bool (ValueError otherwise, or with static targets, whose
    velocity columns would be constant zeros with empty bounds)."""
    if not isinstance(target_velocity, bool | np.bool_):
        raise ValueError(f"target_velocity must be true or false, got {target_velocity!r}")
    if target_velocity and dynamics.target_speed == 0.0:
        raise ValueError("target_velocity needs moving targets (target_speed > 0)")
    return bool(target_velocity)


class PuckWorld(LabelledEnv):
    """Continuous PuckWorld with three targets and a chasing enemy; see the module docstring."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["ansi"], "render_fps": 4}
    propositions: ClassVar[tuple[str, ...]] = ("T1", "T2", "T3", "E")
    exclusive: ClassVar[bool] = False
    features: ClassVar[dict[str, FeatureSpec]] = {
        "agent": (2, 0.0, ARENA),
        "t1": (2, 0.0, ARENA),
        "t2": (2, 0.0, ARENA),
        "t3": (2, 0.0, ARENA),
        "enemy": (2, 0.0, ARENA),
    }

    def __init__(self, max_steps: int = 1000, render_mode: str | None = None,
                 observation: str = "absolute", enemy_speed: float = ENEMY_SPEED,
                 target_speed: float = 1.0, track_radius: float = TRACK_RADIUS,
                 target_velocity: bool = False) -> None:
        if render_mode not in (None, "ansi"):
            raise ValueError(f"unsupported render_mode {render_mode!r}")
        self.max_steps = step_limit(max_steps)
        self.dynamics = Dynamics(enemy_speed, target_speed, track_radius)
        self.target_velocity = check_velocity_flag(target_velocity, self.dynamics)
        self.render_mode = render_mode
        low, high = observation_bounds(
            observation, self.dynamics.target_speeds if self.target_velocity else None)
        self.frame = observation
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Discrete(5)
        self.agent = np.full(2, 0.5)
        self.agent_vel = np.zeros(2)
        self.enemy = np.zeros(2)
        self.targets = np.zeros((3, 2))
        self.target_vel = np.zeros((3, 2))
        self._t = 0

    # -- state --------------------------------------------------------------------------------
    def set_state(
        self,
        agent: Any | None = None,
        agent_vel: Any | None = None,
        enemy: Any | None = None,
        targets: Any | None = None,
    ) -> None:
        """Place bodies explicitly (tests, demos); leaves the others where they are."""
        if agent is not None:
            self.agent = np.clip(np.asarray(agent, dtype=np.float64), 0.0, ARENA)
        if agent_vel is not None:
            self.agent_vel = np.clip(np.asarray(agent_vel, dtype=np.float64), -MAX_SPEED,
                                     MAX_SPEED)
        if enemy is not None:
            self.enemy = np.clip(np.asarray(enemy, dtype=np.float64), 0.0, ARENA)
        if targets is not None:
            self.targets = np.clip(np.asarray(targets, dtype=np.float64).reshape(3, 2), 0.0,
                                   ARENA)

    def current_labels(self) -> frozenset[str]:
        """Propositions that hold in the current state (what the next step's labels test)."""
        labels = {
            f"T{i + 1}"
            for i in range(3)
            if planar_norm(self.agent - self.targets[i]) <= self.dynamics.track_radius
        }
        if planar_norm(self.agent - self.enemy) <= ENEMY_RADIUS:
            labels.add("E")
        return frozenset(labels)

    def feature_values(self) -> dict[str, np.ndarray]:
        return {
            "agent": feature_array(self.agent, 2),
            "t1": feature_array(self.targets[0], 2),
            "t2": feature_array(self.targets[1], 2),
            "t3": feature_array(self.targets[2], 2),
            "enemy": feature_array(self.enemy, 2),
        }

    def _obs(self) -> np.ndarray:
        return observe(self.agent, self.agent_vel, self.enemy, self.targets, self.frame,
                       self.target_vel if self.target_velocity else None)

    # -- gymnasium API ------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        rng = self.np_random
        while True:
            self.agent = rng.uniform(0.0, ARENA, size=2)
            self.enemy = rng.uniform(0.0, ARENA, size=2)
            self.targets = rng.uniform(0.0, ARENA, size=(3, 2))
            if (planar_norm(self.agent - self.enemy) >= ENEMY_START_DIST
                    and not self.current_labels()):
                break
        headings = rng.uniform(0.0, 2 * np.pi, size=3)
        speeds = self.dynamics.target_speeds
        self.target_vel = np.stack([np.cos(headings), np.sin(headings)], axis=1) * speeds[:, None]
        self.agent_vel = np.zeros(2)
        self._t = 0
        return self._obs(), self._info(frozenset())

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = int(action)
        if not 0 <= a < 5:
            raise ValueError(f"invalid action {action!r}")
        vel = np.clip(DAMPING * self.agent_vel + ACCEL * ACTION_DIRECTIONS[a],
                      -MAX_SPEED, MAX_SPEED)
        pos = self.agent + vel
        for k in range(2):
            if pos[k] < 0.0 or pos[k] > ARENA:
                pos[k] = min(max(pos[k], 0.0), ARENA)
                vel[k] = -BOUNCE * vel[k]
        self.agent, self.agent_vel = pos, vel

        tpos = self.targets + self.target_vel
        for i in range(3):
            for k in range(2):
                if tpos[i, k] < 0.0:
                    tpos[i, k] = -tpos[i, k]
                    self.target_vel[i, k] = -self.target_vel[i, k]
                elif tpos[i, k] > ARENA:
                    tpos[i, k] = 2 * ARENA - tpos[i, k]
                    self.target_vel[i, k] = -self.target_vel[i, k]
        self.targets = tpos

        chase = self.agent - self.enemy
        dist = float(planar_norm(chase))
        if dist > 0.0:
            self.enemy = self.enemy + chase * min(1.0, self.dynamics.enemy_speed / dist)

        self._t += 1
        truncated = self._t >= self.max_steps
        return self._obs(), 0.0, False, truncated, self._info(self.current_labels())

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        size = 20
        grid = [["."] * size for _ in range(size)]

        def put(p: np.ndarray, ch: str) -> None:
            x = min(int(p[0] / ARENA * size), size - 1)
            y = min(int(p[1] / ARENA * size), size - 1)
            grid[size - 1 - y][x] = ch

        for i in range(3):
            put(self.targets[i], str(i + 1))
        put(self.enemy, "E")
        put(self.agent, "@")
        return "\n".join(" ".join(row) for row in grid) + "\n"
