"""Named hyperparameter sets, one table for both families.

A preset maps each algorithm to its hyperparameters, so that one `cra train` call compares
algorithms each with its published setting:

* tabular (`TabularHyper`): the thesis's Tables A.1 and A.2 and the reward_machines defaults.
  The thesis gives γ, α, ε_start, ε_end, ω, r+, r− but not the length of the linear ε decay nor
  the evaluation cadence; we decay over the first half of training and say so in config.json
  (`eps_decay_fraction`).
* deep (`DeepHyper`, Stable-Baselines3 names): Tables A.3 (sparse) and A.4 (dense PuckWorld)
  list the same values; both are kept so a run says which table it follows.  Values the tables
  leave out are SB3 defaults (γ = 0.99, an MLP with two hidden layers of 64, ε from 1.0).
  `smoke` is for tests only: tiny budgets, faster learning.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any


# ------------------------------------------------------------------------ the schema
@dataclass(frozen=True)
class Param:
    """A hyperparameter's type and valid range: checks preset contents and `--set` values.

    `kind` is "int", "float", "ints" (a tuple of positive ints, written "64,64") or "choice"
    (one of the strings in `choices`).  Bounds are inclusive unless `low_open`; None means
    unbounded.  Floats must be finite.
    """

    name: str
    kind: str
    low: float | None = None
    high: float | None = None
    allow_none: bool = False
    doc: str = ""
    low_open: bool = False
    choices: tuple[str, ...] = ()

    def describe(self) -> str:
        """The valid values in words, e.g. 'a number in (0, 1]'."""
        if self.kind == "choice":
            return "one of " + ", ".join(self.choices)
        if self.kind == "ints":
            return "comma-separated positive integers"
        what = "an integer" if self.kind == "int" else "a number"
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        if self.low is not None or self.high is not None:
            what += f" in {'(' if self.low_open or self.low is None else '['}{lo}, {hi}"
            what += "]" if self.high is not None else ")"
        return what + (" or none" if self.allow_none else "")

    def parse(self, text: str) -> Any:
        """The value of `--set NAME=text`; ValueError (one line) when it is not valid."""
        if text.strip().lower() == "none" and self.allow_none:
            return None
        try:
            if self.kind == "choice":
                value: Any = text.strip()
            elif self.kind == "ints":
                value = tuple(int(x) for x in text.split(","))
            elif self.kind == "int":
                value = int(text)
            else:
                value = float(text)
        except ValueError:
            raise ValueError(f"{self.name}={text!r}: must be {self.describe()}") from None
        try:
            self.check(value)
        except ValueError:
            raise ValueError(f"{self.name}={text!r}: must be {self.describe()}") from None
        return value

    def check(self, value: Any) -> None:
        """ValueError unless `value` has this parameter's type and lies in its range."""
        if value is None:
            if not self.allow_none:
                raise ValueError(f"{self.name}=None: must be {self.describe()}")
            return
        if self.kind == "choice":
            if not isinstance(value, str) or value not in self.choices:
                raise ValueError(f"{self.name}={value!r}: must be {self.describe()}")
            return
        if self.kind == "ints":
            ok = isinstance(value, (list, tuple)) and len(value) > 0 and all(
                isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in value)
            if not ok:
                raise ValueError(f"{self.name}={value!r}: must be {self.describe()}")
            return
        numeric = (int,) if self.kind == "int" else (int, float)
        if isinstance(value, bool) or not isinstance(value, numeric) or not math.isfinite(value):
            raise ValueError(f"{self.name}={value!r}: must be {self.describe()}")
        below = self.low is not None and (value <= self.low if self.low_open
                                          else value < self.low)
        if below or (self.high is not None and value > self.high):
            raise ValueError(f"{self.name}={value!r}: must be {self.describe()}")


def _schema(*params: Param) -> dict[str, Param]:
    return {p.name: p for p in params}


