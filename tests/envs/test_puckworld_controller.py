"""The scripted PuckWorld controller completes the sparse t1t2t3 task in most episodes."""

from __future__ import annotations

import numpy as np

from cra_lang import load_machine
from cra_lang.envs.puckworld_controller import controller_actions, run_controller


def test_completes_the_sparse_task_in_most_episodes() -> None:
    res = run_controller(load_machine("specs/puckworld/t1t2t3_sparse.cra"), list(range(40)))
    assert res["success"] >= 0.75  # 90/100 on seeds 0-99, 86/100 on 1000-1099 (docs/deep.md)
    assert res["return"] == res["success"]  # the sparse spec pays 1 on completion only
    assert 30 < res["length"] < 400


def test_heads_for_the_due_target_and_away_from_the_enemy() -> None:
    # at rest in the middle, due target to the right, the others and the enemy far away
    obs = np.array([[0.5, 0.5, 0, 0, 0.05, 0.95, 0.9, 0.5, 0.1, 0.1, 0.5, 0.95]])
    assert controller_actions(obs, np.array([0]))[0] == 1  # right
    assert controller_actions(obs, np.array([2]))[0] == 0  # T3 above: up
    # the enemy just right of the agent, the target beyond it: flee left first
    obs_enemy = obs.copy()
    obs_enemy[0, 4:6] = [0.58, 0.5]
    assert controller_actions(obs_enemy, np.array([0]))[0] == 3
