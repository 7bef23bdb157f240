"""The algorithm registry: the one table of every algorithm name `cra train` knows.

Each entry says its family, its description (the wording `cra train --help`, the runner's
messages and docs/training.md use), the parameters that make it a variant of its family's
learner, and how it is built:

* tabular: variants of two learners (`QLearning`, `HierarchicalQ`) chosen by `TabularVariant`;
  `AlgorithmSpec.factory` builds the agent for a (machine, environment).
* deep: `DeepAlgo` holds the per-algorithm flags, including the SB3 learner (DQN for discrete
  actions, SAC or TD3 for Box actions); the trainers (`rl/deep/lockstep.py`, `rl/deep/train.py`)
  read them from here, and the runner (`experiments/run.py`) calls the trainers, so this module
  never imports the deep package (which imports it).

A tabular agent offers `begin(obs)`, `act(obs) -> action`, `learn(obs, action, next_obs,
labels, features, terminated, truncated) -> done`, `policy(rng)` (a greedy policy with
`reset(obs)`, `act(obs)`, `advance(labels, features)`), `stats()` and a `flux` attribute (reward
that entered learning so far).

Importing this module is cheap (no gymnasium, torch or the learners): `cra train --help` and
`cra check` build their parsers from it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from cra_lang.lang.diagnostics import did_you_mean
from cra_lang.rl.presets import TabularHyper

if TYPE_CHECKING:
    import numpy as np

    from cra_lang.machine.machine import Machine

Factory = Callable[["Machine", Any, TabularHyper, "np.random.Generator", int], Any]

TABULAR, DEEP = "tabular", "deep"
FAMILIES = (TABULAR, DEEP)
LEARNERS = ("dqn", "sac", "td3", "ppo")
"""The SB3 learner under a deep algorithm: DQN for discrete actions, SAC/TD3 for Box ones,
PPO (on-policy, no counterfactuals) for either."""


@dataclass(frozen=True)
class TabularVariant:
    """What makes a tabular algorithm: the learner, the machine it learns on, the shaping."""

    hierarchical: bool  # HierarchicalQ (options) instead of QLearning
    counterfactual: bool  # update every counterfactual configuration, not only the real one
    emulating: bool  # learn on the emulating reward machine (Theorem 5) instead of the CRA
    shaping: str | None  # "automated" (Algorithm 7), "rs-cra" / "rs-cra-longest" (6.3) or None


@dataclass(frozen=True)
class DeepAlgo:
    """What differs between the thesis's deep algorithms (all one SB3 DQN + the buffer).

    `counterfactuals`: "none" (real transition only), "states" (every machine state at the real
    counter values: CRM on the machine's states) or "configs" (every configuration of the
    reachable set: CDQN).  `scale` multiplies batch and buffer by the number of non-terminal
    machine states |U| (Algorithms 3, 4 line 1 and 15/20).  `beta` True uses the preset's β.
    `hierarchical`: HCRA-DQN/HRM-DQN's option layer (Algorithm 6).  `learner`: the SB3
    agent — "dqn" (discrete actions), "sac"/"td3" (continuous, Box actions) or "ppo"
    (either; on-policy, so `counterfactuals` is "none").
    """

    name: str
    counterfactuals: str
    scale: bool
    beta: bool
    shaping: bool = False
    hierarchical: bool = False
    learner: str = "dqn"

    @property
    def continuous(self) -> bool:
        """Whether the learner needs a Box action space (SAC, TD3)."""
        return self.learner in ("sac", "td3")

    @property
    def action_kinds(self) -> tuple[str, ...]:
        """The action spaces the learner acts in: "discrete" (Discrete), "box" (Box)."""
        return {"dqn": ("discrete",), "ppo": ("discrete", "box")}.get(self.learner, ("box",))

    @property
    def lockstep_actions(self) -> str | None:
        """The action kind the deep lockstep trainer runs this on: "discrete" (the DQN family),
        "box" (SAC and its counterfactual variants), None (TD3: the SB3 path only)."""
        return {"dqn": "discrete", "sac": "box"}.get(self.learner)  # TD3, PPO: SB3 path only


@dataclass(frozen=True)
class AlgorithmSpec:
    name: str
    description: str
    family: str = TABULAR
    variant: TabularVariant | DeepAlgo | None = None
    builder: Factory | None = None  # a custom tabular factory (`register`); else the variant's

    def factory(self, task: Machine, env: Any, hyper: TabularHyper, rng: np.random.Generator,
                total_steps: int) -> Any:
        """Build this tabular algorithm's agent for `task` in `env`."""
        if self.builder is not None:
            return self.builder(task, env, hyper, rng, total_steps)
        if not isinstance(self.variant, TabularVariant):
            raise TypeError(f"{self.name} is a {self.family} algorithm: the runner trains it "
                            f"with the family's trainer, not an agent factory")
        return build_tabular(self.variant, task, env, hyper, rng, total_steps)


class UnknownAlgorithm(KeyError):
    def __str__(self) -> str:  # KeyError quotes its message otherwise
        return str(self.args[0])


