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
    """What the rows of one decision need, for K lanes: its start, its action, and the labels
    (and features) of the env steps its row runs through (`valid` marks them per lane)."""

    ground: np.ndarray  # (K, G) ground observation at the decision's start
    action: np.ndarray  # (K,) or (K, A)
    u: np.ndarray  # (K,) the real configuration at the decision's start
    c: np.ndarray  # (K, k)
    labels: np.ndarray  # (K, L) machine label indices
    valid: np.ndarray  # (K, L) the span's env steps (a prefix of each lane's row)
    features: dict[str, np.ndarray] | None  # name -> (K, L, ...) float64
    next_ground: np.ndarray  # (K, G) ground observation at the span's end
    ground_term: np.ndarray  # (K,) the ground env terminated at the span's end


class SpanRows:
    """Every source configuration of a decision run through its span (see the module doc).

    `gen` gives the sources (and the label table, the machine and the +RS potential); the run
    is one `Machine.step_batch` over K × N configurations per env step of the span.
    """

    def __init__(self, gen: BatchedRows, gamma: float):
        self.gen, self.gamma = gen, float(gamma)
        self.n = gen.n

    def __call__(self, span: Span) -> Rows:
        gen, m = self.gen, self.gen.machine
        su, sc = gen.sources(span.u, span.c)
        kk, n = su.shape
        nc = sc.shape[-1]
        cu = su.reshape(-1).copy()
        cc = sc.reshape(kk * n, nc).copy()
        ret = np.zeros(kk * n)
        disc = np.ones(kk * n)
        alive = np.ones(kk * n, dtype=bool)
        for i in range(span.labels.shape[1]):
            valid = span.valid[:, i]
            if not valid.any():  # valid steps are a prefix of every lane's span
                break
            feats = None if span.features is None else {
                name: np.repeat(v[:, i], n, axis=0) for name, v in span.features.items()}
            nu, ncc, r, term = m.step_batch(cu, cc, np.repeat(span.labels[:, i], n), feats)
            if gen.phi is not None:
                r = r + gen.phi.shaping(cu, cc, nu, ncc, self.gamma)
            go = np.repeat(valid, n) & alive
            ret += np.where(go, disc * r, 0.0)
            disc = np.where(go, disc * self.gamma, disc)
            cu = np.where(go, nu, cu)
            cc = np.where(go[:, None], ncc, cc)
            alive &= ~(go & term)
        terminal = ~alive | np.repeat(np.asarray(span.ground_term, dtype=bool), n)
        return Rows(su, sc, cu.reshape(kk, n), cc.reshape(kk, n, nc), ret.reshape(kk, n),
                    terminal.reshape(kk, n), discount=disc.reshape(kk, n))


