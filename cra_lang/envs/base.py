"""The labelled-environment contract shared by every cra-lang environment.

A counting reward automaton never sees environment states, only the set of propositions that
hold for each transition (the labelling function L(s, a, s') of Bester 2024, Section 4.2.2) and,
for reward terms, a few named numeric features of s'.  `LabelledEnv` fixes how an environment
publishes both, so that the machine runtime, the product MDP and the counterfactual learners can
work with any environment without knowing its internals.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

FeatureSpec = tuple[int | None, float, float]
"""(dimension, or None for a scalar; low; high) of one exported feature."""


class LabelledEnv(gym.Env):
    """A gymnasium environment that labels every transition with a set of propositions.

    Subclasses declare, as class attributes:

    * ``propositions``: every proposition the environment can make true;
    * ``exclusive``: True when at most one proposition holds per step, which lets a compiler
      restrict the alphabet to singletons and the empty set;
    * ``features``: name -> (dimension or None, low, high) of the features exported for reward
      terms (empty when the environment exports none).

    ``step`` must return ``info["labels"]`` (a frozenset of propositions) and, when ``features``
    is non-empty, ``info["features"]`` (name -> float64 array of shape (dim,) or ()) for s'.
    ``reset`` returns the empty label set and the features of the initial state.  Subclasses
    build that dict with `_info`, which also records the labels for `label`.
    """

    propositions: ClassVar[tuple[str, ...]] = ()
    exclusive: ClassVar[bool] = False
    features: ClassVar[dict[str, FeatureSpec]] = {}

    _last_labels: frozenset[str] = frozenset()

    def label(self) -> frozenset[str]:
        """Labels of the last transition (the empty set right after `reset`)."""
        return self._last_labels

    def feature_values(self) -> dict[str, np.ndarray]:
        """Current values of the declared features; override when ``features`` is non-empty."""
        return {}

    def _info(self, labels: frozenset[str], **extra: Any) -> dict[str, Any]:
        """Build the info dict of the contract and remember ``labels`` for `label`."""
        self._last_labels = labels
        info: dict[str, Any] = {"labels": labels}
        if self.features:
            info["features"] = self.feature_values()
        info.update(extra)
        return info


def step_limit(value: Any) -> int:
    """`max_steps` as a positive int, so a bad env argument fails when the env is made (where
    `cra train` reports it in one line), not at the first step of a run."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"max_steps must be a positive integer, got {value!r}")
    return int(value)


def feature_array(value: Any, dim: int | None) -> np.ndarray:
    """Convert a feature value to the contract's float64 array of shape (dim,) or ()."""
    arr = np.asarray(value, dtype=np.float64)
    shape = () if dim is None else (dim,)
    return arr.reshape(shape).copy()


# Grid actions shared by the tabular environments; y grows upwards (y = 0 is the bottom row).
UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
GRID_MOVES: dict[int, tuple[int, int]] = {UP: (0, 1), RIGHT: (1, 0), DOWN: (0, -1), LEFT: (-1, 0)}