ALGORITHMS: dict[str, AlgorithmSpec] = {}


def register(spec: AlgorithmSpec) -> None:
    """Add an algorithm (or replace one)."""
    ALGORITHMS[spec.name] = spec


def names(family: str | None = None) -> list[str]:
    """The registered names (of one family), in table order."""
    return [n for n, s in ALGORITHMS.items() if family is None or s.family == family]


def get_algorithm(name: str) -> AlgorithmSpec:
    """The entry of a runnable algorithm; UnknownAlgorithm (with a did-you-mean) otherwise."""
    spec = ALGORITHMS.get(name)
    if spec is None:
        raise UnknownAlgorithm(f"unknown algorithm {name!r}{did_you_mean(name, list(ALGORITHMS))}"
                               f"; known: {', '.join(ALGORITHMS)}")
    return spec


THESIS_WORLDS = (("OfficeWorld", "thesis-officeworld"), ("LetterWorld", "thesis-letterworld"),
                 ("PuckWorld", None))
"""The thesis's worlds (cra_lang/envs), by the start of their id, and their tabular preset
(PuckWorld is deep only: its deep presets are Tables A.3/A.4)."""

DEFAULT_PRESET_RULE = {  # default_preset in words, for --help
    TABULAR: "thesis-officeworld on OfficeWorld*, thesis-letterworld on LetterWorld*, "
             "reward-machines on any other env",
    DEEP: "sb3-continuous for SAC/TD3; sb3-ppo when every deep algorithm is ppo; a4-dense "
          "when the spec's rewards use features, else a3-sparse",
}


@dataclass(frozen=True)
class PresetChoice:
    """The preset a run uses when none is named, and why, in words `cra train` prints."""

    name: str
    why: str


def _thesis_world(env_id: str) -> str | None:
    """The prefix in THESIS_WORLDS that `env_id` starts with (a `module:` prefix ignored)."""
    name = env_id.rpartition(":")[2]
    return next((prefix for prefix, _ in THESIS_WORLDS if name.startswith(prefix)), None)


def choose_preset(family: str, env_id: str, constant_rewards: bool,
                  continuous: bool = False, ppo: bool = False) -> PresetChoice:
    """The preset a run uses when none is named, with its reason (the one place this rule
    lives; `default_preset` and DEFAULT_PRESET_RULE say the same).

    Tabular: the thesis's tables on the thesis's worlds (A.2 for OfficeWorld, A.1 for
    LetterWorld).  Anywhere else the reward_machines values: A.1's learning rate 0.001 with ε
    decaying over half the budget is tuned for LetterWorld, and on FrozenLake (corner x3 then
    the goal, a 12-step task, 10 seeds) Q-learning under A.1 solved 3/10 in its 100,000 steps
    while under reward-machines it solved 10/10 by 5,000 (docs/training.md, "Presets").
    Deep: SB3's own SAC/TD3 defaults for continuous-action learners; SB3's PPO defaults when
    PPO is the only deep algorithm (`ppo`); else Table A.4 (dense) when the spec's rewards read
    features, else Table A.3 (sparse).
    """
    if family == TABULAR:
        world = _thesis_world(env_id)
        name = dict(THESIS_WORLDS).get(world) if world else None
        if name is not None:
            return PresetChoice(name, f"the thesis's values for {world}")
        return PresetChoice("reward-machines", f"{env_id} is not one of the thesis's worlds, "
                            f"where its tables were tuned")
    if family == DEEP:
        if continuous:
            return PresetChoice("sb3-continuous", "SB3's SAC/TD3 defaults for continuous "
                                "actions")
        if ppo:
            return PresetChoice("sb3-ppo", "SB3's PPO defaults")
        if constant_rewards:
            return PresetChoice("a3-sparse", "Table A.3: the spec's rewards are constants")
        return PresetChoice("a4-dense", "Table A.4: the spec's rewards read features")
    raise ValueError(f"no preset for family {family!r}")


def default_preset(family: str, env_id: str, constant_rewards: bool,
                   continuous: bool = False, ppo: bool = False) -> str:
    """The name of `choose_preset`'s preset."""
    return choose_preset(family, env_id, constant_rewards, continuous, ppo).name