class SpanWindow:
    """The last n decisions of K lanes (a ring of n slots), and the span of the oldest.

    Per decision: `open` (its start: ground observation, action, real configuration), one
    `record` per env step of its segment (labels, features, which lanes were still in their
    episode), `close` (the ground observation at its end, whether the episode ended in it and
    whether the ground env terminated).  `oldest` is then the span of decision d − n + 1.
    """

    def __init__(self, lanes: int, n_step: int, repeat: int, ground_dim: int, n_counters: int,
                 action_shape: tuple[int, ...] = (), action_dtype: Any = np.int64):
        k, n = lanes, n_step
        self.lanes, self.n, self.repeat = k, n, repeat
        self.labels = np.zeros((k, n, repeat), dtype=np.int64)
        self.valid = np.zeros((k, n, repeat), dtype=bool)
        # name -> (K, n, k, ...) float64, allocated at the first step that has features
        self.features: dict[str, np.ndarray] | None = None
        self.ground = np.zeros((k, n, ground_dim), dtype=np.float32)
        self.next_ground = np.zeros((k, n, ground_dim), dtype=np.float32)
        self.action = np.zeros((k, n, *action_shape), dtype=action_dtype)
        self.u = np.zeros((k, n), dtype=np.int64)
        self.c = np.zeros((k, n, n_counters), dtype=np.int64)
        self.ended = np.zeros((k, n), dtype=bool)
        self.ground_term = np.zeros((k, n), dtype=bool)
        self.count = 0  # decisions opened
        self._lane = np.arange(k)

    @property
    def slot(self) -> int:
        return (self.count - 1) % self.n

    def open(self, ground: np.ndarray, action: np.ndarray, u: np.ndarray, c: np.ndarray
             ) -> None:
        self.count += 1
        s = self.slot
        self.ground[:, s] = ground
        self.action[:, s] = action
        self.u[:, s], self.c[:, s] = u, c
        self.valid[:, s] = False
        self.ended[:, s] = False
        self.ground_term[:, s] = False

    def record(self, i: int, labels: np.ndarray, features: dict[str, np.ndarray] | None,
               live: np.ndarray) -> None:
        """Env step i of the open decision's segment, for the lanes still in their episode."""
        s = self.slot
        self.labels[:, s, i] = labels
        self.valid[:, s, i] = live
        if features is None:
            return
        if self.features is None:
            self.features = {name: np.zeros((self.lanes, self.n, self.repeat,
                                             *np.shape(v)[1:])) for name, v in features.items()}
        for name, v in features.items():
            self.features[name][:, s, i] = v

    def close(self, next_ground: np.ndarray, ended: np.ndarray, ground_term: np.ndarray
              ) -> None:
        s = self.slot
        self.next_ground[:, s] = next_ground
        self.ended[:, s] = ended
        self.ground_term[:, s] = ground_term

    def oldest(self) -> Span | None:
        """The span of decision count − n + 1 (None while fewer than n decisions were made)."""
        if self.count < self.n:
            return None
        order = (self.count - self.n + np.arange(self.n)) % self.n  # oldest first
        ended = self.ended[:, order]
        after_end = (np.cumsum(ended, axis=1) - ended) > 0  # decisions of the next episode
        valid = self.valid[:, order] & ~after_end[:, :, None]
        last = np.where(ended.any(axis=1), ended.argmax(axis=1), self.n - 1)
        lane, first = self._lane, order[0]
        last_slot = order[last]
        feats = None if self.features is None else {
            name: v[:, order].reshape(self.lanes, self.n * self.repeat, *v.shape[3:])
            for name, v in self.features.items()}
        return Span(self.ground[:, first], self.action[:, first], self.u[:, first],
                    self.c[:, first], self.labels[:, order].reshape(self.lanes, -1),
                    valid.reshape(self.lanes, -1), feats, self.next_ground[lane, last_slot],
                    self.ground_term[lane, last_slot] & ended[lane, last])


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
        self.rows = SpanRows(BatchedRows(algo, m, env.configs,
                                         tuple(env.unwrapped.propositions), hyper.gamma,
                                         hyper.omega), hyper.gamma)
        self.window = SpanWindow(1, hyper.n_step, hyper.action_repeat, self.g, m.num_counters,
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
        for i, (label, f) in enumerate(zip(labels, feats, strict=True)):
            win.record(i, np.array([label]), None if f is None else
                       {k: np.asarray(v, dtype=np.float64)[None] for k, v in f.items()}, live)
        ground_end = bool(done) and bool(info.get("ground_terminated", False))
        win.close(np.asarray(next_obs)[None, :self.g], np.array([bool(done)]),
                  np.array([ground_end]))
        span = win.oldest()
        if span is None:
            return None
        rows = self.rows(span)
        n = rows.src_u.shape[1]
        ground = np.broadcast_to(span.ground, (n, self.g))
        nxt = np.broadcast_to(span.next_ground, (n, self.g))
        x = np.concatenate([ground, env.machine_part(rows.src_u[0], rows.src_c[0])], axis=1)
        x_next = np.concatenate([nxt, env.machine_part(rows.dst_u[0], rows.dst_c[0])], axis=1)
        act = np.repeat(span.action, n, axis=0)
        return (x, act, rows.reward[0], x_next, rows.terminal[0], rows.discount[0])


__all__ = ["ActionRepeat", "Decisions", "Span", "SpanGenerator", "SpanRows", "SpanWindow",
           "decisions_for", "lever_refusal"]
