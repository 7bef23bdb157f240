"""Hyperparameter presets in Stable-Baselines3 names (Bester 2024, Appendix A.3 and A.4).

Tables A.3 (sparse) and A.4 (dense PuckWorld) list the same values; both are kept so a run says
which table it follows.  Values the tables leave out are SB3 defaults (γ = 0.99, an MLP with two
hidden layers of 64, ε from 1.0).  `smoke` is for tests only: tiny budgets, faster learning.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any


@dataclass(frozen=True)
class Preset:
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
    extra: dict[str, Any] = field(default_factory=dict)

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


A3_SPARSE = Preset("a3-sparse")
A4_DENSE = Preset("a4-dense")
SMOKE = Preset("smoke", learning_starts=200, learning_rate=1e-3, exploration_fraction=0.3,
               exploration_final_eps=0.05, buffer_size=50_000, target_update_interval=250,
               train_freq=2, beta=2, eval_every=400, eval_episodes=10)

PRESETS: dict[str, Preset] = {p.name: p for p in (A3_SPARSE, A4_DENSE, SMOKE)}


def get_preset(name: str, **overrides: Any) -> Preset:
    """A preset by name with field overrides; unknown names raise ValueError listing the known."""
    try:
        preset = PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown preset {name!r} (known: {', '.join(PRESETS)})") from None
    return replace(preset, **overrides) if overrides else preset


__all__ = ["A3_SPARSE", "A4_DENSE", "PRESETS", "SMOKE", "Preset", "get_preset"]
