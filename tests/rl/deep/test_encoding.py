"""`counter_encoding` (cra_lang/rl/encoding.py): one-hot and thermometer counter columns.

Pinned: the columns decode back to the configuration (numpy, the product env's observations,
the SB3 path's decoder); the deep lockstep trainer's device encoding equals the SB3 path's
product observations and option-network inputs exactly; bounds come from the reachable set
and unbounded counters are refused in one line; both trainers learn the counting toy with
either code; seed k alone equals seed k in a batch.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch

from cra_lang import load_machine
from cra_lang.machine.counterfactual import ReachableConfigurations
from cra_lang.rl.deep.env import Decoder, make_product
from cra_lang.rl.deep.lockstep import build, run
from cra_lang.rl.encoding import CounterCode, UnboundedCounters, counter_code
from tests.rl.deep import toy
from tests.rl.deep.puck_config import SPARSE, config

KINDS = ("onehot", "thermometer")

UNBOUNDED = """
machine up
propositions A, B exclusive
counters n = 0
states u
start u
accept done
u -> u on A do n += 1
u -> done on B and n != 0 reward 1
u -> u otherwise
"""


@pytest.mark.parametrize("kind", KINDS)
def test_columns_by_hand_and_back(kind: str) -> None:
    m = load_machine(SPARSE)  # n1, n2, n3 each in [0, 10]
    code = CounterCode.of(m, kind)
    assert code.low.tolist() == [0, 0, 0] and code.high.tolist() == [10, 10, 10]
    x = code.encode(np.array([3, 0, 10]))
    if kind == "onehot":
        assert code.width == 33
        want = np.zeros(33, np.float32)
        want[[3, 11 + 0, 22 + 10]] = 1.0
    else:
        assert code.width == 30
        want = np.zeros(30, np.float32)
        want[0:3] = 1.0  # n1 = 3: three ones; n2 = 0: none; n3 = 10: all ten
        want[20:30] = 1.0
    np.testing.assert_array_equal(x, want)
    reach = ReachableConfigurations(m)
    np.testing.assert_array_equal(code.decode(code.encode(reach.counters)), reach.counters)
    # outside the range (only past the horizon): the nearest end
    np.testing.assert_array_equal(code.decode(code.encode(np.array([-2, 11, 5]))), [0, 10, 5])


@pytest.mark.parametrize("kind", KINDS)
def test_product_observations_decode_to_the_configuration(kind: str) -> None:
    """The SB3 path's product env with the code: the observation space holds every
    observation, and `Decoder` reads each step's configuration back."""
    m = load_machine(toy.SPEC)  # n in [0, 3], pressed down by A
    env = make_product(toy.ENV_ID, m, seed=2, counter_encoding=kind)
    code = env.counter_code
    assert env.observation_space.shape == (1 + m.num_states + code.width,)
    decode = Decoder.of(env)
    rng = np.random.default_rng(0)
    obs, info = env.reset(seed=2)
    seen = set()
    for _ in range(200):
        u, c = decode(obs)
        assert (int(u[0]), tuple(c[0])) == (info["machine_state"], tuple(info["counters"]))
        assert env.observation_space.contains(obs)
        seen.add(tuple(c[0]))
        obs, _, term, trunc, info = env.step(int(rng.integers(2)))
        if term or trunc:
            obs, info = env.reset()
    assert seen == {(3,), (2,), (1,), (0,)}


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("algo", ["cdqn", "hcra-dqn"])
def test_the_lockstep_encoding_equals_the_sb3_paths(kind: str, algo: str) -> None:
    """Network inputs of the lockstep trainer (acting encoder and replay; the option network's
    inputs for HCRA-DQN) equal the SB3 path's product observations (`CRAEnv.encode`; the
    option encoder) for the same ground observations and configurations."""
    from cra_lang.rl.deep.hierarchical import OptionEncoder, OptionSpace

    m = load_machine(SPARSE)
    agent = build(config(algo, SPARSE, 10, counter_encoding=kind), algo, [0],
                  torch.device("cpu"))
    env = make_product("PuckWorld-v0", m, scale=agent.replay.scale, counter_encoding=kind)
    reach = ReachableConfigurations(m)
    rng = np.random.default_rng(1)
    pick = rng.integers(0, len(reach), 50)
    ground = rng.uniform(-1, 1, (50, 12)).astype(np.float32)
    u, c = reach.states[pick], reach.counters[pick]
    if algo == "cdqn":
        got = agent.encode(ground[None], u[None], c[None])[0].numpy()
        np.testing.assert_array_equal(got, env.encode(ground, u, c))
        return
    options = OptionSpace(env, "configs")
    opts = rng.integers(0, len(options), 50)
    want = OptionEncoder(env, options)(ground, opts, c)
    got = agent.inputs(torch.as_tensor(ground), torch.as_tensor(opts), torch.as_tensor(c))
    np.testing.assert_array_equal(got.numpy(), want)


