"""Any gymnasium environment, labelled: the thesis's L(s, a, s') supplied as a Python function.

A CRA reads only the propositions that hold on each transition (Bester 2024, Section 4.2.2) and,
for reward terms, named features of s'.  `LabelledGym` turns an arbitrary `gymnasium.Env` into a
`LabelledEnv` from a user's labelling function, so every tool that trains on the shipped
environments (CRAEnv, the tabular learners and their lockstep engine through its generic
fallback, the deep learners, `cra train`) trains on it unchanged.

The labelling function is named by reference (``"package.module:attribute"``) and imported by
name: the user chose to run that code; nothing is ever taken from a spec.  Its results are
checked every step (an undeclared proposition, two propositions under ``exclusive``, a feature
of the wrong shape or outside its declared range is a `LabellingError` naming the step), so a
mistake in the function is a one-line message instead of a silently wrong machine.

`LabelledGym-v0` is registered, so ``gym.make("LabelledGym-v0", env="CliffWalking-v1",
labels="mymod:labels", propositions=("left", "right"))`` builds one in any process — workers
of the process pool and Ray tasks rebuild it from the same keyword arguments.
"""

from __future__ import annotations

import importlib
import math
import os
import sys
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from cra_lang.envs.base import FeatureSpec, LabelledEnv, feature_array
from cra_lang.lang.diagnostics import did_you_mean

LabelFn = Callable[[Any, Any, Any, Mapping[str, Any]], Iterable[str]]
"""labels(obs, action, next_obs, info) -> the propositions true on that transition."""
FeatureFn = Callable[[Any, Any, Any, Mapping[str, Any]], Mapping[str, Any]]
"""features(obs, action, next_obs, info) -> {name: value} of s' (obs, action None at reset)."""

ENV_ID = "LabelledGym-v0"


class LabellingError(ValueError):
    """The labelling function, or its reference, does not meet the contract (one line)."""


@dataclass(frozen=True)
class Labelling:
    """A labelling function with its declarations, for modules that want to state them.

    A module may instead export a bare function; the propositions then come from the spec
    (``cra train`` passes them), which is usually what a user wants: the spec declares them.
    """

    labels: LabelFn
    propositions: tuple[str, ...] = ()
    exclusive: bool = False
    features: FeatureFn | None = None
    feature_spec: Mapping[str, FeatureSpec] = field(default_factory=dict)


def import_reference(ref: str) -> Any:
    """The object named by ``package.module:attribute`` (LabellingError when it is not there).

    The working directory is put on ``sys.path`` first, as ``python -m`` and ASGI servers do,
    so a module next to the user's spec is found; workers inherit the parent's ``sys.path``.
    """
    module_name, sep, attr = ref.partition(":")
    if not sep or not module_name or not attr:
        raise LabellingError(f"--labels {ref!r} is not MODULE:FUNCTION "
                             f"(for example mypackage.labels:labels)")
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        hint = ""
        if isinstance(err, ModuleNotFoundError) and err.name == module_name:
            hint = did_you_mean(module_name, [p.stem for p in Path.cwd().glob("*.py")])
        raise LabellingError(f"--labels {ref!r}: cannot import {module_name!r}{hint} "
                             f"({err})") from None
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            public = [n for n in dir(obj) if not n.startswith("_")]
            raise LabellingError(f"--labels {ref!r}: module {module_name!r} has no "
                                 f"attribute {attr!r}{did_you_mean(part, public)}")
        obj = getattr(obj, part)
    return obj


def resolve_labelling(labels: str | Labelling | LabelFn, propositions: Iterable[str] | None,
                      exclusive: bool | None) -> Labelling:
    """One `Labelling` from a reference, an object or a function, plus explicit declarations.

    Explicit ``propositions``/``exclusive`` (from the spec) override the object's own; a
    function with no declarations anywhere is an error, because undeclared propositions could
    not be checked.
    """
    obj = import_reference(labels) if isinstance(labels, str) else labels
    if not isinstance(obj, Labelling):
        if not callable(obj):
            raise LabellingError(f"--labels {labels!r} is neither a function nor a "
                                 f"cra_lang.envs.Labelling")
        obj = Labelling(labels=obj)
    props = tuple(propositions) if propositions is not None else tuple(obj.propositions)
    if not props:
        raise LabellingError("the labelling declares no propositions: pass propositions=... "
                             "or export a cra_lang.envs.Labelling that lists them")
    if len(set(props)) != len(props):
        raise LabellingError(f"propositions {props} repeat a name")
    excl = obj.exclusive if exclusive is None else bool(exclusive)
    return Labelling(labels=obj.labels, propositions=props, exclusive=excl,
                     features=obj.features, feature_spec=dict(obj.feature_spec))


def _make_ground(env: str | gym.Env, env_kwargs: Mapping[str, Any] | None) -> gym.Env:
    if not isinstance(env, str):
        return env
    try:
        return gym.make(env, **dict(env_kwargs or {}))
    except gym.error.Error as err:
        raise LabellingError(f"cannot make environment {env!r}: {err}") from None
    except (TypeError, ValueError) as err:  # a constructor refusing an argument
        raise LabellingError(f"environment {env!r} rejected its arguments: {err}") from None


