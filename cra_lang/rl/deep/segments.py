"""Action repeat and n-step returns: replay rows that span several env steps (issue 29).

Both deep trainers share this module, so a row means the same in either:

* **Decisions.**  With action repeat k the agent decides every k env steps and holds its
  action; the machine steps on every env step.  A decision's *segment* is its env steps: k, or
  fewer when the episode ends inside it (the machine or the ground env terminates, or the
  ground env truncates).  The next episode starts with the next decision, as SB3's vec env
  resets a frame-skipping wrapper.
* **Spans.**  With n-step returns a row of decision j spans the segments of decisions
  j, …, j + n − 1, cut after the segment in which the episode ended.  Its source
  configurations are the row generator's at decision j (`rows.BatchedRows.sources`: CDQN every
  live reachable configuration, CRM-DQN every live state at the real counters, DQN the real
  one); each is run through the span's labels (and features): reward Σᵢ γⁱ rᵢ until the
  configuration terminates, the configuration after the span, terminal if it terminated
  inside the span or the ground env terminated at the span's end (`CRAEnv`: every row of that
  step terminal), and the bootstrap discount γ^m, m the env steps it ran.  +RS adds
  γΦ(x′) − Φ(x) on every env step, so a span's shaping telescopes to γ^m Φ(x_m) − Φ(x_0).
  The action stored is decision j's; the ground observations are those at decision j's start
  and at the span's end.
* **Off-policy bias.**  A span's continuation follows the actions the behaviour policy took
  after decision j (for a counterfactual configuration, actions chosen for the *real* one), so
  its return is not that of the greedy policy: the bias n-step DQN has (Hessel et al. 2018),
  here also for configurations whose own policy would have acted differently.  n = 1 has none.
* **Delay.**  A row of decision j is complete n − 1 decisions later (or when its episode
  ends), so at decision d ≥ n every lane emits exactly the row set of decision d − n + 1:
  replays stay one slot per decision for every lane (`SpanWindow`).  The last n − 1 decisions
  of a run are never stored, and nothing is stored before decision n.
* **The schedule** (`Decisions`): budgets and intervals are given in env steps and counted on
  a clock of k env steps per decision — a budget of S env steps is ⌈S / k⌉ decisions,
  `learning_starts`, `target_update_interval` and `eval_every` are ⌈T / k⌉ decisions (exact
  when k divides them), ε decays over `exploration_fraction` of the decisions, and
  `train_freq` counts *decisions*, SB3's convention for frame skipping (one training call per
  `train_freq` agent steps), so action repeat divides the gradient steps per env step by k.
  A seed whose episode ends m < k steps into a segment takes only m env steps in that slot, so
  its true env steps trail the clock by at most k − 1 per episode.

At k = 1 and n = 1 neither trainer uses this module: their one-step code paths are untouched
(tests/rl/deep/test_levers_pinned.py pins them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from cra_lang.rl.deep.env import Decoder
from cra_lang.rl.deep.rows import BatchedRows, Rows
from cra_lang.rl.presets import DeepHyper
from cra_lang.rl.product import CRAEnv
from cra_lang.rl.registry import DeepAlgo


# ------------------------------------------------------------------------ who has them
def lever_refusal(algo: DeepAlgo, hyper: DeepHyper) -> str | None:
    """Why `algo` cannot run with `hyper`'s action repeat / n-step (None: it can).

    The flat DQN family has both, in both trainers.  The option layer (HCRA-DQN, HRM-DQN) has
    neither: its rows and SMDP transitions are per env step, and an option already holds the
    low-level policy for many steps.  SAC and TD3 have neither (not implemented), and PPO only
    action repeat would fit (its returns are GAE's): refused too.
    """
    if not hyper.segments:
        return None
    what = "action_repeat and n_step are for dqn, crm-dqn, cdqn and their +rs variants"
    if algo.hierarchical:
        return (f"{what}: {algo.name}'s option layer learns from per-env-step rows and SMDP "
                f"transitions, and an option already holds the low-level policy for many steps")
    if algo.learner != "dqn":
        return f"{what} (not implemented for {algo.learner.upper()})"
    return None


# ------------------------------------------------------------------------ the schedule
def decisions_for(env_steps: int, repeat: int) -> int:
    """⌈env_steps / repeat⌉: an interval or budget in env steps, counted in decisions."""
    return max(0, math.ceil(int(env_steps) / int(repeat)))


@dataclass(frozen=True)
class Decisions:
    """A run's schedule on the decision clock (see the module doc); k = 1 is the env clock."""

    repeat: int
    n_step: int
    total: int  # decisions in the budget
    learning_starts: int
    target_update_interval: int
    train_freq: int  # decisions, as SB3 counts agent steps
    eval_every: int

    @classmethod
    def of(cls, hyper: DeepHyper, steps: int, eval_every: int | None = None) -> Decisions:
        k = hyper.action_repeat
        return cls(k, hyper.n_step, max(1, decisions_for(steps, k)),
                   decisions_for(hyper.learning_starts, k),
                   max(1, decisions_for(hyper.target_update_interval, k)), hyper.train_freq,
                   max(1, decisions_for(hyper.eval_every if eval_every is None else eval_every,
                                        k)))

    def env_steps(self, d: int) -> int:
        """The clock after decision d: k env steps per decision."""
        return self.repeat * d


# ------------------------------------------------------------------------ spans
@dataclass(frozen=True)
class Span:
    """The stored form of one decision's rows, for K lanes: its ground observations (at the
    decision's start and at the span's end), its action, and the rows (with discounts)."""

    ground: np.ndarray  # (K, G)
    action: np.ndarray  # (K,) or (K, A)
    next_ground: np.ndarray  # (K, G)
    rows: Rows


class SpanWindow:
    """The open spans of K lanes' last n decisions, run forward one env step at a time.

    A ring of n slots, one per decision not yet stored.  `open` starts decision d in slot
    d mod n: its ground observation and action, and its sources (`gen.sources` of the real
    configuration) as the slot's running configurations.  `record` is one env step of the
    decision's segment: every running slot's configurations take it together, one
    `Machine.step_batch` over K × n × N (reward γⁱ-discounted into the slot's return until a
    configuration terminates).  `close` ends the decision: the running slots' span end moves
    to this observation, and a lane whose episode ended stops all its slots (a ground
    termination makes their rows terminal).  `oldest` is then decision d − n + 1's `Span`.
    """

    def __init__(self, gen: BatchedRows, gamma: float, lanes: int, n_step: int,
                 ground_dim: int, action_shape: tuple[int, ...] = (),
                 action_dtype: Any = np.int64):
        k, n, rows, nc = lanes, n_step, gen.n, gen.machine.num_counters
        self.gen, self.gamma, self.lanes, self.n, self.rows = gen, float(gamma), k, n, rows
        self.ground = np.zeros((k, n, ground_dim), dtype=np.float32)
        self.next_ground = np.zeros((k, n, ground_dim), dtype=np.float32)
        self.action = np.zeros((k, n, *action_shape), dtype=action_dtype)
        self.src_u = np.zeros((k, n, rows), dtype=np.int64)
        self.src_c = np.zeros((k, n, rows, nc), dtype=np.int64)
        self.u = np.zeros((k * n * rows,), dtype=np.int64)  # running configurations, flat
        self.c = np.zeros((k * n * rows, nc), dtype=np.int64)
        self.ret = np.zeros(k * n * rows)
        self.disc = np.ones(k * n * rows)
        self.alive = np.ones(k * n * rows, dtype=bool)  # not yet terminal
        self.running = np.zeros((k, n), dtype=bool)  # the slot's span still takes env steps
        self.ground_end = np.zeros((k, n), dtype=bool)  # its span ended by a ground termination
        self.count = 0  # decisions opened

    def _flat(self, slot: int) -> np.ndarray:
        """Flat indices of one slot's K × N rows."""
        k, n, r = self.lanes, self.n, self.rows
        return (np.arange(k)[:, None] * n * r + slot * r + np.arange(r)).reshape(-1)

    def open(self, ground: np.ndarray, action: np.ndarray, u: np.ndarray, c: np.ndarray
             ) -> None:
        s = self.count % self.n
        self.count += 1
        su, sc = self.gen.sources(u, c)
        self.ground[:, s], self.action[:, s] = ground, action
        self.src_u[:, s], self.src_c[:, s] = su, sc
        at = self._flat(s)
        self.u[at], self.c[at] = su.reshape(-1), sc.reshape(at.size, -1)
        self.ret[at], self.disc[at], self.alive[at] = 0.0, 1.0, True
        self.running[:, s], self.ground_end[:, s] = True, False

    def record(self, labels: np.ndarray, features: dict[str, np.ndarray] | None,
               live: np.ndarray) -> None:
        """One env step of the open decision: `labels` (K,), `features` {name: (K, ...)},
        `live` (K,) the lanes whose episode had not ended before this step."""
        m, per_lane = self.gen.machine, self.n * self.rows
        lab = np.repeat(labels, per_lane)
        feats = None if features is None else {
            name: np.repeat(v, per_lane, axis=0) for name, v in features.items()}
        nu, nc, r, term = m.step_batch(self.u, self.c, lab, feats)
        if self.gen.phi is not None:
            r = r + self.gen.phi.shaping(self.u, self.c, nu, nc, self.gamma)
        go = np.repeat(self.running & live[:, None], self.rows) & self.alive
        self.ret += np.where(go, self.disc * r, 0.0)
        self.disc = np.where(go, self.disc * self.gamma, self.disc)
        self.u = np.where(go, nu, self.u)
        self.c = np.where(go[:, None], nc, self.c)
        self.alive &= ~(go & term)

    def close(self, next_ground: np.ndarray, ended: np.ndarray, ground_term: np.ndarray
              ) -> None:
        """The decision's end: `next_ground` (K, G) each lane's observation at its segment's
        end, `ended` (K,) its episode ended in the segment, `ground_term` (K,) by a ground
        termination."""
        run = self.running
        self.next_ground[run] = np.broadcast_to(next_ground[:, None], self.next_ground.shape)[run]
        self.ground_end |= run & np.asarray(ground_term, dtype=bool)[:, None]
        self.running &= ~np.asarray(ended, dtype=bool)[:, None]

    def oldest(self) -> Span | None:
        """Decision count − n + 1's rows (None while fewer than n decisions were made)."""
        if self.count < self.n:
            return None
        s = self.count % self.n  # the slot the next decision reuses
        at = self._flat(s)
        k, r, nc = self.lanes, self.rows, self.c.shape[1]
        terminal = ~self.alive[at] | np.repeat(self.ground_end[:, s], r)
        rows = Rows(self.src_u[:, s], self.src_c[:, s], self.u[at].reshape(k, r),
                    self.c[at].reshape(k, r, nc), self.ret[at].reshape(k, r),
                    terminal.reshape(k, r), discount=self.disc[at].reshape(k, r))
        return Span(self.ground[:, s], self.action[:, s], self.next_ground[:, s], rows)


# ------------------------------------------------------------------------ the SB3 path
class ActionRepeat(gym.Wrapper):
    """The SB3 path's decisions: each action held for `repeat` steps of the product env.

    A step returns the observation after the segment, Σᵢ γⁱ rᵢ of the real configuration (what
    SB3 logs; rows come from `SpanGenerator`), and the last env step's flags and info, plus
    the segment's machine labels (`segment_labels`) and reward features (`segment_features`,
    copied; None where the machine reads none).  It stops early when the episode ends.
    """

    def __init__(self, env: CRAEnv, repeat: int, gamma: float):
        super().__init__(env)
        self.product, self.repeat, self.gamma = env, int(repeat), float(gamma)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        labels: list[int] = []
        feats: list[dict[str, np.ndarray] | None] = []
        total, disc = 0.0, 1.0
        for _ in range(self.repeat):
            obs, r, term, trunc, info = self.product.step(action)
            labels.append(int(info["label"]))
            f = self.product.step_features(info)
            feats.append(None if f is None else
                         {k: np.array(v, dtype=np.float64) for k, v in f.items()})
            total += disc * r
            disc *= self.gamma
            if term or trunc:
                break
        info["segment_labels"], info["segment_features"] = labels, feats
        return obs, total, term, trunc, info


class SpanGenerator:
    """The SB3 buffer's rows with action repeat or n-step returns: one env's `SpanWindow`
    and `SpanRows`, fed one decision per `CounterfactualReplayBuffer.add`.

    `decision` takes SB3's (obs, action, next obs, done, info) of one decision (its info from
    `ActionRepeat`, or a plain product env's for k = 1) and returns the encoded rows of
    decision d − n + 1 with their discounts, or None before the n-th decision.  The real
    configuration at a decision's start is read back from its product observation.
    """

    spans = True  # the buffer's marker: rows carry their own discount, decisions are delayed

    def __init__(self, algo: DeepAlgo, env: CRAEnv, hyper: DeepHyper):
        m = env.machine
        self.env, self.decode = env, Decoder.of(env)
        self.g = env.obs_dim - env.machine_part(np.zeros(1, np.int64),
                                                np.zeros((1, m.num_counters))).shape[1]
        gen = BatchedRows(algo, m, env.configs, tuple(env.unwrapped.propositions),
                          hyper.gamma, hyper.omega)
        self.window = SpanWindow(gen, hyper.gamma, 1, hyper.n_step, self.g,
                                 action_shape=np.shape(env.action_space.sample()),
                                 action_dtype=env.action_space.dtype or np.int64)

    def decision(self, obs: np.ndarray, action: np.ndarray, next_obs: np.ndarray, done: bool,
                 info: dict[str, Any]) -> tuple[np.ndarray, ...] | None:
        env, win = self.env, self.window
        u, c = self.decode(obs)
        win.open(np.asarray(obs)[None, :self.g], np.asarray(action).reshape(
            win.action.shape[2:]), u, c)
        labels = info.get("segment_labels", [info["label"]])
        feats = info.get("segment_features", [env.step_features(info)])
        live = np.ones(1, dtype=bool)
        for label, f in zip(labels, feats, strict=True):
            win.record(np.array([label]), None if f is None else
                       {k: np.asarray(v, dtype=np.float64)[None] for k, v in f.items()}, live)
        ground_end = bool(done) and bool(info.get("ground_terminated", False))
        win.close(np.asarray(next_obs)[None, :self.g], np.array([bool(done)]),
                  np.array([ground_end]))
        span = win.oldest()
        if span is None:
            return None
        rows = span.rows
        n = rows.src_u.shape[1]
        ground = np.broadcast_to(span.ground, (n, self.g))
        nxt = np.broadcast_to(span.next_ground, (n, self.g))
        x = np.concatenate([ground, env.machine_part(rows.src_u[0], rows.src_c[0])], axis=1)
        x_next = np.concatenate([nxt, env.machine_part(rows.dst_u[0], rows.dst_c[0])], axis=1)
        act = np.repeat(span.action, n, axis=0)
        return (x, act, rows.reward[0], x_next, rows.terminal[0], rows.discount[0])


__all__ = ["ActionRepeat", "Decisions", "Span", "SpanGenerator", "SpanWindow",
           "decisions_for", "lever_refusal"]
