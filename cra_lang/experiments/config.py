"""What an experiment is: its config (identity, merge on --resume) and the software versions.

An experiment directory holds one `config.json`; two configs are the same experiment when their
identities (everything but versions and creation time) agree.  `--resume` may grow an
experiment by algorithms and seeds (`merge_configs`), never change it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import platform
import subprocess
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

IDENTITY_EXCLUDE = ("versions", "created", "device", "numerics",  # where and how it ran
                    "env_name")  # derived from env_id and env_kwargs
LABELLED_ID = "LabelledGym-v0"
"""`cra_lang.envs.labelling.ENV_ID` (not imported: that imports gymnasium; a test checks)."""


def env_name(env_id: str, env_kwargs: dict[str, Any]) -> str:
    """The environment as the user named it: `--env` around which `--labels` built the
    LabelledGym-v0 that `env_id` records, else `env_id` itself."""
    ground = env_kwargs.get("env") if env_id == LABELLED_ID else None
    return ground if isinstance(ground, str) else env_id
EXTENDABLE = ("algos", "seeds", "hypers")  # what --resume may grow in an existing directory


class ExperimentError(ValueError):
    """Bad experiment input: reported as one clear line, nothing overwritten."""


@dataclass(frozen=True)
class ExperimentConfig:
    spec_path: str
    spec_text: str
    env_id: str
    algos: tuple[str, ...]
    preset: str
    hypers: dict[str, dict[str, Any]]
    steps: int
    seeds: int
    base_seed: int = 0
    eval_every: int = 1000
    eval_episodes: int = 5
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    versions: dict[str, str] = field(default_factory=dict)
    created: str = ""
    # "auto": tabular algorithms on constant-reward machines run in the lockstep engine (all
    # seeds of a chunk in one process), everything else one process per seed; "lockstep"
    # insists on the engine; "process" never uses it.  Part of the identity: the two engines
    # draw different random streams, so their curves differ (configs written before the
    # engine existed have no key and mean "process").
    engine: str = "process"
    # values of the spec's `param`s for this experiment (`--param N=5`; one point of a sweep).
    # Left out of config.json when empty, so experiments written before parameters existed
    # keep their identity.
    params: dict[str, int] = field(default_factory=dict)
    # where the deep lockstep trainer puts its networks: "cpu", "cuda" or "auto" (cuda when
    # present).  Not part of the identity: a resumed experiment may run on another device.
    device: str = "auto"
    # how torch rounds on the CPU (cra_lang.rl.deep.numerics): "invariant" (a seed's curve is
    # the same in any batch), "portable" (also the same bits on any x86-64 CPU with AVX2) or
    # "native".  Not part of the identity, as the device is not: each curve records what ran.
    numerics: str = "invariant"

    @property
    def env_name(self) -> str:
        """The environment as the user named it (`env_name`): FrozenLake-v1, not the
        LabelledGym-v0 that `--labels` wraps around it."""
        return env_name(self.env_id, self.env_kwargs)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        if not self.params:
            del d["params"]
        d["algos"] = list(self.algos)
        d["spec_sha256"] = hashlib.sha256(self.spec_text.encode()).hexdigest()
        d["env_name"] = self.env_name  # for people and plots; derived, so not identity
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ExperimentConfig:
        d = {k: v for k, v in d.items() if k not in ("spec_sha256", "env_name")}
        d["algos"] = tuple(d["algos"])
        return cls(**d)

    def identity(self) -> dict[str, Any]:
        d = self.to_dict()
        for k in IDENTITY_EXCLUDE:
            d.pop(k, None)
        return d

    def run_seeds(self) -> list[int]:
        return [self.base_seed + k for k in range(self.seeds)]


def merge_configs(old: ExperimentConfig, new: ExperimentConfig) -> ExperimentConfig:
    """`old` grown by `new`'s extra algorithms and seeds, or ExperimentError if they differ.

    An algorithm both name must have the same hyperparameters: its finished curves are reused.
    """
    a, b = old.identity(), new.identity()
    diff = sorted(k for k in set(a) | set(b) if k not in EXTENDABLE and a.get(k) != b.get(k))
    if "spec_text" in diff and same_layout_free(old.spec_text, new.spec_text):
        diff = [k for k in diff if k not in ("spec_text", "spec_sha256")]  # old text is kept
    diff += sorted(f"hyperparameters of {algo}" for algo in new.algos
                   if algo in old.hypers and old.hypers[algo] != new.hypers[algo])
    if diff:
        raise ExperimentError(f"differs in: {', '.join(diff)}")
    algos = old.algos + tuple(x for x in new.algos if x not in old.algos)
    hypers = {**new.hypers, **old.hypers}
    return dataclasses.replace(old, algos=algos, hypers=hypers,
                               seeds=max(old.seeds, new.seeds))


def same_layout_free(a: str, b: str) -> bool:
    """Whether two spec texts are one spec laid out differently (equal under `cra fmt`).

    A spec reformatted after an experiment started (blank lines, alignment) compiles to the
    same machine, so `--resume` may extend the experiment; comments still count.
    """
    from cra_lang.lang.diagnostics import CraError
    from cra_lang.lang.fmt import format_text

    try:
        return format_text(a) == format_text(b)
    except CraError:
        return False


def versions() -> dict[str, str]:
    """Python, numpy, gymnasium, cra-lang and the git commit: recorded in config.json."""
    import gymnasium
    import numpy as np

    out = {"python": platform.python_version(), "numpy": np.__version__,
           "gymnasium": gymnasium.__version__}
    try:
        from importlib.metadata import version

        out["cra_lang"] = version("cra-lang")
    except Exception:  # pragma: no cover - not installed as a distribution
        out["cra_lang"] = "unknown"
    try:
        root = Path(__file__).resolve().parent.parent
        out["git"] = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"],
                                    capture_output=True, text=True, timeout=5).stdout.strip()
    except Exception:  # pragma: no cover - no git
        out["git"] = "unknown"
    return out
