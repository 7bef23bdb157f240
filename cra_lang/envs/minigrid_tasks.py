"""A counting task on MiniGrid: open and close a door N times, then reach the goal.

The room (7 x 5 with its walls; x right, y down as MiniGrid draws it)::

    W W W W W W W
    W . . W . . W
    W @ . D . . W        @ start (1, 2) facing east, D the door (3, 2), closed at reset
    W . . W . G W        G the goal (5, 3)
    W W W W W W W

N ~ U{n_min, n_max} is drawn per episode and shown to the agent (in the mission string, in
both observations below and in ``info["n"]``).  The task (``specs/minigrid/door_cycles.cra``)
is: open and close the door exactly N times, then reach the goal (through the door, so it is
opened once more).  The CRA reads N from the instruction proposition ``n<N>`` that holds on the
first step of every episode (the agent "reads the mission") and counts the cycles down in one
counter; a reward machine needs one copy of the cycle states per value of N (unrolling), and
its size grows with n_max while the CRA's does not.

The events are computed by the environment and put in ``info`` (so one labelling function
serves every observation): ``door_opened`` / ``door_closed`` (a toggle changed the door),
``at_goal`` (the agent stepped onto the goal; MiniGrid then terminates), ``step`` (1 on the
first step), ``n``.  The start cell does not face the door, so the first step carries the
instruction alone and the propositions are exclusive.

Observations (both wrappers restrict the actions to left, right, forward, toggle):

* ``DoorCycles-Symbolic-v0``: ``Discrete`` (cell, direction, door open, N), so the tabular
  algorithms apply (15 * 4 * 2 * K states for K values of N);
* ``DoorCycles-Flat-v0``: a ``Box`` in [0, 1] — MiniGrid's egocentric 7 x 7 x 3 view scaled
  per channel, the direction one-hot and N one-hot — for the deep algorithms.

MiniGrid is an optional extra (``pip install 'cra-lang[minigrid]'``): the ids are registered by
`cra_lang.envs` with string entry points, so nothing imports minigrid until one is made.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from minigrid.core.grid import Grid
from minigrid.core.mission import MissionSpace
from minigrid.core.world_object import Door, Goal
from minigrid.minigrid_env import MiniGridEnv

from cra_lang.envs.labelling import Labelling

WIDTH, HEIGHT = 7, 5
WALL_X = 3
DOOR = (3, 2)
GOAL = (5, 3)
START, START_DIR = (1, 2), 0
ACTIONS = (0, 1, 2, 5)
"""MiniGrid's left, right, forward, toggle: the reduced action set of both wrappers."""
CELLS = (WIDTH - 2) * (HEIGHT - 2)
EVENTS = ("opened", "closed", "goal")


def mission(n: int | str) -> str:
    """The mission string for N cycles."""
    return f"open and close the door {n} times, then get to the green goal square"


class DoorCycles(MiniGridEnv):
    """The room of the module docstring; N is drawn per episode (``reset(options={"n": k})``
    fixes it).  The events of each step are in ``info``; the ground reward is MiniGrid's."""

    def __init__(self, n_min: int = 1, n_max: int = 3, max_steps: int = 100,
                 view: bool = True, **kwargs: Any) -> None:
        if not 1 <= int(n_min) <= int(n_max):
            raise ValueError(f"need 1 <= n_min <= n_max (got {n_min}, {n_max})")
        self.n_min, self.n_max = int(n_min), int(n_max)
        self.n = self.n_min
        self.view = bool(view)
        self._fixed_n: int | None = None
        space = MissionSpace(mission_func=mission, ordered_placeholders=[
            [str(k) for k in range(self.n_min, self.n_max + 1)]])
        super().__init__(mission_space=space, width=WIDTH, height=HEIGHT,
                         max_steps=int(max_steps), see_through_walls=True, **kwargs)

    def _gen_grid(self, width: int, height: int) -> None:
        self.grid = Grid(width, height)
        self.grid.wall_rect(0, 0, width, height)
        self.grid.vert_wall(WALL_X, 0, height)
        self.door = Door("yellow", is_open=False, is_locked=False)
        self.grid.set(*DOOR, self.door)
        self.put_obj(Goal(), *GOAL)
        self.agent_pos, self.agent_dir = START, START_DIR
        self.n = (self._fixed_n if self._fixed_n is not None
                  else int(self.np_random.integers(self.n_min, self.n_max + 1)))
        self.mission = mission(self.n)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        n = (options or {}).get("n")
        if n is not None and not self.n_min <= int(n) <= self.n_max:
            raise ValueError(f"n={n} is outside [{self.n_min}, {self.n_max}]")
        self._fixed_n = None if n is None else int(n)
        obs, info = super().reset(seed=seed)
        return obs, {**info, **self._events(False, False)}

    def gen_obs(self) -> dict[str, Any]:
        """MiniGrid's observation; without ``view`` the egocentric image (95% of a step's
        time, measured) is skipped and is None: the symbolic wrapper reads the state instead."""
        if self.view:
            return super().gen_obs()
        return {"image": None, "direction": self.agent_dir, "mission": self.mission}

    def step(self, action: int):
        was_open = self.door.is_open
        obs, reward, terminated, truncated, info = super().step(action)
        on_goal = tuple(self.agent_pos) == GOAL
        return obs, reward, terminated, truncated, {
            **info, **self._events(was_open, on_goal)}

    def _events(self, was_open: bool, on_goal: bool) -> dict[str, Any]:
        now_open = self.door.is_open
        return {"n": self.n, "step": self.step_count, "door_open": now_open,
                "door_opened": now_open and not was_open,
                "door_closed": was_open and not now_open, "at_goal": on_goal}


