"""Labels of FrozenLake-v1 (4x4) for the corner task: what happened on one transition.

`corner` when the agent arrives in the top-right cell (3), `goal` when it arrives at the goal
(15).  A move into a wall leaves the agent where it is, which is no arrival.
"""

from __future__ import annotations

from typing import Any

CORNER, GOAL = 3, 15


def labels(obs: Any, action: Any, next_obs: Any, info: dict[str, Any]) -> set[str]:
    """The propositions true on one transition (arrivals only)."""
    if int(next_obs) == int(obs):
        return set()
    return {CORNER: {"corner"}, GOAL: {"goal"}}.get(int(next_obs), set())
