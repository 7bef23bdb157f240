"""OfficeWorld (Icarte et al. 2022; Bester 2024, Figure 2.7) and its counting variant.

The map is the one of the reward_machines project: 12 x 9 cells (x 0-11, y 0-8, y = 0 at the
bottom), 4 x 3 rooms of 3 x 3 cells::

    y=8  .  .  . | .  .  . | .  .  . | .  .  .
    y=7  .  b  .  .  n  .  .  n  .  .  c  .
    y=6  .  .  . | f  .  . | .  .  . | .  .  .
        ---   ---+--   ---+--   ---+--   ---
    y=5  .  .  . | .  .  . | .  .  . | .  .  .
    y=4  .  n  . | .  g  . | .  e  . | .  n  .
    y=3  .  .  . | .  .  . | .  .  . | .  .  .
        ---   ---+--------+--------+--   ---
    y=2  .  .  . | .  .  . | .  .  f | .  .  .
    y=1  .  a  @  .  n  .  .  n  .  .  d  .
    y=0  .  .  . | .  .  . | .  .  . | .  .  .
    x=   0  1  2  3  4  5  6  7  8  9 10 11

``|`` and ``-`` are walls, gaps in them are doors, ``@`` is the start (2, 1).
Letters: a (1, 1), b (1, 7), c (10, 7), d (10, 1); mail e (7, 4); coffee f (8, 2) and (3, 6);
office g (4, 4); decorations n (4, 1), (7, 1), (4, 7), (7, 7), (1, 4), (10, 4).  Every room
boundary is a wall except the doors: between horizontally adjacent rooms at y = 1 and y = 7,
between the middle and top rows at x = 1, 4, 7, 10 and between the bottom and middle rows at
x = 1 and 10.  Actions 0 up, 1 right, 2 down, 3 left; a blocked move leaves the agent in place.

``OfficeWorld``: observation ``Discrete(108)``, ``encode(x, y) = y * 12 + x``; the propositions
a b c d e f g n hold whenever the agent stands on the cell (as in reward_machines), exclusive.

``OfficeWorldMail`` (the counting task of Section 4.5.2): see its docstring.

Both truncate after ``max_steps`` (1000) steps themselves (no TimeLimit wrapper is registered)
and never terminate: success and failure are decided by the reward machine.
"""

from __future__ import annotations

from typing import Any, ClassVar

from gymnasium import spaces

from cra_lang.envs.base import DOWN, GRID_MOVES, LEFT, RIGHT, UP, LabelledEnv, step_limit

Cell = tuple[int, int]

WIDTH, HEIGHT = 12, 9
START: Cell = (2, 1)
OBJECTS: dict[Cell, str] = {
    (1, 1): "a", (1, 7): "b", (10, 7): "c", (10, 1): "d",
    (7, 4): "e",
    (8, 2): "f", (3, 6): "f",
    (4, 4): "g",
    (4, 1): "n", (7, 1): "n", (4, 7): "n", (7, 7): "n", (1, 4): "n", (10, 4): "n",
}
MAIL_CELL: Cell = (7, 4)


def _forbidden_moves() -> frozenset[tuple[int, int, int]]:
    """(x, y, action) triples that hit a wall: every room boundary, minus the doors."""
    walls: set[tuple[int, int, int]] = set()
    for x in range(WIDTH):
        for y0 in (0, 3, 6):
            walls.add((x, y0, DOWN))
            walls.add((x, y0 + 2, UP))
    for y in range(HEIGHT):
        for x0 in (0, 3, 6, 9):
            walls.add((x0, y, LEFT))
            walls.add((x0 + 2, y, RIGHT))
    for y in (1, 7):  # doors between horizontally adjacent rooms
        for x in (2, 5, 8):
            walls.discard((x, y, RIGHT))
            walls.discard((x + 1, y, LEFT))
    for x in (1, 4, 7, 10):  # middle row <-> top row
        walls.discard((x, 5, UP))
        walls.discard((x, 6, DOWN))
    for x in (1, 10):  # bottom row <-> middle row
        walls.discard((x, 2, UP))
        walls.discard((x, 3, DOWN))
    return frozenset(walls)


FORBIDDEN: frozenset[tuple[int, int, int]] = _forbidden_moves()


def move(cell: Cell, action: int) -> Cell:
    """Where ``action`` takes the agent from ``cell`` (the same cell when a wall blocks it)."""
    if (cell[0], cell[1], int(action)) in FORBIDDEN:
        return cell
    dx, dy = GRID_MOVES[int(action)]
    return cell[0] + dx, cell[1] + dy