class _Reduced(gym.Wrapper):
    """Left, right, forward, toggle only; subclasses say what the agent observes."""

    def __init__(self, env: DoorCycles) -> None:
        super().__init__(env)
        self.action_space = gym.spaces.Discrete(len(ACTIONS))
        self.levels = env.n_max - env.n_min + 1

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        return self.observe(obs), info

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(ACTIONS[int(action)])
        return self.observe(obs), reward, terminated, truncated, info

    def observe(self, obs: dict[str, Any]) -> Any:
        raise NotImplementedError


class SymbolicDoorCycles(_Reduced):
    """Observation: ``encode(x, y, direction, door_open, n)`` in ``Discrete(num_states)``."""

    def __init__(self, env: DoorCycles) -> None:
        super().__init__(env)
        self.num_states = CELLS * 4 * 2 * self.levels
        self.observation_space = gym.spaces.Discrete(self.num_states)

    def encode(self, x: int, y: int, direction: int, door_open: bool, n: int) -> int:
        cell = (y - 1) * (WIDTH - 2) + (x - 1)
        base: DoorCycles = self.env.unwrapped  # type: ignore[assignment]
        return ((cell * 4 + direction) * 2 + int(door_open)) * self.levels + n - base.n_min

    def decode(self, obs: int) -> tuple[int, int, int, bool, int]:
        """(x, y, direction, door_open, n) of an observation."""
        base: DoorCycles = self.env.unwrapped  # type: ignore[assignment]
        rest, level = divmod(int(obs), self.levels)
        rest, door_open = divmod(rest, 2)
        cell, direction = divmod(rest, 4)
        y, x = divmod(cell, WIDTH - 2)
        return x + 1, y + 1, direction, bool(door_open), level + base.n_min

    def observe(self, obs: dict[str, Any]) -> int:
        base: DoorCycles = self.env.unwrapped  # type: ignore[assignment]
        x, y = base.agent_pos
        return self.encode(int(x), int(y), int(base.agent_dir), base.door.is_open, base.n)


IMAGE_SCALE = np.array([10.0, 5.0, 2.0], dtype=np.float32)
"""MiniGrid's largest object index, colour index and state: the flat view lies in [0, 1]."""


class FlatDoorCycles(_Reduced):
    """Observation: the scaled egocentric view, the direction one-hot and N one-hot."""

    def __init__(self, env: DoorCycles) -> None:
        super().__init__(env)
        view = env.agent_view_size * env.agent_view_size * 3
        self.observation_space = gym.spaces.Box(0.0, 1.0, (view + 4 + self.levels,),
                                                dtype=np.float32)

    def observe(self, obs: dict[str, Any]) -> np.ndarray:
        base: DoorCycles = self.env.unwrapped  # type: ignore[assignment]
        image = (np.asarray(obs["image"], dtype=np.float32) / IMAGE_SCALE).ravel()
        direction = np.eye(4, dtype=np.float32)[int(obs["direction"])]
        level = np.eye(self.levels, dtype=np.float32)[base.n - base.n_min]
        return np.concatenate([np.minimum(image, 1.0), direction, level])


def make_symbolic(**kwargs: Any) -> SymbolicDoorCycles:
    """Entry point of ``DoorCycles-Symbolic-v0`` (kwargs: n_min, n_max, max_steps)."""
    return SymbolicDoorCycles(DoorCycles(view=False, **kwargs))


def make_flat(**kwargs: Any) -> FlatDoorCycles:
    """Entry point of ``DoorCycles-Flat-v0`` (kwargs: n_min, n_max, max_steps)."""
    return FlatDoorCycles(DoorCycles(**kwargs))


def labels(obs: Any, action: Any, next_obs: Any, info: dict[str, Any]) -> set[str]:
    """L(s, a, s') from the step's ``info``: the instruction ``n<N>`` on the first step, then
    ``opened`` / ``closed`` when a toggle changed the door and ``goal`` on reaching it."""
    out = {f"n{int(info['n'])}"} if int(info["step"]) == 1 else set()
    if info["door_opened"]:
        out.add("opened")
    if info["door_closed"]:
        out.add("closed")
    if info["at_goal"]:
        out.add("goal")
    return out


def propositions(n_max: int = 3) -> tuple[str, ...]:
    """The task's propositions for N in 1..n_max (the spec declares those for n_max = 3)."""
    return (*(f"n{k}" for k in range(1, n_max + 1)), *EVENTS)


labelling = Labelling(labels=labels, propositions=propositions(), exclusive=True)
"""The labelling with its declarations, for ``--labels cra_lang.envs.minigrid_tasks:labelling``."""
