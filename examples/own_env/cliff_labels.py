"""Labels for gymnasium's CliffWalking-v1: the example of docs/own_environment.md.

CliffWalking is a 4 x 12 grid (observation = row * 12 + column, start 36 bottom-left, goal 47
bottom-right, the cliff between them on the bottom row; a step into the cliff sends the agent
back to the start).  The task in `cliff_laps.cra` counts laps between the top corners, so the
labelling reports arrivals at those corners and at the goal (a fall is no arrival).
"""

from __future__ import annotations

from typing import Any

WIDTH = 12
START, GOAL = 36, 47
WEST_CORNER, EAST_CORNER = 0, 11
UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3


def fell(obs: int, action: int) -> bool:
    """Whether `action` from `obs` walks into the cliff (cells 37-46)."""
    row, col = divmod(obs, WIDTH)
    return (row == 2 and 1 <= col <= 10 and action == DOWN) or (obs == START and action == RIGHT)


def labels(obs: Any, action: Any, next_obs: Any, info: dict) -> set[str]:
    """L(s, a, s'): the propositions true on one transition (arrivals only)."""
    obs, next_obs = int(obs), int(next_obs)
    if next_obs == obs or fell(obs, int(action)):
        return set()
    if next_obs == WEST_CORNER:
        return {"west"}
    if next_obs == EAST_CORNER:
        return {"east"}
    if next_obs == GOAL:
        return {"goal"}
    return set()
