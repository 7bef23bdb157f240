"""Batched labelled environments: many independent copies of one environment as numpy arrays.

The lockstep engine (`cra_lang.rl.tabular.lockstep`) steps S seeds at once; stepping S Python
environments one by one would cost as much as the learning it batches.  The classes here hold
the state of every lane (copy) in arrays and step them all in a few numpy operations.

Contract (`VectorLabelledEnv`):

* `reset(seeds=None, mask=None, options=None) -> obs (num_envs,)`: resets the lanes in `mask`
  (all when None).  Lane i reset with ``seeds[i]`` behaves exactly like the single
  environment's ``reset(seed=seeds[i])``; without a seed it continues that lane's own stream,
  like a single ``reset()``.  Lanes outside `mask` keep their state and observation.
* `step(actions, mask=None) -> (obs, labels, terminated, truncated)`: ``labels`` is an int64
  bitmask per lane over `propositions` (bit i set when ``propositions[i]`` holds), the batched
  form of ``info["labels"]``.  Lanes outside `mask` do not move.  There is no autoreset: the
  caller resets the lanes whose episode ended (the episode may also end because the reward
  machine reached a terminal state, which only the caller knows), which is gymnasium's
  SAME_STEP autoreset convention done by hand: the final observation is what `step` returned,
  the first observation of the next episode is what `reset(mask=...)` returns.
* `task`: the per-episode parameter each lane drew at its last reset (``info["n"]`` of
  LetterWorld, ``info["mail"]`` of OfficeWorldMail; -1 for environments without one).

Seeding: every lane owns a ``numpy.random.Generator`` made exactly as gymnasium's
``Env.reset(seed=)`` makes it (`gymnasium.utils.seeding.np_random`) and draws the episode's
parameter with the same call as the single environment, so lane i seeded with s reproduces the
single environment reset with s, draw for draw (tested step by step).  Generators of lanes reset
with a seed are built lazily (a seeded reset only needs its first draw, which is cached per
seed), so re-seeding thousands of evaluation lanes every evaluation stays cheap.

The four tabular environments have batched implementations (`VectorLetterWorld`,
`VectorLetterWorldMarkov`, `VectorOfficeWorld`, `VectorOfficeWorldMail`); any other
`LabelledEnv` with a Discrete observation space runs in `GenericVectorEnv`, which wraps one
ordinary environment per lane (slower, same results).  `make_vector_env` picks.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from cra_lang.envs.base import GRID_MOVES, LabelledEnv
from cra_lang.envs.letterworld import LETTER_A, LETTER_B, LETTER_C, NONE, LetterWorld
from cra_lang.envs.letterworld import LetterWorldMarkov as _SingleLetterWorldMarkov
from cra_lang.envs.officeworld import (
    HEIGHT,
    MAIL_CELL,
    OBJECTS,
    START,
    WIDTH,
    OfficeWorld,
    OfficeWorldMail,
    move,
)

Seeds = Sequence[int | None] | np.ndarray | None
BLOCK = 32  # episode parameters drawn ahead per lane


def label_mask(labels: frozenset[str], propositions: Sequence[str]) -> int:
    """The bitmask of a label set over `propositions` (unknown propositions are an error)."""
    mask = 0
    for p in labels:
        mask |= 1 << propositions.index(p)
    return mask


def mask_labels(mask: int, propositions: Sequence[str]) -> frozenset[str]:
    """Inverse of `label_mask`."""
    return frozenset(p for i, p in enumerate(propositions) if (int(mask) >> i) & 1)


class VectorLabelledEnv:
    """Common lane bookkeeping: per-lane generators, seeded resets, masks; see the module doc.

    Subclasses implement `_draw(gen, options)` (the per-episode parameter, drawn with the same
    calls as the single environment), `_reset_lanes(lanes, task)` and `_step(actions, lanes)`.
    """

    propositions: tuple[str, ...] = ()
    exclusive: bool = False
    terminates: bool = False  # whether `step` can report terminated (the batched envs never do)

    def __init__(self, template: LabelledEnv, num_envs: int):
        if num_envs < 1:
            raise ValueError("num_envs must be at least 1")
        self.template = template
        self.num_envs = int(num_envs)
        self.propositions = tuple(template.propositions)
        self.exclusive = bool(template.exclusive)
        self.n_obs = int(template.observation_space.n)
        self.n_actions = int(template.action_space.n)
        self.max_steps = int(getattr(template, "max_steps", 0) or 0)
        self._gens: list[np.random.Generator | None] = [None] * self.num_envs
        self._pending: list[int | None] = [None] * self.num_envs  # seed of a lazy generator
        self._first_draw: dict[int, int] = {}
        probe, _ = seeding.np_random(0)
        self._blockable = self._draw_block(probe, 1) is not None
        self._buf = np.zeros((self.num_envs, BLOCK if self._blockable else 0), dtype=np.int64)
        self._ptr = np.full(self.num_envs, BLOCK, dtype=np.int64)  # BLOCK: block used up
        self.obs = np.zeros(self.num_envs, dtype=np.int64)
        self.task = np.full(self.num_envs, -1, dtype=np.int64)
        # a lane's step count is the clock (steps of the batch) minus its `_t0`: an unmasked
        # step only advances the clock, and truncation is one comparison
        self._clock = 0
        self._t0 = np.zeros(self.num_envs, dtype=np.int64)
        self._false = np.zeros(self.num_envs, dtype=bool)  # `terminated`: never, shared
        self._false.setflags(write=False)

    @property
    def t(self) -> np.ndarray:
        """Steps each lane has taken since its last reset."""
        return self._clock - self._t0

    def _restart(self, lanes: np.ndarray) -> None:
        """The lanes' step counts start again from 0."""
        self._t0[lanes] = self._clock

    def _tick(self, mask: np.ndarray | None) -> None:
        """One step of the lanes in `mask` (all when None): lanes outside it do not age."""
        self._clock += 1
        if mask is not None:
            self._t0 += ~np.asarray(mask, dtype=bool)

    # -- per-lane random streams --------------------------------------------------------------
    def _draw(self, gen: np.random.Generator, options: dict[str, Any]) -> int:
        return -1

    def _lane_generator(self, i: int) -> np.random.Generator:
        """Lane i's generator, rebuilt (and advanced past its cached first draw) when lazy."""
        gen = self._gens[i]
        if gen is None:
            seed = self._pending[i]
            gen, _ = seeding.np_random(seed)
            if seed is not None:
                self._draw(gen, {})  # replay the draw the seeded reset took from the cache
            self._gens[i], self._pending[i] = gen, None
        return gen

    def _draw_block(self, gen: np.random.Generator, k: int) -> np.ndarray | None:
        """The next k draws of `_draw(gen, {})` in one call, or None when that is not exact."""
        return None

    def _buffered(self, lanes: np.ndarray) -> np.ndarray:
        """Next draws of the given lanes from their pre-drawn blocks (refilled as they run out).

        Exact: `gen.integers(lo, hi, size=k)` yields the same values as k scalar calls (the
        bit generator buffers its 32-bit halves itself), and nothing else draws from a lane's
        generator, so drawing ahead does not change the stream.
        """
        ptr = self._ptr[lanes]
        spent = ptr >= BLOCK
        if np.count_nonzero(spent):
            for i in lanes[spent].tolist():
                self._buf[i] = self._draw_block(self._lane_generator(i), BLOCK)
            ptr[spent] = 0
        out = self._buf.reshape(-1)[lanes * BLOCK + ptr]
        ptr += 1
        self._ptr[lanes] = ptr
        return out

    def _task_for(self, i: int, seed: int | None, options: dict[str, Any]) -> int:
        if seed is None:
            if not options and self._blockable:
                return int(self._buffered(np.array([i]))[0])
            return self._draw(self._lane_generator(i), options)
        seed = int(seed)
        self._ptr[i] = BLOCK  # a new stream: nothing pre-drawn from it yet
        if options:  # options may change what is drawn: draw for real, no cache
            self._gens[i], self._pending[i] = seeding.np_random(seed)[0], None
            return self._draw(self._gens[i], options)
        self._gens[i], self._pending[i] = None, seed
        value = self._first_draw.get(seed)
        if value is None:
            gen, _ = seeding.np_random(seed)
            value = self._draw(gen, {})
            self._first_draw[seed] = value
        return value

    # -- gymnasium-like API -------------------------------------------------------------------
    def reset(self, seeds: Seeds = None, mask: np.ndarray | None = None,
              options: dict[str, Any] | None = None) -> np.ndarray:
        """Reset the lanes in `mask` (all when None); see the module docstring."""
        lanes = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        if seeds is not None and len(seeds) != self.num_envs:
            raise ValueError(f"need one seed per lane ({self.num_envs}), got {len(seeds)}")
        options = options or {}
        if seeds is None and not options and self._blockable:
            task = self._buffered(lanes)
        else:
            task = np.array([self._task_for(int(i), None if seeds is None else seeds[i],
                                            options) for i in lanes.tolist()], dtype=np.int64)
        self.task[lanes] = task
        self._restart(lanes)
        self._reset_lanes(lanes, task)
        return self.obs.copy()

    def reset_lanes(self, lanes: np.ndarray) -> np.ndarray:
        """Reset the given lanes (distinct indices) without seeds or options, as
        ``reset(mask=...)`` does, and return just their new observations.

        The training loop's per-step autoreset: no mask to build or scan, no full copy.
        """
        if not self._blockable:
            mask = np.zeros(self.num_envs, dtype=bool)
            mask[lanes] = True
            return self.reset(mask=mask)[lanes]
        task = self._buffered(lanes)
        self.task[lanes] = task
        self._restart(lanes)
        self._reset_lanes(lanes, task)
        return self.obs[lanes]

    def step(self, actions: np.ndarray, mask: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Step the lanes in `mask` (all when None): (obs, label masks, terminated, truncated)."""
        actions = np.asarray(actions, dtype=np.int64)
        if mask is None:  # the training path: every lane, no copies beyond the observation
            labels = self._step(actions, None)
            self._tick(None)
            # t >= max_steps, i.e. t0 <= clock - max_steps
            trunc = self._t0 <= self._clock - self.max_steps if self.max_steps > 0 else \
                self._false
            return self.obs.copy(), labels, self._false, trunc
        lanes = np.flatnonzero(mask)
        out_labels = np.zeros(self.num_envs, dtype=np.int64)
        out_labels[lanes] = self._step(actions[lanes], lanes)
        self._tick(mask)
        truncated = np.zeros(self.num_envs, dtype=bool)
        if self.max_steps > 0:
            truncated[lanes] = self._t0[lanes] <= self._clock - self.max_steps
        return self.obs.copy(), out_labels, self._false, truncated

    def _reset_lanes(self, lanes: np.ndarray, task: np.ndarray) -> None:
        raise NotImplementedError

    def _step(self, actions: np.ndarray, lanes: np.ndarray | None) -> np.ndarray:
        raise NotImplementedError


def _grid_moves(width: int, height: int) -> np.ndarray:
    """[cell, action] -> next cell of an open grid (moves off the grid stay put)."""
    table = np.zeros((width * height, 4), dtype=np.int64)
    for y in range(height):
        for x in range(width):
            for a, (dx, dy) in GRID_MOVES.items():
                nx, ny = min(max(x + dx, 0), width - 1), min(max(y + dy, 0), height - 1)
                table[y * width + x, a] = ny * width + nx
    return table


class VectorLetterWorld(VectorLabelledEnv):
    """`LetterWorld` over a batch.

    Lane state: ``code4 = (cell * 2 + (A replaced)) * 4`` and ``left4`` (4 x the A observations
    left before the replacement).  Tables over ``code4 + action`` give the next code4 (before
    this step's replacement), 4 if the step observes A (else 0) and the label mask, so a step
    is four gathers and four array operations, none with a Python scalar (numpy takes those
    more slowly, which a batch of one seed pays on every step).
    """

    single_class: type[LetterWorld] = LetterWorld

    def __init__(self, num_envs: int, **kwargs: Any):
        env = self.single_class(**kwargs)
        super().__init__(env, num_envs)
        w = env.width
        moves = _grid_moves(w, env.height)
        cells = w * env.height
        a_cell = env.a_cell[1] * w + env.a_cell[0]
        b_cell = env.b_cell[1] * w + env.b_cell[0]
        c_cell = env.c_cell[1] * w + env.c_cell[0]
        self.start = env.start[1] * w + env.start[0]
        # letter shown by each cell before / after A is replaced
        shown = np.zeros((cells, 2), dtype=np.int64)
        shown[a_cell, 0] = LETTER_A
        shown[b_cell, 1] = LETTER_B
        shown[c_cell, :] = LETTER_C
        codes = np.arange(cells * 2)
        cell, replaced = codes // 2, codes % 2
        nxt = moves[cell]  # (codes, 4)
        letter = np.where(nxt != cell[:, None], shown[nxt, replaced[:, None]], NONE)
        letter_mask = np.array([0, 1 << 0, 1 << 1, 1 << 2], dtype=np.int64)
        self.next4 = ((nxt * 2 + replaced[:, None]) * 4).reshape(-1)  # [code4 + action]
        self.seen_a4 = np.where(letter == LETTER_A, 4, 0).reshape(-1)
        self.label_of = letter_mask[letter].reshape(-1)
        self.obs_of = self._observation(cell, replaced.astype(bool), shown)  # [code]
        self.obs_of4 = np.repeat(self.obs_of, 4)  # [code4]
        self.code4 = np.full(self.num_envs, self.start * 8, dtype=np.int64)
        self.left4 = np.full(self.num_envs, 4, dtype=np.int64)

    def _observation(self, cell: np.ndarray, replaced: np.ndarray,
                     shown: np.ndarray) -> np.ndarray:
        """Observation of each code: cell * 4 + the letter the agent's own cell shows."""
        return cell * 4 + shown[cell, replaced.astype(np.int64)]

    def _draw(self, gen: np.random.Generator, options: dict[str, Any]) -> int:
        env = self.template
        if "n" in options:
            n = int(options["n"])
        elif env.n_sampler is not None:
            n = int(env.n_sampler(gen))
        else:
            n = int(gen.integers(env.n_min, env.n_max + 1))
        if n < 1:
            raise ValueError(f"N must be at least 1, got {n}")
        return n

    def _draw_block(self, gen: np.random.Generator, k: int) -> np.ndarray | None:
        env = self.template
        if env.n_sampler is not None:
            return None  # an arbitrary callable: draw it episode by episode
        return gen.integers(env.n_min, env.n_max + 1, size=k).astype(np.int64)

    def _reset_lanes(self, lanes: np.ndarray, task: np.ndarray) -> None:
        self.code4[lanes] = self.start * 8
        self.left4[lanes] = task * 4
        self.obs[lanes] = self.obs_of[self.start * 2]

    def _step(self, actions: np.ndarray, lanes: np.ndarray | None) -> np.ndarray:
        if lanes is None:
            code4, left4 = self.code4, self.left4
        else:
            code4, left4 = self.code4[lanes], self.left4[lanes]
        key = code4 + actions
        a4 = self.seen_a4[key]
        # the N-th A turns into B now: A observed with one left (left4 == a4 == 4); left4 ==
        # a4 == 0 (A replaced already) adds a4 = 0, so the replaced bit (4) is added once
        hit4 = a4 * (left4 == a4)
        left4 = left4 - a4
        code4 = self.next4[key] + hit4
        if lanes is None:
            self.code4, self.left4 = code4, left4
            self.obs = self.obs_of4[code4]
        else:
            self.code4[lanes], self.left4[lanes] = code4, left4
            self.obs[lanes] = self.obs_of4[code4]
        return self.label_of[key]


class VectorLetterWorldMarkov(VectorLetterWorld):
    """`LetterWorldMarkov` over a batch: observation cell * 2 + (A already replaced)."""

    single_class = _SingleLetterWorldMarkov

    def _observation(self, cell: np.ndarray, replaced: np.ndarray,
                     shown: np.ndarray) -> np.ndarray:
        return cell * 2 + replaced.astype(np.int64)


class VectorOfficeWorld(VectorLabelledEnv):
    """`OfficeWorld` over a batch: labels hold while the agent stands on a cell."""

    single_class: type[OfficeWorld] = OfficeWorld

    def __init__(self, num_envs: int, **kwargs: Any):
        env = self.single_class(**kwargs)
        super().__init__(env, num_envs)
        cells = WIDTH * HEIGHT
        self.moves = np.zeros((cells, 4), dtype=np.int64)
        for y in range(HEIGHT):
            for x in range(WIDTH):
                for a in range(4):
                    nx, ny = move((x, y), a)
                    self.moves[y * WIDTH + x, a] = ny * WIDTH + nx
        self.cell_mask = np.zeros(cells, dtype=np.int64)
        for (x, y), obj in OBJECTS.items():
            self.cell_mask[y * WIDTH + x] = 1 << self.propositions.index(obj)
        self.start = START[1] * WIDTH + START[0]
        self.pos = np.full(self.num_envs, self.start, dtype=np.int64)

    def _reset_lanes(self, lanes: np.ndarray, task: np.ndarray) -> None:
        self.pos[lanes] = self.start
        self.obs[lanes] = self.start

    def _step(self, actions: np.ndarray, lanes: np.ndarray | None) -> np.ndarray:
        sel = slice(None) if lanes is None else lanes
        nxt = self.moves[self.pos[sel], actions]
        self.pos[sel] = nxt
        self.obs[sel] = nxt
        return self.cell_mask[nxt]


class VectorOfficeWorldMail(VectorOfficeWorld):
    """`OfficeWorldMail` over a batch: labels on arrival; the mailbox count is in the state."""

    single_class = OfficeWorldMail

    def __init__(self, num_envs: int, **kwargs: Any):
        super().__init__(num_envs, **kwargs)
        self.mail_cell = MAIL_CELL[1] * WIDTH + MAIL_CELL[0]
        self.radix = int(self.template.mail_max) + 1
        self.mail = np.zeros(self.num_envs, dtype=np.int64)
        self.bit_e = 1 << self.propositions.index("e")
        self.bit_x = 1 << self.propositions.index("x")

    def _draw(self, gen: np.random.Generator, options: dict[str, Any]) -> int:
        env = self.template
        if "mail" in options:
            mail = int(options["mail"])
            if not 0 <= mail <= env.mail_max:
                raise ValueError(f"mail must lie in [0, {env.mail_max}], got {mail}")
            return mail
        return int(gen.integers(env.mail_min, env.mail_max + 1))

    def _draw_block(self, gen: np.random.Generator, k: int) -> np.ndarray | None:
        env = self.template
        return gen.integers(env.mail_min, env.mail_max + 1, size=k).astype(np.int64)

    def _reset_lanes(self, lanes: np.ndarray, task: np.ndarray) -> None:
        self.pos[lanes] = self.start
        self.mail[lanes] = task
        self.obs[lanes] = self.start * self.radix + task

    def _step(self, actions: np.ndarray, lanes: np.ndarray | None) -> np.ndarray:
        sel = slice(None) if lanes is None else lanes
        pos, mail = self.pos[sel], self.mail[sel]
        nxt = self.moves[pos, actions]
        moved = nxt != pos
        at_mail = moved & (nxt == self.mail_cell)
        take = at_mail & (mail > 0)
        labels = np.where(moved, self.cell_mask[nxt], 0)
        labels = np.where(at_mail, np.where(take, self.bit_e, self.bit_x), labels)
        mail = mail - take
        self.pos[sel], self.mail[sel] = nxt, mail
        self.obs[sel] = nxt * self.radix + mail
        return labels


class GenericVectorEnv(VectorLabelledEnv):
    """Any Discrete-observation `LabelledEnv`, one ordinary instance per lane (slow, exact)."""

    terminates = True

    def __init__(self, make: Callable[[], LabelledEnv], num_envs: int):
        template = make()
        if not hasattr(template.observation_space, "n"):
            raise ValueError("the lockstep engine needs a Discrete observation space")
        super().__init__(template, num_envs)
        self.envs = [template] + [make() for _ in range(self.num_envs - 1)]
        self._seeds: list[int | None] = [None] * self.num_envs

    def reset(self, seeds: Seeds = None, mask: np.ndarray | None = None,
              options: dict[str, Any] | None = None) -> np.ndarray:
        lanes = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        for i in lanes.tolist():
            seed = None if seeds is None or seeds[i] is None else int(seeds[i])
            obs, info = self.envs[i].reset(seed=seed, options=options)
            self.obs[i] = int(obs)
            self.task[i] = int(info.get("n", info.get("mail", -1)))
        self._restart(lanes)
        return self.obs.copy()

    def reset_lanes(self, lanes: np.ndarray) -> np.ndarray:
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[lanes] = True
        return self.reset(mask=mask)[lanes]

    def step(self, actions: np.ndarray, mask: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        lanes = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        labels = np.zeros(self.num_envs, dtype=np.int64)
        term = np.zeros(self.num_envs, dtype=bool)
        trunc = np.zeros(self.num_envs, dtype=bool)
        for i in lanes.tolist():
            obs, _, te, tr, info = self.envs[i].step(int(actions[i]))
            self.obs[i] = int(obs)
            labels[i] = label_mask(info["labels"], self.propositions)
            term[i], trunc[i] = bool(te), bool(tr)
        self._tick(mask)
        return self.obs.copy(), labels, term, trunc


BATCHED: dict[type, type[VectorLabelledEnv]] = {
    LetterWorld: VectorLetterWorld,
    _SingleLetterWorldMarkov: VectorLetterWorldMarkov,
    OfficeWorld: VectorOfficeWorld,
    OfficeWorldMail: VectorOfficeWorldMail,
}


def make_vector_env(env_id: str, env_kwargs: dict[str, Any] | None, num_envs: int, *,
                    batched: bool = True) -> VectorLabelledEnv:
    """`num_envs` lanes of `gym.make(env_id, **env_kwargs)`: batched when one exists (and
    `batched`), else `GenericVectorEnv` over ordinary instances."""
    import gymnasium as gym

    import cra_lang.envs  # noqa: F401  (registers the ids)

    kwargs = dict(env_kwargs or {})

    def make() -> LabelledEnv:
        return gym.make(env_id, **kwargs).unwrapped

    probe = make()
    cls = BATCHED.get(type(probe)) if batched else None
    if cls is not None:
        return cls(num_envs, **kwargs)
    if not isinstance(probe, LabelledEnv):
        raise ValueError(f"{env_id} is not a LabelledEnv (it reports no labels)")
    return GenericVectorEnv(make, num_envs)


__all__ = [
    "BATCHED",
    "GenericVectorEnv",
    "VectorLabelledEnv",
    "VectorLetterWorld",
    "VectorLetterWorldMarkov",
    "VectorOfficeWorld",
    "VectorOfficeWorldMail",
    "label_mask",
    "make_vector_env",
]