def _unit(name: str, doc: str, **kw: Any) -> Param:
    return Param(name, "float", 0.0, 1.0, doc=doc, **kw)


TABULAR_SCHEMA: dict[str, Param] = _schema(
    _unit("gamma", "discount factor γ"),
    _unit("lr", "learning rate α", low_open=True),
    _unit("eps_start", "ε of ε-greedy at the start"),
    _unit("eps_end", "ε of ε-greedy after the decay"),
    _unit("eps_decay_fraction", "fraction of the budget over which ε decays linearly"),
    Param("q_init", "float", doc="initial Q value"),
    Param("omega", "float", 0.0, doc="RS-CRA potential scale ω"),
    Param("r_plus", "float", doc="option reward r+ on reaching the target configuration"),
    Param("r_minus", "float", doc="option reward r− on reaching another configuration"),
    _unit("shaping_gamma", "discount of the shaping potential (none: γ)", allow_none=True),
    Param("trap_penalty", "float", doc="RS-CRA trap-state reward p"),
    Param("rm_horizon", "int", 1, allow_none=True,
          doc="emulating-RM and potential horizon (none: the spec's horizon)"),
    _unit("high_lr", "HCRA/HRM: learning rate of the policy over options (none: lr)",
          low_open=True, allow_none=True),
    Param("reject_options", "int", 0, 1,
          doc="HCRA/HRM: 1 = options into rejecting terminals exist (every configuration "
              "change, Algorithm 5); 0 = none (reward_machines' HRM: falling off is no edge)"),
    Param("eager_options", "int", 0, 1,
          doc="HCRA/HRM: 1 = the options of every configuration reachable within the horizon "
              "exist and learn from the first step (reward_machines' HRM: every RM edge); "
              "0 = a configuration's options appear when it is first entered"),
    Param("q_dtype", "choice", choices=("float64", "float32"),
          doc="lockstep engine: the Q tables' float type (float32 halves their memory; "
              "curves differ from float64's; the process engine always uses float64)"),
)

# The largest action repeat k and n-step n: a decision's window holds n × k labels per seed
MAX_SEGMENT = 100

# The most greedy episodes one evaluation runs (`--eval-episodes` and `eval_episodes`): its
# arrays are allocated up front, so an absurd count would exhaust memory.
MAX_EVAL_EPISODES = 100_000