class OfficeWorld(LabelledEnv):
    """The classic OfficeWorld; labels hold while the agent stands on a cell."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["ansi"], "render_fps": 4}
    propositions: ClassVar[tuple[str, ...]] = ("a", "b", "c", "d", "e", "f", "g", "n")
    exclusive: ClassVar[bool] = True
    width: ClassVar[int] = WIDTH
    height: ClassVar[int] = HEIGHT

    def __init__(self, max_steps: int = 1000, render_mode: str | None = None) -> None:
        if render_mode not in (None, "ansi"):
            raise ValueError(f"unsupported render_mode {render_mode!r}")
        self.max_steps = step_limit(max_steps)
        self.render_mode = render_mode
        self.num_states = WIDTH * HEIGHT
        self.observation_space = spaces.Discrete(self.num_states)
        self.action_space = spaces.Discrete(4)
        self._pos: Cell = START
        self._t = 0

    def encode(self, x: int, y: int) -> int:
        """Observation index of the agent at (x, y)."""
        return y * WIDTH + x

    def decode(self, obs: int) -> tuple[int, int]:
        """Inverse of `encode`: (x, y)."""
        y, x = divmod(int(obs), WIDTH)
        return x, y

    @property
    def position(self) -> Cell:
        return self._pos

    def _obs(self) -> int:
        return self.encode(*self._pos)

    def _labels(self, prev: Cell, nxt: Cell) -> frozenset[str]:
        obj = OBJECTS.get(nxt)
        return frozenset({obj}) if obj else frozenset()

    def _reset_task(self, options: dict[str, Any]) -> dict[str, Any]:
        """Hook for variants that draw per-episode task parameters; returns extra info."""
        return {}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        self._pos, self._t = START, 0
        extra = self._reset_task(options or {})
        return self._obs(), self._info(frozenset(), **extra)

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        prev = self._pos
        self._pos = move(prev, int(action))
        labels = self._labels(prev, self._pos)
        self._t += 1
        truncated = self._t >= self.max_steps
        return self._obs(), 0.0, False, truncated, self._info(labels)

    def _cell_char(self, cell: Cell) -> str:
        return OBJECTS.get(cell, ".")

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        rows = []
        for y in reversed(range(HEIGHT)):
            row = ""
            for x in range(WIDTH):
                row += "@" if (x, y) == self._pos else self._cell_char((x, y))
                if x < WIDTH - 1:
                    row += "|" if (x, y, RIGHT) in FORBIDDEN else " "
            rows.append(row)
        return "\n".join(rows) + "\n"


class OfficeWorldMail(OfficeWorld):
    """OfficeWorld with a mailbox holding M items, M ~ U{mail_min, mail_max} (default U{1, 3}).

    Every label holds on *arrival* only (the step on which the agent enters the cell from a
    different cell), so that counting coffees and deliveries counts visits, not time spent:
    a blocked move on a coffee machine does not brew a second coffee.

    * ``e``: arrived at the mail cell and took one item (the mailbox held at least one);
    * ``x``: arrived at the mail cell and found the mailbox empty (nothing taken), which is how
      a reward machine, which does not know M, learns that all mail has been collected;
    * ``f``: arrived at a coffee machine (one coffee made);
    * ``g``: arrived at the office (one delivery);
    * ``a b c d n``: arrived at that cell.

    Exclusive.  Observation ``Discrete(108 * (mail_max + 1))`` with ``encode(x, y, mail) =
    (y * 12 + x) * (mail_max + 1) + mail``, where ``mail`` is the number of items still in the
    mailbox: the ground state is Markov without the machine.  ``reset(options={"mail": k})``
    fixes M.
    """

    propositions: ClassVar[tuple[str, ...]] = ("a", "b", "c", "d", "e", "f", "g", "n", "x")

    def __init__(
        self,
        mail_min: int = 1,
        mail_max: int = 3,
        max_steps: int = 1000,
        render_mode: str | None = None,
    ) -> None:
        if not 0 <= mail_min <= mail_max:
            raise ValueError("need 0 <= mail_min <= mail_max")
        super().__init__(max_steps=max_steps, render_mode=render_mode)
        self.mail_min, self.mail_max = mail_min, mail_max
        self.num_states = WIDTH * HEIGHT * (mail_max + 1)
        self.observation_space = spaces.Discrete(self.num_states)
        self._mail = mail_min

    def encode(self, x: int, y: int, mail: int = 0) -> int:  # type: ignore[override]
        """Observation index of the agent at (x, y) with ``mail`` items left in the mailbox."""
        return (y * WIDTH + x) * (self.mail_max + 1) + mail

    def decode(self, obs: int) -> tuple[int, int, int]:  # type: ignore[override]
        """Inverse of `encode`: (x, y, mail)."""
        cell, mail = divmod(int(obs), self.mail_max + 1)
        y, x = divmod(cell, WIDTH)
        return x, y, mail

    @property
    def mail_left(self) -> int:
        return self._mail

    def _obs(self) -> int:
        return self.encode(*self._pos, self._mail)

    def _reset_task(self, options: dict[str, Any]) -> dict[str, Any]:
        if "mail" in options:
            mail = int(options["mail"])
            if not 0 <= mail <= self.mail_max:
                raise ValueError(f"mail must lie in [0, {self.mail_max}], got {mail}")
        else:
            mail = int(self.np_random.integers(self.mail_min, self.mail_max + 1))
        self._mail = mail
        return {"mail": mail}

    def _labels(self, prev: Cell, nxt: Cell) -> frozenset[str]:
        if nxt == prev:
            return frozenset()
        if nxt == MAIL_CELL:
            if self._mail > 0:
                self._mail -= 1
                return frozenset({"e"})
            return frozenset({"x"})
        return super()._labels(prev, nxt)

    def _cell_char(self, cell: Cell) -> str:
        if cell == MAIL_CELL:
            return str(self._mail)
        return super()._cell_char(cell)
