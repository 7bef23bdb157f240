"""The HalfCheetah counting tasks (cra_lang/envs/halfcheetah_tasks.py, specs/halfcheetah/):
the position labels and features on synthetic steps, the specs on the real environment, and
`cra train --algo sac,c-sac` on a tiny budget.  The environment parts need the mujoco extra
(CI installs `.[all,test]`, which includes it); the labelling functions need only numpy."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import cra_lang
from cra_lang.envs import halfcheetah_tasks as hc

SPECS = Path(__file__).resolve().parents[2] / "specs" / "halfcheetah"


def step(x: float, vx: float = 0.0, ctrl: float = -0.1) -> dict[str, float]:
    return {"x_position": x, "x_velocity": vx, "reward_ctrl": ctrl}


@pytest.mark.parametrize("x, expected", [(0.0, set()), (2.5, {"east"}), (-2.5, {"west"}),
                                         (2.0, set()), (-2.0, set())])
def test_lap_labels_mark_the_two_ends(x: float, expected: set[str]) -> None:
    assert hc.lap_labels(None, [0.0], None, step(x)) == expected


@pytest.mark.parametrize("x, expected", [
    (0.0, set()), (3.0, {"c"}), (5.0, {"c", "e"}), (11.0, {"a", "c", "e", "f", "g"}),
    (-3.0, {"d"}), (-12.0, {"b", "d"})])
def test_rm_events_are_reward_machines_get_events(x: float, expected: set[str]) -> None:
    assert hc.rm_events(None, [0.0], None, step(x)) == expected


def test_features_are_clipped_into_their_declared_ranges() -> None:
    assert hc.lap_features(None, [0.0], None, step(0.0, vx=55.0, ctrl=-3.0)) == {
        "vx": hc.VX_MAX, "ctrl": hc.CTRL_MIN}
    assert hc.lap_features(None, None, None, {}) == {"vx": 0.0, "ctrl": 0.0}  # at reset


def test_float32_info_is_clipped_into_the_declared_range_exactly() -> None:
    """MuJoCo reports float32; clipped in float32, -0.7 became -0.6000000238 < -0.6 and the
    run stopped with a LabellingError (found by running docs/own_environment.md)."""
    import numpy as np

    info = {"reward_ctrl": np.float32(-0.7), "x_velocity": np.float32(-25.0)}
    assert hc.rm_features(None, np.zeros(6), None, info) == {"ctrl": hc.CTRL_MIN}
    assert hc.lap_features(None, np.zeros(6), None, info) == {"vx": -hc.VX_MAX,
                                                              "ctrl": hc.CTRL_MIN}


def test_every_spec_checks_and_declares_what_its_labelling_gives() -> None:
    for name, labelling in [("laps", hc.laps), ("rm_t1", hc.rm), ("rm_t1_ctrl", hc.rm)]:
        machine = cra_lang.load_machine(SPECS / f"{name}.cra")
        assert set(machine.propositions) <= set(labelling.propositions), name


# ---------------------------------------------------------------- on the real environment
def _product(spec: str, labels: str):
    pytest.importorskip("mujoco", reason="needs the mujoco extra: pip install 'cra-lang[mujoco]'")
    from cra_lang.envs import LabelledGym
    from cra_lang.rl.product import CRAEnv
    machine = cra_lang.load_machine(SPECS / spec)
    ground = LabelledGym("HalfCheetahPos-v5", f"cra_lang.envs.halfcheetah_tasks:{labels}",
                         propositions=machine.propositions)
    return CRAEnv(ground, machine)


@pytest.mark.parametrize("spec, labels", [("laps.cra", "laps"), ("rm_t1_ctrl.cra", "rm")])
def test_random_steps_run_through_the_product(spec: str, labels: str) -> None:
    env = _product(spec, labels)
    obs, _ = env.reset(seed=0)
    env.action_space.seed(0)
    assert env.observation_space.contains(obs)
    total = 0.0
    for _ in range(50):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        total += reward
        assert not (terminated or truncated)
    assert -60.0 < total < 60.0  # dense terms of random actions: |vx| small, ctrl in [-0.6, 0]


def test_the_position_is_observed() -> None:
    pytest.importorskip("mujoco", reason="needs the mujoco extra: pip install 'cra-lang[mujoco]'")
    import gymnasium as gym
    env = gym.make("HalfCheetahPos-v5")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (18,) and env.spec.max_episode_steps == 1000
    for _ in range(5):
        obs, _, _, _, info = env.step(env.action_space.sample())
    assert obs[0] == pytest.approx(info["x_position"])


@pytest.mark.slow
def test_cra_train_sac_and_c_sac_on_a_tiny_budget(tmp_path: Path) -> None:
    pytest.importorskip("mujoco", reason="needs the mujoco extra: pip install 'cra-lang[mujoco]'")
    pytest.importorskip("stable_baselines3", reason="needs the deep extra")
    from cra_lang.cli.main import main
    out = tmp_path / "o"
    assert main(["train", str(SPECS / "laps.cra"), "--env", "HalfCheetahPos-v5", "--labels",
                 "cra_lang.envs.halfcheetah_tasks:laps", "--algo", "sac,c-sac", "--steps", "150",
                 "--seeds", "1", "--eval-every", "150", "--eval-episodes", "1", "--set",
                 "learning_starts=100", "--set", "batch_size=32", "--quiet", "--workers", "1",
                 "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert {a: summary[a]["runs"] for a in ("sac", "c-sac")} == {"sac": 1, "c-sac": 1}


def test_rm_t1_is_what_cra_import_rm_makes_of_the_published_file(tmp_path: Path, capsys,
                                                                  monkeypatch) -> None:
    from cra_lang.cli.main import main
    monkeypatch.chdir(SPECS.parents[1])  # the spec's header names the source relative to it
    assert main(["import-rm", str(SPECS / "rm" / "t1.txt")]) == 1  # RewardControl: refused
    assert "unsupported reward function 'RewardControl'" in capsys.readouterr().err
    out = tmp_path / "rm_t1.cra"
    assert main(["import-rm", "specs/halfcheetah/rm/t1_constant.txt", "--propositions",
                 "abcdefg", "--horizon", "1000", "--name", "cheetah_rm_t1", "-o", str(out)]) == 0
    assert main(["fmt", str(out)]) == 0
    assert out.read_text() == (SPECS / "rm_t1.cra").read_text()