class LabelledGym(LabelledEnv):
    """A gymnasium env whose transitions are labelled by a user's function; see the module.

    The ground env keeps its own wrappers (a TimeLimit from its registration truncates
    episodes).  ``max_steps`` adds a TimeLimit when given (an env registered without one would
    otherwise never truncate); the effective limit is exported as ``max_steps``, which CRAEnv
    uses for Γ.
    """

    def __init__(self, env: str | gym.Env, labels: str | Labelling | LabelFn, *,
                 propositions: Iterable[str] | None = None, exclusive: bool | None = None,
                 env_kwargs: Mapping[str, Any] | None = None,
                 max_steps: int | None = None) -> None:
        self.labelling = resolve_labelling(labels, propositions, exclusive)
        self.ground = _make_ground(env, env_kwargs)
        if max_steps is not None:
            if int(max_steps) <= 0:
                raise LabellingError(f"max_steps must be positive (got {max_steps})")
            self.ground = gym.wrappers.TimeLimit(self.ground, int(max_steps))
        # instance attributes shadow LabelledEnv's class-level declarations
        self.propositions = self.labelling.propositions  # type: ignore[misc]
        self.exclusive = self.labelling.exclusive  # type: ignore[misc]
        self.features = dict(self.labelling.feature_spec)  # type: ignore[misc]
        if self.features and self.labelling.features is None:
            raise LabellingError("features are declared but no features function is given")
        self.observation_space = self.ground.observation_space
        self.action_space = self.ground.action_space
        spec = getattr(self.ground, "spec", None)
        self.max_steps = (int(max_steps) if max_steps is not None
                          else getattr(spec, "max_episode_steps", None))
        self._known = frozenset(self.propositions)
        self._obs: Any = None
        self._feats: dict[str, np.ndarray] = {}
        self._t = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        obs, info = self.ground.reset(seed=seed, options=options)
        self._obs, self._t = obs, 0
        self._feats = self._features(None, None, obs, info)
        return obs, self._info(frozenset(), **_extra(info))

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.ground.step(action)
        self._t += 1
        labels = self._labels(self._obs, action, obs, info)
        self._feats = self._features(self._obs, action, obs, info)
        self._obs = obs
        return obs, reward, terminated, truncated, self._info(labels, **_extra(info))

    def feature_values(self) -> dict[str, np.ndarray]:
        return self._feats

    def close(self) -> None:
        self.ground.close()

    def probe(self, steps: int, seed: int = 0) -> None:
        """Run `steps` random transitions so a faulty labelling fails before training starts."""
        self.reset(seed=seed)
        self.ground.action_space.seed(seed)
        for _ in range(steps):
            _, _, terminated, truncated, _ = self.step(self.ground.action_space.sample())
            if terminated or truncated:
                self.reset()

    # ------------------------------------------------------------------ checking the user's code
    def _call(self, fn: Callable, what: str, *args: Any) -> Any:
        try:
            return fn(*args)
        except Exception as err:  # the user's code: report it in one line, with the step
            raise LabellingError(f"{what} function raised {type(err).__name__} at step "
                                 f"{self._t}: {err}") from err

    def _labels(self, obs: Any, action: Any, next_obs: Any, info: Mapping[str, Any]
                ) -> frozenset[str]:
        raw = self._call(self.labelling.labels, "labelling", obs, action, next_obs, info)
        if isinstance(raw, str) or not isinstance(raw, Iterable):
            raise LabellingError(f"labelling function returned {type(raw).__name__} at step "
                                 f"{self._t}; it must return a set of proposition names")
        labels = frozenset(raw)
        unknown = sorted(str(p) for p in labels - self._known)
        if unknown:
            raise LabellingError(f"labelling function returned undeclared proposition(s) "
                                 f"{', '.join(unknown)} at step {self._t} (declared: "
                                 f"{', '.join(self.propositions)})")
        if self.exclusive and len(labels) > 1:
            raise LabellingError(f"labelling function returned {len(labels)} propositions "
                                 f"({', '.join(sorted(labels))}) at step {self._t}, but they "
                                 f"are declared exclusive")
        return labels

    def _features(self, obs: Any, action: Any, next_obs: Any, info: Mapping[str, Any]
                  ) -> dict[str, np.ndarray]:
        if not self.features:
            return {}
        assert self.labelling.features is not None
        raw = self._call(self.labelling.features, "features", obs, action, next_obs, info)
        if not isinstance(raw, Mapping):
            raise LabellingError(f"features function returned {type(raw).__name__} at step "
                                 f"{self._t}; it must return a dict name -> value")
        missing = sorted(set(self.features) - set(raw))
        extra = sorted(set(raw) - set(self.features))
        if missing or extra:
            raise LabellingError(f"features function at step {self._t}: missing "
                                 f"{missing or 'none'}, undeclared {extra or 'none'}")
        return {name: self._feature(name, raw[name]) for name in self.features}

    def _feature(self, name: str, value: Any) -> np.ndarray:
        dim, low, high = self.features[name]
        shape = () if dim is None else (dim,)
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise LabellingError(f"feature {name!r} at step {self._t} is not numeric") from None
        if arr.size != math.prod(shape):
            raise LabellingError(f"feature {name!r} at step {self._t} has shape {arr.shape}; "
                                 f"declared {shape}")
        if not np.all(np.isfinite(arr)) or np.any(arr < low) or np.any(arr > high):
            raise LabellingError(f"feature {name!r} at step {self._t} = {arr.tolist()} is "
                                 f"outside its declared range [{low}, {high}]")
        return feature_array(arr, dim)


def _extra(info: Mapping[str, Any]) -> dict[str, Any]:
    """The ground env's info, minus the keys the labelled contract owns."""
    return {k: v for k, v in info.items() if k not in ("labels", "features")}


__all__ = [
    "ENV_ID",
    "FeatureFn",
    "LabelFn",
    "LabelledGym",
    "Labelling",
    "LabellingError",
    "import_reference",
    "resolve_labelling",
]
