"""The ExperimentConfig-shaped PuckWorld config the deep lockstep tests build runs from."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from cra_lang.rl.presets import deep_hyper

SPARSE, DENSE = "specs/puckworld/t1t2t3_sparse.cra", "specs/puckworld/t1t2t3_dense.cra"


def config(algo: str, spec: str, steps: int, max_steps: int = 120, **hyper) -> SimpleNamespace:
    """The `smoke` preset with `hyper` overrides, as `cra train` writes it (a field left at a
    later addition's default is left out, as main's code wrote it); short episodes."""
    h = deep_hyper("smoke", **hyper).to_dict()
    h["net_arch"] = list(h["net_arch"])
    return SimpleNamespace(spec_text=Path(spec).read_text(), spec_path=spec,
                           env_id="PuckWorld-v0", env_kwargs={"max_steps": max_steps},
                           hypers={algo: h}, steps=steps, eval_every=steps // 2,
                           eval_episodes=2, device="cpu")