DEEP_SCHEMA: dict[str, Param] = _schema(
    Param("learning_starts", "int", 0, doc="env steps before the first gradient step"),
    _unit("learning_rate", "Adam learning rate", low_open=True),
    _unit("exploration_final_eps", "final ε"),
    _unit("exploration_fraction", "fraction of the budget over which ε decays"),
    Param("batch_size", "int", 1, doc="minibatch size (before scaling by the number of states)"),
    Param("buffer_size", "int", 1,
          doc="replay buffer size (before scaling by the number of states)"),
    Param("gradient_steps", "int", 1, doc="gradient steps per training call"),
    Param("target_update_interval", "int", 1, doc="env steps between target updates"),
    Param("train_freq", "int", 1, doc="env steps between training calls"),
    _unit("tau", "soft target update coefficient"),
    _unit("gamma", "discount factor γ"),
    Param("beta", "int", 1, doc="gradient steps multiplier β (CDQN, HCRA-DQN, +RS)"),
    Param("r_plus", "float", doc="option reward r+ on reaching the target configuration"),
    Param("r_minus", "float", doc="option reward r− on reaching another configuration"),
    Param("omega", "float", 0.0, doc="RS-CRA reward modifier ω"),
    Param("net_arch", "ints", doc="hidden layer sizes of the Q network"),
    Param("eval_every", "int", 1, doc="env steps between greedy evaluations"),
    Param("eval_episodes", "int", 1, MAX_EVAL_EPISODES, doc="greedy episodes per evaluation"),
    Param("obs_normalize", "choice", choices=("off", "box"),
          doc="ground observation scaling before the product encoding: off = raw; box = each "
              "dimension with finite Box bounds [low, high] mapped affinely to [-1, 1] "
              "(infinite or empty bounds, and Discrete spaces, left as they are); both deep "
              "trainers (rl/deep/normalize.py)"),
    Param("actor_rows", "choice", choices=("all", "real"),
          doc="the SAC learners' rows for the actor and entropy losses: all = every sampled "
              "row (SB3's); real = only rows of the configuration the agent was in, the "
              "critic still learning from every row (deep lockstep trainer only)"),
    Param("double_q", "int", 0, 1,
          doc="1 = Double DQN targets (the online network picks the next action, the target "
              "network values it); 0 = SB3 DQN's max over the target network (the DQN-family "
              "algorithms in the deep lockstep trainer only)"),
    Param("action_repeat", "int", 1, MAX_SEGMENT,
          doc="k: the agent decides every k env steps and holds its action, the machine steps "
              "on every env step, and one replay row covers the k-step segment (summed "
              "discounted reward, bootstrap discount γ^m); train_freq counts decisions, the "
              "other intervals env steps (docs/deep.md, \"Action repeat, n-step returns and "
              "counter encodings\")"),
    Param("n_step", "int", 1, MAX_SEGMENT,
          doc="n: a row's return runs over the next n decisions of its source configuration "
              "through the real trajectory's labels, bootstrapped with γ^(env steps) unless "
              "terminal (real and counterfactual rows; off-policy, as n-step DQN)"),
    Param("counter_encoding", "choice", choices=("scaled", "onehot", "thermometer"),
          doc="how counters reach the network: scaled = counter / its largest reachable "
              "magnitude (Appendix C); onehot / thermometer = one column per value of each "
              "counter's reachable range (bounded counters only)"),
    Param("ppo_rollout", "int", 2, doc="PPO: env steps per rollout (SB3's n_steps)"),
    Param("ppo_epochs", "int", 1, doc="PPO: optimisation epochs per rollout (SB3's n_epochs)"),
    _unit("gae_lambda", "PPO: GAE λ"),
    Param("clip_range", "float", 0.0, low_open=True, doc="PPO: policy clipping range ε"),
    Param("ent_coef", "float", 0.0, doc="PPO: entropy coefficient"),
)


PPO_FIELDS = ("ppo_rollout", "ppo_epochs", "gae_lambda", "clip_range", "ent_coef")
"""Deep fields only PPO reads: `--set` changes them for `--algo ppo` alone."""


def check_hyper(hyper: Any, schema: Mapping[str, Param]) -> None:
    """ValueError naming the first field of `hyper` outside its schema's type or range."""
    for name, param in schema.items():
        param.check(getattr(hyper, name))


@dataclass(frozen=True)
class TabularHyper:
    """What a tabular learner (QL/CQL/CRM/HCRA/HRM and +RS) is configured by."""

    gamma: float = 0.99
    lr: float = 0.1
    eps_start: float = 1.0
    eps_end: float = 0.01
    eps_decay_fraction: float = 0.5  # of the training budget; 0 = fixed ε_start
    q_init: float = 0.0
    omega: float = 1.0  # RS-CRA potential scale
    r_plus: float = 1.0
    r_minus: float = -1.0
    shaping_gamma: float | None = None  # None: the learning γ
    trap_penalty: float = -1.0  # RS-CRA trap-state reward p
    rm_horizon: int | None = None  # emulating-RM horizon (None: the spec's horizon)
    high_lr: float | None = None  # HCRA/HRM policy over options (None: lr)
    reject_options: int = 1  # HCRA/HRM: 1 options into rejecting terminals, 0 none
    eager_options: int = 0  # HCRA/HRM: 1 all reachable configurations' options from step 1
    q_dtype: str = "float64"  # lockstep engine: Q tables' float type (float64 or float32)

    def __post_init__(self) -> None:
        check_hyper(self, TABULAR_SCHEMA)

    def to_dict(self) -> dict[str, Any]:
        return _identity_dict(self, _LATER_FIELDS)


