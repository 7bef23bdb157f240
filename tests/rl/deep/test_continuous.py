"""SAC and TD3 through the registry, the counterfactual buffer and `cra train` (Box actions)."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

pytest.importorskip("stable_baselines3")

from cra_lang.cli.main import main
from cra_lang.rl.deep.continuous import ActionSpaceError, build_continuous, continuous_kwargs
from cra_lang.rl.deep.env import Products
from cra_lang.rl.deep.train import train_deep
from cra_lang.rl.presets import SB3_CONTINUOUS
from cra_lang.rl.registry import DEEP, deep_variant, default_preset, names
from tests.rl.deep import toy

FAST = replace(SB3_CONTINUOUS, learning_starts=100, batch_size=64, net_arch=(64, 64),
               eval_every=250, eval_episodes=5)


def test_the_registry_names_six_continuous_algorithms() -> None:
    cont = [n for n in names(DEEP) if deep_variant(n).continuous]
    assert cont == ["sac", "c-sac", "crm-sac", "td3", "c-td3", "crm-td3"]
    assert [deep_variant(n).counterfactuals for n in cont[:3]] == ["none", "configs", "states"]
    assert default_preset(DEEP, "X-v0", True, continuous=True) == "sb3-continuous"


@pytest.mark.slow
def test_counterfactual_sac_learns_the_counting_toy() -> None:
    """Press A three times, then B: c-SAC's greedy policy is optimal within 1,000 steps."""
    curve = train_deep("c-sac", toy.SPEC, toy.CONTINUOUS_ENV_ID, 1000, 0, preset=FAST)
    assert curve.success[-1] == 1.0, curve.success
    assert curve.success[0] == 0.0  # not solved before learning


def test_counterfactual_rows_fill_the_buffer() -> None:
    from cra_lang import load_machine

    machine = load_machine(toy.SPEC)
    plain, _ = build_continuous(deep_variant("td3"), machine, toy.CONTINUOUS_ENV_ID, FAST, 0, 50)
    cf, _ = build_continuous(deep_variant("c-td3"), machine, toy.CONTINUOUS_ENV_ID, FAST, 0, 50)
    for model in (plain, cf):
        model.learn(50)
    assert plain.replay_buffer.size() == 50
    assert cf.replay_buffer.size() > 3 * 50  # every reachable configuration's row
    assert plain.action_noise is not None  # TD3 explores by Gaussian action noise


def test_sac_refuses_discrete_actions() -> None:
    from cra_lang import load_machine

    gen = Products.of(toy.ENV_ID, load_machine(toy.SPEC)).make()
    with pytest.raises(ActionSpaceError, match="needs a continuous"):
        continuous_kwargs(deep_variant("sac"), FAST, gen, 10, 1)


@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "press3.cra"
    path.write_text(toy.SPEC)
    return path


@pytest.mark.slow
def test_cra_train_runs_sac_and_counterfactual_sac(spec, tmp_path, capsys) -> None:
    out = tmp_path / "run"
    code = main(["train", str(spec), "--env", toy.CONTINUOUS_ENV_ID, "--algo", "sac,c-sac",
                 "--steps", "300", "--seeds", "1", "--eval-every", "150", "--eval-episodes",
                 "2", "--set", "learning_starts=50", "--set", "batch_size=16", "--workers", "1",
                 "--quiet", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    config = json.loads((out / "config.json").read_text())
    assert config["preset"] == "sb3-continuous"
    for algo in ("sac", "c-sac"):
        curve = json.loads((out / algo / "seed_0.json").read_text())
        assert curve["family"] == "deep" and curve["steps"] == [0, 150, 300]


@pytest.mark.parametrize("env_id, algo, message", [
    (toy.ENV_ID, "sac", "has discrete actions"),
    (toy.CONTINUOUS_ENV_ID, "cdqn", "has continuous actions"),
])
def test_the_wrong_action_space_is_one_line(spec, tmp_path, capsys, env_id, algo, message):
    code = main(["train", str(spec), "--env", env_id, "--algo", algo, "--steps", "100",
                 "--seeds", "1", "--quiet", "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip()
    assert code == 1 and len(err.splitlines()) == 1 and message in err, err
