"""The algorithm registry: one name -> how to build an agent for a (machine, environment).

Tabular algorithms are variants of two learners (`qlearning.QLearning`,
`hierarchical.HierarchicalQ`) chosen by parameters.  Other families (deep RL, issue 6) plug in
with `register`; their names are reserved now so that users get a clear message instead of an
"unknown algorithm".

An agent offers `begin(obs)`, `act(obs) -> action`, `learn(obs, action, next_obs, labels,
features, terminated, truncated) -> done`, `policy(rng)` (a greedy policy with `reset(obs)`,
`act(obs)`, `advance(labels, features)`), `stats()` and a `flux` attribute (reward that entered
learning so far).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from cra_lang.machine.machine import Machine
from cra_lang.rl.presets import TabularHyper

Factory = Callable[[Machine, Any, TabularHyper, np.random.Generator, int], Any]


@dataclass(frozen=True)
class AlgorithmSpec:
    name: str
    description: str
    factory: Factory
    family: str = "tabular"


ALGORITHMS: dict[str, AlgorithmSpec] = {}
RESERVED: dict[str, str] = {
    name: "is not implemented: the counterfactual buffer works with SB3's continuous-action "
          "agents (tests/deep), but no continuous-action environment ships yet"
    for name in ("ddpg", "cddpg", "td3", "sac")
}

# Deep algorithms (cra_lang.rl.deep, issue 6) run Stable-Baselines3's own training loop, so the
# runner calls `cra_lang.rl.deep.dqn.train_deep` for them instead of an agent factory.
# Their names are listed here so that `cra train` knows them without importing torch.
DEEP_ALGORITHMS: dict[str, str] = {
    "dqn": "DQN on the product MDP (baseline)",
    "crm-dqn": "Algorithm 3: counterfactuals over machine states, batch/buffer × |U|",
    "cdqn": "Algorithm 4: counterfactuals over configurations, β gradient steps",
    "crm-dqn+rs": "CRM-DQN on the RS-CRA shaped reward",
    "cdqn+rs": "CDQN on the RS-CRA shaped reward (Section 6.4.2)",
    "hcra-dqn": "Algorithm 6: options between configurations, one network per level",
    "hrm-dqn": "HRM: options between machine states, CRM-style counterfactuals",
}


class UnknownAlgorithm(KeyError):
    def __str__(self) -> str:  # KeyError quotes its message otherwise
        return str(self.args[0])


def register(spec: AlgorithmSpec) -> None:
    """Add an algorithm (also replaces a reserved name)."""
    ALGORITHMS[spec.name] = spec
    RESERVED.pop(spec.name, None)


def _deep_factory(*_args: Any) -> Any:
    raise TypeError("deep algorithms are trained by cra_lang.rl.deep.dqn.train_deep")


def get_algorithm(name: str) -> AlgorithmSpec:
    if name in DEEP_ALGORITHMS:
        return AlgorithmSpec(name, DEEP_ALGORITHMS[name], _deep_factory, family="deep")
    if name in ALGORITHMS:
        return ALGORITHMS[name]
    if name in RESERVED:
        raise UnknownAlgorithm(f"algorithm {name!r} {RESERVED[name]}")
    raise UnknownAlgorithm(f"unknown algorithm {name!r}; known: "
                           f"{', '.join([*ALGORITHMS, *DEEP_ALGORITHMS])}")


def _tabular(name: str, description: str, *, hierarchical: bool, counterfactual: bool,
             emulating: bool, shaping: str | None) -> AlgorithmSpec:
    def factory(task: Machine, env: Any, hyper: TabularHyper, rng: np.random.Generator,
                total_steps: int) -> Any:
        from cra_lang.rl.shaping import emulating_machine, potential
        from cra_lang.rl.tabular.common import EpsilonSchedule
        from cra_lang.rl.tabular.hierarchical import HierarchicalQ, HParams
        from cra_lang.rl.tabular.qlearning import QLearning, QParams

        machine = emulating_machine(task, hyper.rm_horizon or task.horizon) if emulating else task
        pot = None
        if shaping is not None:
            machine, pot = potential(shaping, machine, hyper.shaping_gamma or hyper.gamma,
                                     hyper.omega, hyper.trap_penalty,
                                     hyper.rm_horizon or task.horizon)
        eps = EpsilonSchedule(hyper.eps_start, hyper.eps_end,
                              int(hyper.eps_decay_fraction * total_steps))
        n_obs, n_act = int(env.observation_space.n), int(env.action_space.n)
        if hierarchical:
            hp = HParams(hyper.gamma, hyper.lr, eps, hyper.q_init, hyper.r_plus, hyper.r_minus,
                         hyper.shaping_gamma)
            return HierarchicalQ(machine, n_obs, n_act, hp, rng, pot)
        qp = QParams(hyper.gamma, hyper.lr, eps, hyper.q_init, counterfactual,
                     "reachable" if emulating else "seen", machine.horizon or task.horizon,
                     hyper.shaping_gamma)
        return QLearning(machine, n_obs, n_act, qp, rng, pot)

    return AlgorithmSpec(name, description, factory)


for _spec in (
    _tabular("ql", "Q-learning on the product MDP (Algorithm 1)", hierarchical=False,
             counterfactual=False, emulating=False, shaping=None),
    _tabular("cql", "counterfactual Q-learning over seen configurations (Algorithm 2)",
             hierarchical=False, counterfactual=True, emulating=False, shaping=None),
    _tabular("crm", "counterfactual QL on the emulating reward machine (Theorem 5)",
             hierarchical=False, counterfactual=True, emulating=True, shaping=None),
    _tabular("hcra", "options between configurations (Algorithm 5)", hierarchical=True,
             counterfactual=True, emulating=False, shaping=None),
    _tabular("hrm", "HCRA on the emulating reward machine (Theorem 9)", hierarchical=True,
             counterfactual=True, emulating=True, shaping=None),
    _tabular("ql+rs", "QL with automated shaping (Algorithm 7)", hierarchical=False,
             counterfactual=False, emulating=False, shaping="automated"),
    _tabular("cql+rs", "CQL with RS-CRA shaping (Section 6.3)", hierarchical=False,
             counterfactual=True, emulating=False, shaping="rs-cra"),
    _tabular("crm+rs", "CRM with automated shaping (Algorithm 7)", hierarchical=False,
             counterfactual=True, emulating=True, shaping="automated"),
    _tabular("hcra+rs", "HCRA with RS-CRA shaping of the policy over options",
             hierarchical=True, counterfactual=True, emulating=False, shaping="rs-cra"),
    _tabular("hrm+rs", "HRM with automated shaping of the policy over options",
             hierarchical=True, counterfactual=True, emulating=True, shaping="automated"),
):
    register(_spec)
