"""SAC, c-SAC and CRM-SAC in the deep lockstep trainer (rl/deep/lockstep_sac.py): K-independence,
learning the continuous counting toy, SB3's schedule, and `cra train --engine lockstep`."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch

from cra_lang.cli.main import main
from cra_lang.rl.deep.lockstep import build, run, supports, train_deep_lockstep
from cra_lang.rl.deep.lockstep_sac import SACLockstep
from cra_lang.rl.presets import SB3_CONTINUOUS
from tests.rl.deep import toy


def config(algo: str, steps: int, **hyper) -> SimpleNamespace:
    h = SB3_CONTINUOUS.to_dict() | {"learning_starts": 100, "batch_size": 64,
                                    "net_arch": [64, 64]} | hyper
    return SimpleNamespace(spec_text=toy.SPEC, spec_path="press3.cra",
                           env_id=toy.CONTINUOUS_ENV_ID, env_kwargs={}, hypers={algo: h},
                           steps=steps, eval_every=max(steps // 4, 1), eval_episodes=5,
                           device="cpu")


def test_supports_sac_learners_on_box_actions_only() -> None:
    assert all(supports(a, toy.CONTINUOUS_ENV_ID) for a in ("sac", "c-sac", "crm-sac"))
    assert not supports("td3", toy.CONTINUOUS_ENV_ID)  # TD3: the SB3 path only
    assert not supports("cdqn", toy.CONTINUOUS_ENV_ID)  # DQN family: Discrete actions
    assert not supports("sac", toy.ENV_ID) and not supports("sac", "PuckWorld-v0")


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["c-sac", "crm-sac", "sac"])
def test_seed_alone_equals_seed_in_a_batch_of_three(algo: str) -> None:
    torch.set_num_threads(1)
    cfg = config(algo, 240, learning_starts=40)
    alone = train_deep_lockstep(cfg, algo, [1])[0]
    batch = train_deep_lockstep(cfg, algo, [0, 1, 2])[1]
    assert alone["facts"]["updates"] == 200
    for key in ("steps", "returns", "success", "progress"):
        assert alone[key] == batch[key], key


@pytest.mark.slow
def test_counterfactual_sac_learns_the_counting_toy() -> None:
    """Press A three times, then B: c-SAC's greedy policy is optimal within 1,000 steps."""
    torch.set_num_threads(1)
    curves = train_deep_lockstep(config("c-sac", 1000), "c-sac", [0, 1])
    for c in curves:
        assert c["success"][0] == 0.0 and c["success"][-1] == 1.0, c["success"]


def test_schedule_and_buffer_follow_sb3() -> None:
    """Random actions until learning_starts, then one update per step; scaled actions and
    every reachable configuration's row in the buffer (c-SAC: 4 live configurations)."""
    torch.set_num_threads(1)
    agent = build(config("c-sac", 60, learning_starts=20), "c-sac", [0, 1],
                  torch.device("cpu"))
    assert isinstance(agent, SACLockstep)
    assert agent.gen.n == 4 and agent.plan.batch == 64 and agent.plan.gradient_steps == 1
    run(agent, 60, 1)
    assert agent.updates == 40 and agent.sac.updates == 40
    actions = agent.replay.host["action"][:, :60]
    assert actions.shape == (2, 60, 1) and np.abs(actions).max() <= 1.0
    assert agent.replay.size() == 60 * 4
    assert not np.array_equal(actions[0], actions[1])  # each seed its own stream


@pytest.mark.slow
def test_cra_train_runs_sac_in_lockstep(tmp_path) -> None:
    spec = tmp_path / "press3.cra"
    spec.write_text(toy.SPEC)
    out = tmp_path / "out"
    rc = main(["train", str(spec), "--env", toy.CONTINUOUS_ENV_ID, "--algo", "sac,c-sac",
               "--steps", "200", "--seeds", "2", "--eval-every", "100", "--eval-episodes", "2",
               "--set", "net_arch=16,16", "--set", "batch_size=32", "--engine", "lockstep",
               "--workers", "1",
               "--quiet", "--out", str(out)])
    assert rc == 0
    run_file = json.loads((out / "c-sac" / "seed_1.json").read_text())
    assert run_file["agent"]["engine"] == "lockstep" and run_file["agent"]["batch"] == 2
    assert run_file["steps"] == [0, 100, 200]


def test_cra_train_refuses_td3_in_lockstep(tmp_path, capsys) -> None:
    spec = tmp_path / "press3.cra"
    spec.write_text(toy.SPEC)
    rc = main(["train", str(spec), "--env", toy.CONTINUOUS_ENV_ID, "--algo", "td3",
               "--steps", "50", "--engine", "lockstep", "--quiet", "--out",
               str(tmp_path / "o")])
    assert rc == 1
    err = capsys.readouterr().err
    assert "--engine lockstep cannot run td3" in err and "Traceback" not in err


@pytest.mark.slow
def test_actor_on_real_rows_is_its_own_run_and_keeps_k_independence() -> None:
    """actor_rows=real changes c-SAC's training (the policy losses skip 3 of 4 rows here) and
    keeps seed k's curve the same alone or in a batch; it learns the counting toy too."""
    torch.set_num_threads(1)
    cfg = config("c-sac", 1000, actor_rows="real")
    alone = train_deep_lockstep(cfg, "c-sac", [1])[0]
    batch = train_deep_lockstep(cfg, "c-sac", [0, 1])
    for key in ("steps", "returns", "success", "progress"):
        assert alone[key] == batch[1][key], key
    for c in batch:
        assert c["success"][-1] == 1.0, c["success"]
    params = []
    for rows in ("all", "real"):
        agent = build(config("c-sac", 120, learning_starts=20, actor_rows=rows), "c-sac", [0],
                      torch.device("cpu"))
        run(agent, 120, 1)
        params.append(agent.sac.actor.detach().clone())
    assert not torch.equal(params[0], params[1])


@pytest.mark.parametrize(("algo", "engine", "setting", "message"), [
    ("c-sac", "process", "actor_rows=real", "actor_rows=real is for sac, c-sac and crm-sac"),
    ("cdqn", "auto", "actor_rows=real", "actor_rows=real is for sac, c-sac and crm-sac"),
    # Double-DQN targets exist for the DQN family in lockstep: not in SB3's DQN, not for SAC
    ("c-sac", "auto", "double_q=1", "double_q=1 is for the DQN-family algorithms in the deep"),
    ("cdqn", "process", "double_q=1", "double_q=1 is for the DQN-family algorithms in the deep"),
])
def test_lockstep_only_settings_are_refused_where_they_do_not_exist(
        tmp_path, capsys, algo: str, engine: str, setting: str, message: str) -> None:
    spec = tmp_path / "press3.cra"
    spec.write_text(toy.SPEC)
    env = toy.CONTINUOUS_ENV_ID if algo == "c-sac" else toy.ENV_ID
    rc = main(["train", str(spec), "--env", env, "--algo", algo, "--steps", "50",
               "--engine", engine, "--set", setting, "--quiet", "--out",
               str(tmp_path / "o")])
    assert rc == 1
    err = capsys.readouterr().err
    assert f"{algo}: {message}" in err
    assert "Traceback" not in err and not (tmp_path / "o").exists()
