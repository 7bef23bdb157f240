"""`cra train --algo ppo`: SB3's PPO on the product MDP (cra_lang/rl/deep/ppo.py)."""

from __future__ import annotations

import json
from typing import Any

import pytest

pytest.importorskip("stable_baselines3")

from cra_lang.cli.main import main
from cra_lang.rl.presets import deep_hyper, get_preset
from cra_lang.rl.registry import deep_variant, default_preset
from tests.rl.deep import toy

FAST = ("ppo_rollout=64", "batch_size=32", "learning_rate=1e-3")
"""Rollouts short enough for a 4,000-step toy run (SB3's default is 2,048 env steps)."""


def _train(tmp_path: Any, *extra: str, algo: str = "ppo", steps: int = 4000) -> tuple[int, Any]:
    spec = tmp_path / "press3.cra"
    spec.write_text(toy.SPEC)
    out = tmp_path / "run"
    return main(["train", str(spec), "--env", toy.ENV_ID, "--algo", algo, "--steps", str(steps),
                 "--seeds", "1", "--eval-every", "1000", "--eval-episodes", "5", "--workers",
                 "1", "--quiet", "--out", str(out), *extra]), out


@pytest.mark.slow
def test_cra_train_ppo_learns_the_counting_task(tmp_path: Any, capsys: Any) -> None:
    """PPO through the runner (SB3 path, `sb3-ppo` by default), greedy evaluation
    (deterministic=True), and the press-three task learnt."""
    sets = [x for s in FAST for x in ("--set", s)]
    code, out = _train(tmp_path, *sets)
    assert code == 0, capsys.readouterr().err
    config = json.loads((out / "config.json").read_text())
    hyper = config["hypers"]["ppo"]
    assert hyper["name"] == "sb3-ppo" and hyper["ppo_rollout"] == 64
    curve = json.loads((out / "ppo" / "seed_0.json").read_text())
    assert curve["family"] == "deep" and curve["steps"][0] == 0
    assert curve["final_success"] >= 0.8, curve["success"]


def test_the_ppo_preset_is_sb3s_defaults() -> None:
    h = deep_hyper("sb3-ppo")
    assert get_preset("sb3-ppo").family == "deep"
    kw = h.ppo_kwargs()
    assert kw == {"learning_rate": 3e-4, "n_steps": 2048, "batch_size": 64, "n_epochs": 10,
                  "gamma": 0.99, "gae_lambda": 0.95, "clip_range": 0.2, "ent_coef": 0.0,
                  "policy_kwargs": {"net_arch": [64, 64]}}
    import inspect

    from stable_baselines3 import PPO

    sb3 = {k: p.default for k, p in inspect.signature(PPO.__init__).parameters.items()}
    for ours, theirs in (("learning_rate", "learning_rate"), ("n_steps", "n_steps"),
                         ("batch_size", "batch_size"), ("n_epochs", "n_epochs"),
                         ("gamma", "gamma"), ("gae_lambda", "gae_lambda"),
                         ("clip_range", "clip_range"), ("ent_coef", "ent_coef")):
        assert kw[ours] == sb3[theirs], ours
    assert default_preset("deep", "X-v0", True, ppo=True) == "sb3-ppo"
    a = deep_variant("ppo")
    assert a.counterfactuals == "none" and a.action_kinds == ("discrete", "box")
    assert a.lockstep_actions is None and not a.continuous


@pytest.mark.parametrize("extra,code,message", [
    (("--engine", "lockstep"), 1, "error: --engine lockstep cannot run ppo (ppo run on the SB3 "
                                  "path only)"),
    (("--set", "action_repeat=4"), 1, "error: ppo: action_repeat and n_step are for dqn, "
                                      "crm-dqn, cdqn and their +rs variants (not implemented "
                                      "for PPO)"),
    (("--set", "double_q=1"), 1, "error: ppo: double_q=1 is for the DQN-family algorithms"),
])
def test_what_ppo_refuses_in_one_line(tmp_path: Any, capsys: Any, extra: tuple, code: int,
                                      message: str) -> None:
    got, _ = _train(tmp_path, *extra, steps=20)
    err = capsys.readouterr().err.strip().splitlines()
    assert got == code and len(err) == 1 and err[0].startswith(message), err


def test_ppo_fields_are_set_for_ppo_only(tmp_path: Any, capsys: Any) -> None:
    got, _ = _train(tmp_path, "--set", "ppo_epochs=3", algo="cdqn", steps=20)
    err = capsys.readouterr().err.strip().splitlines()
    assert got == 2 and err == ["error: --set 'ppo_epochs=3': ppo_epochs is read by --algo "
                                "ppo only"]
