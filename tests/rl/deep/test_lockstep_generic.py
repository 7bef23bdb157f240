"""The deep lockstep trainer on generic lanes (cra_lang/envs/vector_box.py): results that do
not depend on K on MiniGrid DoorCycles-Flat, and ground terminations handled as the SB3 path
handles them (every row of the step terminal, the episode reset)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch

from cra_lang.envs import Labelling
from cra_lang.envs.vector_box import GenericBoxVectorEnv
from cra_lang.rl.deep.lockstep import build, run, supports
from cra_lang.rl.presets import deep_hyper

ROOT = Path(__file__).resolve().parents[3]
DOOR_SPEC = ROOT / "specs" / "minigrid" / "door_cycles.cra"
DOOR = {"env": "DoorCycles-Flat-v0", "labels": "cra_lang.envs.minigrid_tasks:labels",
        "propositions": ["n1", "n2", "n3", "opened", "closed", "goal"], "exclusive": True,
        "env_kwargs": {"max_steps": 30}}
"""LabelledGym-v0's kwargs as `cra train --env DoorCycles-Flat-v0 --labels ...` builds them."""

CART_SPEC = """machine cart_sides
horizon 500
propositions left, right, far exclusive
states l, r
start l
accept done
l -> r on right
l -> done on far reward 1
l -> l otherwise
r -> l on left reward 0.1
r -> done on far reward 1
r -> r otherwise
"""


def cart_labels(obs: Any, action: Any, next_obs: Any, info: Any) -> set[str]:
    x = float(next_obs[0])
    return {"far"} if abs(x) > 1.0 else {"left"} if x < 0 else {"right"}


CART = {"env": "CartPole-v1", "labels": Labelling(
    labels=cart_labels, propositions=("left", "right", "far"), exclusive=True)}
"""CartPole-v1 labelled by the cart's side: the ground env terminates every ~20 random steps,
the machine rarely (|x| > 1)."""


def config(algo: str, spec_path: Path, spec_text: str, kwargs: dict, steps: int
           ) -> SimpleNamespace:
    h = deep_hyper("smoke", learning_starts=40, train_freq=2, target_update_interval=30,
                   net_arch=(16, 16)).to_dict()
    h["net_arch"] = list(h["net_arch"])
    return SimpleNamespace(spec_text=spec_text, spec_path=str(spec_path),
                           env_id="LabelledGym-v0", env_kwargs=kwargs, hypers={algo: h},
                           steps=steps, eval_every=steps // 2, eval_episodes=1, device="cpu")


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["cdqn", "hrm-dqn"])
def test_door_cycles_seed_alone_equals_seed_in_a_batch_of_three(algo: str) -> None:
    pytest.importorskip("minigrid", reason="needs the minigrid extra")
    torch.set_num_threads(1)
    cfg = config(algo, DOOR_SPEC, DOOR_SPEC.read_text(), DOOR, 160)
    runs = []
    for seeds in ([0, 1, 2], [1]):  # seed 1 in a batch of three, then alone
        agent = build(cfg, algo, seeds, torch.device("cpu"))
        assert isinstance(agent.env, GenericBoxVectorEnv)
        evals, _, _ = run(agent, cfg.eval_every, cfg.eval_episodes)
        lane = seeds.index(1)
        curve = [(t, [float(e[key][lane]) for key in ("return", "success", "progress")])
                 for t, e in evals]
        runs.append((agent, lane, curve))
    (batch, i, curve_batch), (alone, j, curve_alone) = runs
    assert alone.updates > 0 and curve_batch == curve_alone
    for name in ("params", "target"):
        assert torch.equal(getattr(batch.q, name)[i], getattr(alone.q, name)[j])
    assert not torch.equal(batch.q.params[0], batch.q.params[1])  # seeds really differ


def test_a_ground_termination_ends_every_row_and_the_episode(tmp_path: Path) -> None:
    torch.set_num_threads(1)
    spec = tmp_path / "cart.cra"
    spec.write_text(CART_SPEC)
    cfg = config("cdqn", spec, CART_SPEC, CART, 120)
    agent = build(cfg, "cdqn", [0, 1], torch.device("cpu"))
    ends: list[np.ndarray] = []
    step = agent.env.step

    def spy(actions: np.ndarray):
        out = step(actions)
        ends.append(out[2].copy())
        return out

    agent.env.step = spy
    run(agent, cfg.eval_every, cfg.eval_episodes)
    ground = np.array(ends)  # (steps, K): the ground env terminated at that step
    assert ground.sum() >= 6
    assert not agent.env.over.any()  # every ended lane was reset
    host, m = agent.replay.host, agent.machine
    done = host["rd"][:, :cfg.steps, :, 1].transpose(1, 0, 2)  # (steps, K, rows)
    machine_end = m.terminal[host["ids"][:, :cfg.steps, :, 1]].transpose(1, 0, 2)
    np.testing.assert_array_equal(done == 1.0, machine_end | ground[:, :, None])
    assert (done[ground] == 1.0).all() and not (done[~ground] == 1.0).all()


def test_supports_labelled_box_envs() -> None:
    assert supports("cdqn", "LabelledGym-v0", CART) and supports("hcra-dqn", "LabelledGym-v0",
                                                                 CART)
    assert not supports("cdqn", "CartPole-v1")  # not labelled
    assert not supports("sac", "LabelledGym-v0", CART)


@pytest.mark.slow
def test_cra_train_on_door_cycles_flat_uses_the_lockstep_engine(tmp_path: Path) -> None:
    pytest.importorskip("minigrid", reason="needs the minigrid extra")
    import json

    from cra_lang.cli.main import main

    out = tmp_path / "o"
    assert main(["train", str(DOOR_SPEC), "--env", "DoorCycles-Flat-v0", "--labels",
                 "cra_lang.envs.minigrid_tasks:labels", "--algo", "dqn,cdqn", "--seeds", "2",
                 "--steps", "300", "--eval-every", "150", "--eval-episodes", "1", "--preset",
                 "smoke", "--quiet", "--workers", "1", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert {a: summary[a]["runs"] for a in ("dqn", "cdqn")} == {"dqn": 2, "cdqn": 2}
    for algo in ("dqn", "cdqn"):
        for seed in (0, 1):
            run_ = json.loads((out / algo / f"seed_{seed}.json").read_text())
            assert run_["agent"]["engine"] == "lockstep" and run_["agent"]["batch"] == 2
            assert run_["steps"] == [0, 150, 300] and run_["agent"]["updates"] > 0