def _identity_dict(hyper: Any, later: dict[str, Any]) -> dict[str, Any]:
    """The fields, leaving out later additions at their defaults: an experiment written
    before they existed keeps its identity, so `--resume` still extends it."""
    d = asdict(hyper)
    for name, default in later.items():
        if d[name] == default:
            del d[name]
    return d


_LATER_FIELDS: dict[str, Any] = {"high_lr": None, "reject_options": 1, "eager_options": 0,
                                 "q_dtype": "float64"}


@dataclass(frozen=True)
class DeepHyper:
    """SB3 DQN arguments plus the thesis's modifiers (β, option rewards r±, shaping ω)."""

    name: str
    learning_starts: int = 1000
    learning_rate: float = 1e-4
    exploration_final_eps: float = 0.01
    exploration_fraction: float = 0.1
    batch_size: int = 32
    buffer_size: int = 1_000_000
    gradient_steps: int = 1
    target_update_interval: int = 10_000
    train_freq: int = 4
    tau: float = 1.0
    gamma: float = 0.99
    beta: int = 4  # "Gradient Steps Multiplier" for CDQN, HCRA-DQN and their +RS variants
    r_plus: float = 1.0  # option reward on reaching the option's target configuration
    r_minus: float = -1.0  # option reward on reaching any other configuration
    omega: float = 1.0  # RS-CRA reward modifier (potential scale)
    net_arch: tuple[int, ...] = (64, 64)
    eval_every: int = 5000  # env steps between greedy evaluations
    eval_episodes: int = 5
    # "off" (raw ground observations) or "box" (finite Box bounds mapped to [-1, 1]):
    # `cra_lang.rl.deep.normalize`, applied where ground observations enter either trainer
    obs_normalize: str = "off"
    # the SAC learners' actor/entropy rows: "all" (SB3's) or "real" (the agent's own
    # configuration's rows only; docs/deep.md, "c-SAC's actor on real rows")
    actor_rows: str = "all"
    double_q: int = 0  # 1: Double DQN targets (deep lockstep trainer, DQN family)
    # the learner levers of issue 29 (docs/deep.md, "Action repeat, n-step returns and counter
    # encodings"):
    # k env steps per decision, n decisions per return, and the counters' input columns
    action_repeat: int = 1
    n_step: int = 1
    counter_encoding: str = "scaled"  # "scaled", "onehot" or "thermometer"
    # PPO only (SB3's defaults): rollout length, epochs per rollout, GAE λ, clip ε, entropy
    ppo_rollout: int = 2048
    ppo_epochs: int = 10
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_hyper(self, DEEP_SCHEMA)

    def to_dict(self) -> dict[str, Any]:
        return _identity_dict(self, _LATER_DEEP_FIELDS)

    @property
    def segments(self) -> bool:
        """Whether a replay row spans more than one env step (action repeat or n-step)."""
        return self.action_repeat > 1 or self.n_step > 1

    def ppo_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for `stable_baselines3.PPO` (on-policy: no buffer, no ε)."""
        return {
            "learning_rate": self.learning_rate,
            "n_steps": self.ppo_rollout,
            "batch_size": self.batch_size,
            "n_epochs": self.ppo_epochs,
            "gamma": self.gamma,
            "gae_lambda": self.gae_lambda,
            "clip_range": self.clip_range,
            "ent_coef": self.ent_coef,
            "policy_kwargs": {"net_arch": list(self.net_arch)},
            **self.extra,
        }

    def continuous_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for SB3's SAC and TD3: the off-policy core, no ε, no hard target.

        ε-greedy and DQN's target-network interval do not apply (SAC explores by its entropy
        term, TD3 by action noise, both update targets softly by `tau`).
        """
        return {
            "learning_starts": self.learning_starts,
            "learning_rate": self.learning_rate,
            "batch_size": self.batch_size,
            "buffer_size": self.buffer_size,
            "gradient_steps": self.gradient_steps,
            "train_freq": self.train_freq,
            "tau": self.tau,
            "gamma": self.gamma,
            "policy_kwargs": {"net_arch": list(self.net_arch)},
            **self.extra,
        }

    def sb3_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for `stable_baselines3.DQN` (β and batch scaling applied later)."""
        return {
            "learning_starts": self.learning_starts,
            "learning_rate": self.learning_rate,
            "exploration_final_eps": self.exploration_final_eps,
            "exploration_fraction": self.exploration_fraction,
            "batch_size": self.batch_size,
            "buffer_size": self.buffer_size,
            "gradient_steps": self.gradient_steps,
            "target_update_interval": self.target_update_interval,
            "train_freq": self.train_freq,
            "tau": self.tau,
            "gamma": self.gamma,
            "policy_kwargs": {"net_arch": list(self.net_arch)},
            **self.extra,
        }


_LATER_DEEP_FIELDS: dict[str, Any] = {"obs_normalize": "off", "actor_rows": "all",
                                      "double_q": 0, "action_repeat": 1, "n_step": 1,
                                      "counter_encoding": "scaled", "ppo_rollout": 2048,
                                      "ppo_epochs": 10, "gae_lambda": 0.95, "clip_range": 0.2,
                                      "ent_coef": 0.0}
"""Deep fields added after experiments were written: left out of config.json at these values."""

LEVERS: dict[str, Any] = {"action_repeat": 1, "n_step": 1}
"""The segment levers and their off values: a run with both off is the one-step trainer."""

Hyper = TabularHyper | DeepHyper


@dataclass(frozen=True)
class Preset:
    """A named setting: budget, evaluation cadence and each algorithm's hyperparameters.

    `algos` names per-algorithm values; `default` applies to every other algorithm of the
    preset's family (so a preset need not repeat the registry's list of names).
    """

    name: str
    description: str
    family: str  # "tabular" or "deep"
    steps: int
    eval_every: int
    eval_episodes: int
    algos: Mapping[str, Hyper] = field(default_factory=dict)
    default: Hyper | None = None

    def hyper(self, algo: str) -> Hyper:
        h = self.algos.get(algo, self.default)
        if h is None:
            raise KeyError(f"preset {self.name!r} has no hyperparameters for {algo!r}")
        return h


def _thesis(lr_flat: float, lr_h: float) -> dict[str, TabularHyper]:
    base = TabularHyper(gamma=0.99, lr=lr_flat, eps_start=1.0, eps_end=0.01)
    hier = replace(base, lr=lr_h)
    return {
        "ql": base, "crm": base, "crm+rs": base, "cql": base, "ql+rs": base,
        "cql+rs": replace(base, gamma=1.0, omega=1.0),
        "hrm": hier, "hrm+rs": hier, "hcra": hier,
        "hcra+rs": replace(hier, gamma=1.0, omega=1.0),
        # the longest-path reading of RS-CRA (issue 15): the same settings as its +RS twin
        "cql+rs-longest": replace(base, gamma=1.0, omega=1.0),
        "hcra+rs-longest": replace(hier, gamma=1.0, omega=1.0),
    }


_RM = TabularHyper(gamma=0.9, lr=0.5, eps_start=0.1, eps_end=0.1, eps_decay_fraction=0.0,
                   q_init=2.0, shaping_gamma=0.9)
# reward_machines' tabular HRM (rl_agents/hrm/hrm.py, HierarchicalRMWrapper): an option per RM
# edge, all of them learning from the first step; no edge (so no option) for falling off the
# RM; option reward r_max = 1 / r_min = 0 (its command-line defaults); the controller's own
# learning rate hrm_lr = 0.1.  HCRA keeps Algorithm 5's reading (options of entered
# configurations, r− = −1, one α), which the thesis presets use for HRM too (Theorem 9).
_RM_HRM = replace(_RM, eager_options=1, reject_options=0, r_minus=0.0, high_lr=0.1)
A3_SPARSE = DeepHyper("a3-sparse")
A4_DENSE = DeepHyper("a4-dense")
# the issue-13 evidence (one seed): dense reward with a 10x faster target network and a 10x
# larger learning rate is the first setting under which CDQN completes PuckWorld episodes;
# docs/deep.md ("Searching for a PuckWorld setup that learns") has the search and its budget
PUCK_TUNED = DeepHyper("puck-tuned", learning_rate=1e-3, target_update_interval=1000)
# the best point of that search (CDQN, dense spec, 3 seeds x 30k steps, lockstep trainer): a 40x
# faster target network than A.4's; greedy success 0.07 [0.00, 0.10] at 30k (peak 0.10), so a
# setting that starts to complete the task, not one that solves it (docs/deep.md)
PUCK_SEARCH = DeepHyper("puck-search", learning_rate=1e-3, target_update_interval=250)
# the best point measured over the search's four rounds (docs/deep.md, "The fourth round"):
# puck-search + observation scaling + gamma 0.95; CDQN greedy success 0.21 [0.14, 0.28] at 100k
# steps over 10 seeds (0.11 with gamma 0.99) -- better, and still no solution
PUCK_BEST = DeepHyper("puck-best", learning_rate=1e-3, target_update_interval=250, gamma=0.95,
                      obs_normalize="box")
# issue 29: puck-best with the two learner levers that helped on their own and together
# (docs/deep.md, "What blocks PuckWorld"): each action held for 4 env steps (train_freq counts
# decisions, so a quarter of the gradient steps) and the counters as thermometer codes; CDQN's
# late mean greedy success 0.30 [0.27, 0.34] at 200k steps (3 seeds) against puck-best's 0.09.
# The option layer holds its actions itself and refuses action_repeat, so HCRA-DQN and
# HRM-DQN get the code without the repeat.
PUCK_K4 = replace(PUCK_BEST, name="puck-k4", action_repeat=4, counter_encoding="thermometer")
PUCK_K4_OPTIONS = replace(PUCK_K4, action_repeat=1)
SMOKE = DeepHyper("smoke", learning_starts=200, learning_rate=1e-3, exploration_fraction=0.3,
                  exploration_final_eps=0.05, buffer_size=50_000, target_update_interval=250,
                  train_freq=2, beta=2, eval_every=400, eval_episodes=10)
# SB3's own SAC/TD3 defaults (its documentation's argument defaults), for Box action spaces
SB3_CONTINUOUS = DeepHyper("sb3-continuous", learning_starts=100, learning_rate=3e-4,
                           batch_size=256, buffer_size=1_000_000, train_freq=1, tau=0.005,
                           net_arch=(256, 256), eval_every=5000, eval_episodes=5)
# SB3's own PPO defaults (its documentation's argument defaults: lr 3e-4, n_steps 2048, batch 64,
# 10 epochs, γ 0.99, GAE λ 0.95, clip 0.2, no entropy bonus, 64x64 policy and value MLPs)
SB3_PPO = DeepHyper("sb3-ppo", learning_rate=3e-4, batch_size=64, gamma=0.99, net_arch=(64, 64),
                    eval_every=5000, eval_episodes=5)


def _deep(hyper: DeepHyper, description: str, steps: int = 100_000) -> Preset:
    return Preset(hyper.name, description, "deep", steps, hyper.eval_every, hyper.eval_episodes,
                  default=hyper)


PRESETS: dict[str, Preset] = {p.name: p for p in (
    Preset("thesis-letterworld", "Bester 2024, Table A.1 (LetterWorld)", "tabular", 100_000,
           1_000, 10, _thesis(0.001, 0.01)),
    Preset("thesis-officeworld", "Bester 2024, Table A.2 (OfficeWorld), linear ε 1.0 -> 0.01",
           "tabular", 1_000_000, 10_000, 5, _thesis(0.0001, 0.0001)),
    Preset("reward-machines", "reward_machines tabular defaults: lr 0.5, ε 0.1, Q0 2.0, γ 0.9; "
           "HRM as its hrm.py", "tabular", 100_000, 1_000, 5,
           {"hrm": _RM_HRM, "hrm+rs": _RM_HRM}, default=_RM),
    _deep(A3_SPARSE, "Bester 2024, Table A.3 (sparse PuckWorld)"),
    _deep(A4_DENSE, "Bester 2024, Table A.4 (dense PuckWorld)"),
    _deep(PUCK_TUNED, "A.4 with target_update_interval 1000 and learning_rate 1e-3 "
          "(docs/deep.md: the PuckWorld search)"),
    _deep(PUCK_SEARCH, "A.4 with target_update_interval 250 and learning_rate 1e-3: the best "
          "point of the PuckWorld search (greedy success <= 0.1 within 30k steps, docs/deep.md)"),
    _deep(PUCK_BEST, "puck-search with obs_normalize box and gamma 0.95: the best point of the "
          "PuckWorld search's four rounds (greedy success 0.21 at 100k steps, 10 seeds; "
          "docs/deep.md)"),
    Preset(PUCK_K4.name, "puck-best with action_repeat 4 and counter_encoding thermometer: the "
           "best setting of issue 29's lever study (CDQN late mean greedy success 0.30 at 200k "
           "steps, 3 seeds; docs/deep.md); hcra-dqn and hrm-dqn without the repeat",
           "deep", 300_000, PUCK_K4.eval_every, PUCK_K4.eval_episodes,
           algos={"hcra-dqn": PUCK_K4_OPTIONS, "hrm-dqn": PUCK_K4_OPTIONS}, default=PUCK_K4),
    _deep(SMOKE, "tests only: tiny budgets, faster learning"),
    _deep(SB3_CONTINUOUS, "SB3's SAC/TD3 defaults (lr 3e-4, batch 256, tau 0.005, 256x256) "
          "for continuous actions"),
    _deep(SB3_PPO, "SB3's PPO defaults (lr 3e-4, rollout 2048, batch 64, 10 epochs, GAE 0.95, "
          "clip 0.2, 64x64) for --algo ppo"),
)}


class UnknownPreset(KeyError):
    def __str__(self) -> str:  # KeyError quotes its message otherwise
        return str(self.args[0])


def get_preset(name: str) -> Preset:
    """The preset `name`; UnknownPreset (with a did-you-mean) otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        from cra_lang.lang.diagnostics import did_you_mean

        raise UnknownPreset(f"unknown preset {name!r}{did_you_mean(name, PRESETS)}; known: "
                            f"{', '.join(PRESETS)}") from None


def schema(family: str) -> dict[str, Param]:
    """The hyperparameter schema of a family ("tabular" or "deep")."""
    return TABULAR_SCHEMA if family == "tabular" else DEEP_SCHEMA


def tunable(cls: type) -> list[str]:
    """The fields of a hyperparameter class that `--set` may change (all but name/extra)."""
    return [f.name for f in fields(cls) if f.name not in ("name", "extra")]


def deep_hyper(name: str, **overrides: Any) -> DeepHyper:
    """The deep hyperparameters of preset `name`, with field overrides."""
    preset = get_preset(name)
    hyper = preset.default
    if preset.family != "deep" or not isinstance(hyper, DeepHyper):
        raise ValueError(f"preset {name!r} is not a deep preset")
    return replace(hyper, **overrides) if overrides else hyper


__all__ = ["DEEP_SCHEMA", "LEVERS", "PPO_FIELDS", "PRESETS", "TABULAR_SCHEMA", "DeepHyper",
           "Hyper", "Param", "Preset", "TabularHyper", "UnknownPreset", "check_hyper",
           "deep_hyper", "get_preset", "schema", "tunable"]
