"""LetterWorld (Bester 2024, Section 4.2.2, Figure 4.1): the context-free task A^N B C^N.

Default layout (the 3 x 7 corridor of the thesis author's reference code; y = 0 is the bottom
row, x grows to the right)::

    y=2   .  .  .  .  .  .  .
    y=1   .  A  .  @  .  C  .
    y=0   .  .  .  .  .  .  .
          0  1  2  3  4  5  6

The agent starts at ``@`` (3, 1).  The letter A at (1, 1) can be observed N times; on the N-th
observation it is replaced by B (at the same cell by default), which, like C at (5, 1), can be
observed any number of times.  N is drawn per episode from U{n_min, n_max} (default U{1, 3}, as
in the thesis experiments, Section 4.5.2) or from ``n_sampler``; ``reset(options={"n": k})``
fixes it.

Labels hold on *arrival* only: a letter is observed when the agent moves into its cell from a
different cell, as the thesis defines it ("each time the agent transitions into the
corresponding location").  Standing still (a move off the grid) observes nothing, so repeated
A's need a step out and a step back in.  The propositions are exclusive.

Observation: ``Discrete(width * height * 4)``, ``encode(x, y, letter) = (y * width + x) * 4 +
letter`` with letter 0 = none, 1 = A, 2 = B, 3 = C: the letter the cell shows *after* the step,
so on the N-th arrival at A the label is A and the observation already shows the B that replaced
it (that is how the agent can see the replacement).  Episodes truncate after ``max_steps`` (100)
steps, done by the environment itself (no TimeLimit wrapper is registered); they never
terminate, because success and failure are the reward machine's business.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

from cra_lang.envs.base import GRID_MOVES, LabelledEnv, step_limit

Cell = tuple[int, int]

NONE, LETTER_A, LETTER_B, LETTER_C = 0, 1, 2, 3
LETTERS: tuple[str, ...] = ("", "A", "B", "C")


class LetterWorld(LabelledEnv):
    """Grid world whose letter A turns into B after N observations; see the module docstring."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["ansi"], "render_fps": 4}
    propositions: ClassVar[tuple[str, ...]] = ("A", "B", "C")
    exclusive: ClassVar[bool] = True

    def __init__(
        self,
        width: int = 7,
        height: int = 3,
        start: Cell = (3, 1),
        a_cell: Cell = (1, 1),
        b_cell: Cell | None = None,
        c_cell: Cell = (5, 1),
        n_min: int = 1,
        n_max: int = 3,
        n_sampler: Callable[[np.random.Generator], int] | None = None,
        max_steps: int = 100,
        render_mode: str | None = None,
    ) -> None:
        b_cell = a_cell if b_cell is None else b_cell
        for name, cell in (("start", start), ("a_cell", a_cell), ("b_cell", b_cell),
                           ("c_cell", c_cell)):
            if not (0 <= cell[0] < width and 0 <= cell[1] < height):
                raise ValueError(f"{name} {cell} lies outside the {width} x {height} grid")
        if c_cell in (a_cell, b_cell):
            raise ValueError("C must have a cell of its own")
        if not 1 <= n_min <= n_max:
            raise ValueError("need 1 <= n_min <= n_max")
        if render_mode not in (None, "ansi"):
            raise ValueError(f"unsupported render_mode {render_mode!r}")
        self.width, self.height = width, height
        self.start, self.a_cell, self.b_cell, self.c_cell = start, a_cell, b_cell, c_cell
        self.n_min, self.n_max, self.n_sampler = n_min, n_max, n_sampler
        self.max_steps = step_limit(max_steps)
        self.render_mode = render_mode
        self.num_states = width * height * 4
        self.observation_space = spaces.Discrete(self.num_states)
        self.action_space = spaces.Discrete(4)
        self._pos: Cell = start
        self._n = n_min
        self._seen_a = 0
        self._t = 0

    # -- encoding -----------------------------------------------------------------------------
    def encode(self, x: int, y: int, letter: int) -> int:
        """Observation index of the agent at (x, y) over a cell showing ``letter`` (0-3)."""
        return (y * self.width + x) * 4 + letter

    def decode(self, obs: int) -> tuple[int, int, int]:
        """Inverse of `encode`: (x, y, letter)."""
        cell, letter = divmod(int(obs), 4)
        y, x = divmod(cell, self.width)
        return x, y, letter

    # -- state queries ------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """N of the current episode (how many times A can be observed)."""
        return self._n

    @property
    def position(self) -> Cell:
        return self._pos

    def letter_at(self, cell: Cell) -> int:
        """The letter ``cell`` shows now (A until it has been observed N times, then B)."""
        if cell == self.c_cell:
            return LETTER_C
        if self._seen_a < self._n:
            return LETTER_A if cell == self.a_cell else NONE
        return LETTER_B if cell == self.b_cell else NONE

    def _obs(self) -> int:
        return self.encode(*self._pos, self.letter_at(self._pos))

    # -- gymnasium API ------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        if "n" in options:
            n = int(options["n"])
        elif self.n_sampler is not None:
            n = int(self.n_sampler(self.np_random))
        else:
            n = int(self.np_random.integers(self.n_min, self.n_max + 1))
        if n < 1:
            raise ValueError(f"N must be at least 1, got {n}")
        self._n, self._seen_a, self._t, self._pos = n, 0, 0, self.start
        return self._obs(), self._info(frozenset(), n=n)

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        dx, dy = GRID_MOVES[int(action)]
        x, y = self._pos
        nxt = (min(max(x + dx, 0), self.width - 1), min(max(y + dy, 0), self.height - 1))
        labels: frozenset[str] = frozenset()
        if nxt != self._pos:
            letter = self.letter_at(nxt)
            if letter != NONE:
                labels = frozenset({LETTERS[letter]})
            if letter == LETTER_A:
                self._seen_a += 1
        self._pos = nxt
        self._t += 1
        truncated = self._t >= self.max_steps
        return self._obs(), 0.0, False, truncated, self._info(labels)

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        rows = []
        for y in reversed(range(self.height)):
            row = []
            for x in range(self.width):
                letter = LETTERS[self.letter_at((x, y))] or "."
                row.append("@" if (x, y) == self._pos else letter)
            rows.append(" ".join(row))
        return "\n".join(rows) + "\n"


class LetterWorldMarkov(LetterWorld):
    """LetterWorld whose observation makes the labelling a function of (s, a, s').

    In `LetterWorld` the observation is (cell, letter of the agent's own cell), so whether
    stepping into the A/B cell is labelled A or B depends on hidden state (how many A's were
    seen against the episode's N).  Counterfactual experience then credits impossible
    transitions to configurations (a B entry to <u0, 0>), which destabilises HCRA and RS-CRA
    (docs/results.md, Experiment 2).  Here the observation is cell * 2 + (A already replaced),
    from which the label of every move is determined.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.num_states = self.width * self.height * 2
        self.observation_space = spaces.Discrete(self.num_states)

    def _obs(self) -> int:
        x, y = self.position
        replaced = self.letter_at(self.a_cell) != LETTER_A
        return (y * self.width + x) * 2 + int(replaced)