# ------------------------------------------------------------------------ optional extras
# ------------------------------------------------------------------------ tabular builder
def build_tabular(variant: TabularVariant, task: Machine, env: Any, hyper: TabularHyper,
                  rng: np.random.Generator, total_steps: int) -> Any:
    """The tabular agent of `variant` for `task` in `env` (a Discrete observation space)."""
    from cra_lang.rl.shaping import learning_machine
    from cra_lang.rl.tabular.common import EpsilonSchedule
    from cra_lang.rl.tabular.hierarchical import HierarchicalQ, HParams
    from cra_lang.rl.tabular.qlearning import QLearning, QParams

    machine, pot = learning_machine(task, variant.emulating, variant.shaping,
                                    hyper.shaping_gamma or hyper.gamma, hyper.omega,
                                    hyper.trap_penalty, hyper.rm_horizon or task.horizon)
    eps = EpsilonSchedule(hyper.eps_start, hyper.eps_end,
                          int(hyper.eps_decay_fraction * total_steps))
    n_obs, n_act = int(env.observation_space.n), int(env.action_space.n)
    if variant.hierarchical:
        eager = (machine.horizon or task.horizon) if hyper.eager_options else None
        hp = HParams(hyper.gamma, hyper.lr, eps, hyper.q_init, hyper.r_plus, hyper.r_minus,
                     hyper.shaping_gamma, hyper.high_lr, bool(hyper.reject_options), eager)
        return HierarchicalQ(machine, n_obs, n_act, hp, rng, pot)
    qp = QParams(hyper.gamma, hyper.lr, eps, hyper.q_init, variant.counterfactual,
                 "reachable" if variant.emulating else "seen", machine.horizon or task.horizon,
                 hyper.shaping_gamma)
    return QLearning(machine, n_obs, n_act, qp, rng, pot)


# ------------------------------------------------------------------------ the table
def _deep(name: str, description: str, counterfactuals: str, scale: bool, beta: bool,
          **flags: Any) -> AlgorithmSpec:
    return AlgorithmSpec(name, description, DEEP,
                         DeepAlgo(name, counterfactuals, scale, beta, **flags))


def deep_variant(name: str) -> DeepAlgo:
    """The flags the deep trainer reads for `name` (ValueError for a non-deep name)."""
    spec = ALGORITHMS.get(name)
    if spec is None or not isinstance(spec.variant, DeepAlgo):
        raise ValueError(f"unknown deep algorithm {name!r} (known: {', '.join(names(DEEP))})")
    return spec.variant


def _tab(name: str, description: str, hierarchical: bool, counterfactual: bool,
         emulating: bool, shaping: str | None) -> AlgorithmSpec:
    return AlgorithmSpec(name, description, TABULAR,
                         TabularVariant(hierarchical, counterfactual, emulating, shaping))


for _spec in (
    #    name       description                                    hier.  cf.   emul.  shaping
    _tab("ql", "Q-learning on the product MDP (Algorithm 1)", False, False, False, None),
    _tab("cql", "counterfactual Q-learning over seen configurations (Algorithm 2)",
         False, True, False, None),
    _tab("crm", "counterfactual QL on the emulating reward machine (Theorem 5)",
         False, True, True, None),
    _tab("hcra", "options between configurations (Algorithm 5)", True, True, False, None),
    _tab("hrm", "HCRA on the emulating reward machine (Theorem 9)", True, True, True, None),
    _tab("ql+rs", "QL with automated shaping (Algorithm 7)", False, False, False, "automated"),
    _tab("cql+rs", "CQL with RS-CRA shaping (Section 6.3)", False, True, False, "rs-cra"),
    _tab("crm+rs", "CRM with automated shaping (Algorithm 7)", False, True, True, "automated"),
    _tab("hcra+rs", "HCRA with RS-CRA shaping of the policy over options",
         True, True, False, "rs-cra"),
    _tab("hrm+rs", "HRM with automated shaping of the policy over options",
         True, True, True, "automated"),
    _tab("cql+rs-longest", "CQL with RS-CRA shaping, longest-simple-path reading (6.3.1)",
         False, True, False, "rs-cra-longest"),
    _tab("hcra+rs-longest", "HCRA with RS-CRA shaping, longest-simple-path reading (6.3.1)",
         True, True, False, "rs-cra-longest"),
    _deep("dqn", "DQN on the product MDP (baseline)", "none", False, False),
    _deep("crm-dqn", "Algorithm 3: counterfactuals over machine states, batch and buffer × the "
          "number of states", "states", True, False),
    _deep("cdqn", "Algorithm 4: counterfactuals over configurations, β gradient steps",
          "configs", True, True),
    _deep("crm-dqn+rs", "CRM-DQN on the RS-CRA shaped reward", "states", True, False,
          shaping=True),
    _deep("cdqn+rs", "CDQN on the RS-CRA shaped reward (Section 6.4.2)", "configs", True, True,
          shaping=True),
    _deep("hcra-dqn", "Algorithm 6: options between configurations, one network per level",
          "configs", True, True, hierarchical=True),
    _deep("hrm-dqn", "HRM: options between machine states, CRM-style counterfactuals", "states",
          True, False, hierarchical=True),
    *(spec for learner, title in (("sac", "SAC"), ("td3", "TD3")) for spec in (
        _deep(learner, f"{title} on the product MDP (continuous actions, baseline)", "none",
              False, False, learner=learner),
        _deep(f"c-{learner}", f"counterfactual {title}: every reachable configuration's "
              f"experience in the buffer (Algorithm 4's rows)", "configs", False, False,
              learner=learner),
        _deep(f"crm-{learner}", f"CRM-{title}: counterfactuals over machine states (Algorithm "
              f"3's rows)", "states", False, False, learner=learner))),
    _deep("ppo", "PPO on the product MDP (Stable-Baselines3, on-policy, no counterfactuals; an "
          "outside reference)", "none", False, False, learner="ppo"),
):
    register(_spec)
