"""Named hyperparameter sets: the thesis's (Appendix A.1, A.2) and reward_machines' defaults.

A preset maps each algorithm to its hyperparameters, so that one `cra train` call compares
algorithms each with its published setting.  The thesis gives γ, α, ε_start, ε_end, ω, r+, r−
but not the length of the linear ε decay nor the evaluation cadence; we decay over the first
half of training and say so in config.json (`eps_decay_fraction`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

TABULAR_ALGOS = ("ql", "cql", "crm", "hcra", "hrm", "ql+rs", "cql+rs", "crm+rs", "hcra+rs",
                 "hrm+rs")


@dataclass(frozen=True)
class Hyper:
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

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class Preset:
    name: str
    description: str
    steps: int
    eval_every: int
    eval_episodes: int
    algos: dict[str, Hyper]

    def hyper(self, algo: str) -> Hyper:
        try:
            return self.algos[algo]
        except KeyError:
            raise KeyError(f"preset {self.name!r} has no hyperparameters for {algo!r}") from None


def _thesis(lr_flat: float, lr_h: float) -> dict[str, Hyper]:
    base = Hyper(gamma=0.99, lr=lr_flat, eps_start=1.0, eps_end=0.01)
    hier = replace(base, lr=lr_h)
    return {
        "ql": base, "crm": base, "crm+rs": base, "cql": base, "ql+rs": base,
        "cql+rs": replace(base, gamma=1.0, omega=1.0),
        "hrm": hier, "hrm+rs": hier, "hcra": hier,
        "hcra+rs": replace(hier, gamma=1.0, omega=1.0),
    }


_RM = Hyper(gamma=0.9, lr=0.5, eps_start=0.1, eps_end=0.1, eps_decay_fraction=0.0, q_init=2.0,
            shaping_gamma=0.9)

PRESETS: dict[str, Preset] = {
    "thesis-letterworld": Preset(
        "thesis-letterworld", "Bester 2024, Table A.1 (LetterWorld)", 100_000, 1_000, 10,
        _thesis(0.001, 0.01)),
    "thesis-officeworld": Preset(
        "thesis-officeworld", "Bester 2024, Table A.2 (OfficeWorld), linear ε 1.0 -> 0.01",
        1_000_000, 10_000, 5, _thesis(0.0001, 0.0001)),
    "reward-machines": Preset(
        "reward-machines", "reward_machines tabular defaults: lr 0.5, ε 0.1, Q0 2.0, γ 0.9",
        100_000, 1_000, 5, dict.fromkeys(TABULAR_ALGOS, _RM)),
}


def get_preset(name: str) -> Preset:
    try:
        return PRESETS[name]
    except KeyError:
        raise KeyError(f"unknown preset {name!r}; known: {', '.join(PRESETS)}") from None