def test_scaled_is_no_code_and_unbounded_counters_are_refused(tmp_path: Any,
                                                              capsys: Any) -> None:
    from cra_lang.cli.main import main

    assert counter_code(load_machine(SPARSE), "scaled") is None
    with pytest.raises(UnboundedCounters, match="needs bounded counters"):
        CounterCode.of(load_machine(UNBOUNDED), "onehot")
    spec = tmp_path / "up.cra"
    spec.write_text(UNBOUNDED)
    code = main(["train", str(spec), "--env", toy.ENV_ID, "--algo", "dqn", "--preset", "smoke",
                 "--steps", "20", "--set", "counter_encoding=thermometer", "--quiet",
                 "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1
    assert err[0].startswith("error: dqn: counter_encoding=thermometer needs bounded counters")
    assert main(["train", str(spec), "--env", toy.ENV_ID, "--algo", "dqn", "--steps", "20",
                 "--set", "counter_encoding=binary", "--out", str(tmp_path / "y")]) == 2
    assert capsys.readouterr().err.strip() == (
        "error: --set counter_encoding='binary': must be one of scaled, onehot, thermometer")


@pytest.mark.slow
@pytest.mark.parametrize("engine,kind", [("lockstep", "onehot"), ("process", "thermometer"),
                                         ("lockstep", "thermometer")])
def test_cra_train_learns_the_counting_task_with_a_code(tmp_path: Any, engine: str, kind: str,
                                                        capsys: Any) -> None:
    from cra_lang.cli.main import main

    spec = tmp_path / "press3.cra"
    spec.write_text(toy.SPEC)
    out = tmp_path / "run"
    code = main(["train", str(spec), "--env", toy.ENV_ID, "--algo", "cdqn,dqn", "--preset",
                 "smoke", "--steps", "1600", "--seeds", "1", "--eval-every", "400",
                 "--eval-episodes", "5", "--workers", "1", "--engine", engine, "--quiet",
                 "--set", f"counter_encoding={kind}", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    for algo in ("cdqn", "dqn"):
        curve = json.loads((out / algo / "seed_0.json").read_text())
        assert curve["final_success"] >= 0.8, (algo, curve["success"])
    assert json.loads((out / "config.json").read_text())["hypers"]["cdqn"][
        "counter_encoding"] == kind


@pytest.mark.slow
@pytest.mark.parametrize("algo,kind", [("cdqn", "onehot"), ("hcra-dqn", "thermometer")])
def test_seed_alone_equals_seed_in_a_batch_with_a_code(algo: str, kind: str) -> None:
    torch.set_num_threads(1)
    small = {"learning_starts": 40, "train_freq": 2, "target_update_interval": 30}
    cfg = config(algo, SPARSE, 200, max_steps=60, counter_encoding=kind, **small)
    three = build(cfg, algo, [0, 1, 2], torch.device("cpu"))
    run(three, cfg.eval_every, cfg.eval_episodes)
    alone = build(cfg, algo, [1], torch.device("cpu"))
    run(alone, cfg.eval_every, cfg.eval_episodes)
    assert alone.updates > 0 and torch.equal(three.q.params[1], alone.q.params[0])
    plain = build(config(algo, SPARSE, 200, max_steps=60, **small), algo, [1],
                  torch.device("cpu"))
    assert plain.q.params.shape[1] < alone.q.params.shape[1]  # more input columns
