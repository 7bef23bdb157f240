"""`obs_normalize`: the ground-observation scaling, the same in both deep trainers.

The mapping on hand values (finite, infinite, empty and float32-overflowing bounds), the two
trainers' network inputs for the same ground observations, and "off" as the code path without
the option (same parameters, no wrapper built).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch
from gymnasium import spaces

from cra_lang import load_machine
from cra_lang.cli.main import main
from cra_lang.envs.puckworld import MAX_SPEED
from cra_lang.envs.vector_puck import VectorPuckWorld
from cra_lang.rl.deep import train as train_mod
from cra_lang.rl.deep.env import Products, make_product
from cra_lang.rl.deep.generators import make_generator
from cra_lang.rl.deep.lockstep import build, run
from cra_lang.rl.deep.normalize import (
    BoxScaling,
    ScaledBatch,
    ScaledGround,
    scaled_ground,
    scaling,
)
from cra_lang.rl.presets import deep_hyper
from cra_lang.rl.registry import deep_variant
from tests.rl.deep import toy
from tests.rl.deep.puck_config import DENSE, SPARSE, config

PROPS = ("T1", "T2", "T3", "E")


# ------------------------------------------------------------------------ the mapping
def test_box_bounds_map_to_minus_one_one_and_infinite_bounds_stay():
    space = spaces.Box(np.array([0.0, -0.05, -np.inf, 2.0, -3.4e38, 0.0], np.float32),
                       np.array([1.0, 0.05, np.inf, 2.0, 3.4e38, np.inf], np.float32))
    s = BoxScaling.of(space)
    x = np.array([[0.0, -0.05, 7.0, 2.0, 5.0, 3.0],      # lower bounds -> -1
                  [1.0, 0.05, -3.0, 2.0, -6.0, 0.0],      # upper bounds -> +1
                  [0.25, 0.0, 0.0, 2.0, 0.0, 1.0],        # inside
                  [1.5, -0.1, 1.0, 2.0, 1.0, 1.0]], np.float32)  # outside: not clipped
    y = s(x)
    assert y.dtype == np.float32 and y.shape == x.shape
    np.testing.assert_array_equal(y[:2, :2], [[-1.0, -1.0], [1.0, 1.0]])  # exact at the bounds
    np.testing.assert_allclose(y[2, :2], [-0.5, 0.0], atol=1e-6)
    np.testing.assert_allclose(y[3, :2], [2.0, -2.0], atol=1e-5)
    # infinite, empty (high == low) and float32-overflowing widths: left as they are
    np.testing.assert_array_equal(y[:, 2:], x[:, 2:])
    batched = s(np.broadcast_to(x, (3, 4, 6)))  # any leading shape
    np.testing.assert_array_equal(batched[1], y)
    out = s.space(space)
    np.testing.assert_array_equal(out.low, np.float32([-1, -1, -np.inf, 2, -3.4e38, 0]))
    np.testing.assert_array_equal(out.high, np.float32([1, 1, np.inf, 2, 3.4e38, np.inf]))


def test_modes():
    box = spaces.Box(0.0, 1.0, shape=(2,))
    assert scaling("off", box) is None
    assert scaling("box", spaces.Discrete(4)) is None  # one-hot ground: nothing to scale
    assert isinstance(scaling("box", box), BoxScaling)
    with pytest.raises(ValueError, match="obs_normalize='boxx': must be one of off, box"):
        scaling("boxx", box)


def test_puckworld_velocity_is_scaled_like_the_positions():
    """The product observation's ground part is the scaled ground, its machine part as off."""
    machine = load_machine(SPARSE)
    raw = make_product("PuckWorld-v0", machine, seed=3)
    scaled = make_product("PuckWorld-v0", machine, seed=3, obs_normalize="box")
    assert isinstance(scaled.env, ScaledGround) and not isinstance(raw.env, ScaledGround)
    assert scaled_ground(raw.env, "off") is raw.env
    s = BoxScaling.of(raw.env.observation_space)
    o_raw, _ = raw.reset(seed=3)
    o_sc, _ = scaled.reset(seed=3)
    for _ in range(15):  # accelerate right
        o_raw, *_ = raw.step(1)
        o_sc, *_ = scaled.step(1)
    np.testing.assert_array_equal(o_sc[:12], s(o_raw[:12]))
    np.testing.assert_array_equal(o_sc[12:], o_raw[12:])
    # v_x in [-MAX_SPEED, MAX_SPEED] -> v_x / MAX_SPEED
    assert o_raw[2] > 0.03 and o_sc[2] == pytest.approx(o_raw[2] / MAX_SPEED, abs=1e-5)
    assert np.all(np.abs(o_sc[:12]) <= 1.0)
    np.testing.assert_array_equal(scaled.observation_space.low[:12], -1.0)
    np.testing.assert_array_equal(scaled.observation_space.high[:12], 1.0)


# ------------------------------------------------------------------------ both trainers
@pytest.mark.parametrize("algo,spec", [("cdqn", SPARSE), ("crm-dqn+rs", DENSE)])
def test_both_trainers_feed_the_network_the_same_inputs(algo: str, spec: str):
    """For the same ground states (the batched env equals PuckWorld-v0 step by step), the
    lockstep agent's acting inputs and stored rows equal the SB3 path's product observations
    and buffer rows, with obs_normalize=box; and both differ from the raw ones."""
    machine = load_machine(spec)
    a = deep_variant(algo)
    preset = deep_hyper("smoke", obs_normalize="box")
    products = Products.of("PuckWorld-v0", machine, {"max_steps": 120}, "box")
    env = products.make(5)
    gen = make_generator(a, env, preset)
    agent = build(config(algo, spec, 300, obs_normalize="box"), algo, [5], torch.device("cpu"))
    assert isinstance(agent.env, ScaledBatch)
    rng = np.random.default_rng(1)
    obs, info = env.reset(seed=5)
    g = agent.env.reset(seeds=[5])
    n, seen_fast = agent.gen.n, 0.0
    for t in range(300):
        u = np.array([info["machine_state"]])
        c = np.asarray(info["counters"], dtype=np.int64)[None]
        x = agent.encode(g[:, None], u[:, None], c[:, None, :])[0, 0].numpy()
        np.testing.assert_array_equal(x, obs)  # what the network acts on
        action = int(rng.integers(5))
        nxt, _, term, trunc, info = env.step(action)
        g_next, masks, ground_term, _ = agent.env.step(np.array([action]))
        feats = agent.env.features() if agent.features else None
        agent.store(g, np.array([action]), g_next, u, c, agent.gen.label_of(masks), feats,
                    ground_term)
        w_obs, _, _, w_next, _ = gen(obs, np.array(action), nxt, info)
        s_obs, _, _, s_next, _ = agent.replay.sample(t * n + np.arange(n)[None])
        np.testing.assert_array_equal(s_obs[0].numpy(), w_obs)  # what the network trains on
        np.testing.assert_array_equal(s_next[0].numpy(), w_next)
        seen_fast = max(seen_fast, float(np.abs(obs[2:4]).max()))
        obs, g = nxt, g_next
        if term or trunc:
            obs, info = env.reset()
            g = agent.env.reset(mask=np.array([True]))
    assert seen_fast > 0.2  # the velocity columns really are scaled (raw |v| <= 0.05)


def test_the_sb3_builders_and_evaluation_use_the_scaled_envs(monkeypatch):
    machine = load_machine(SPARSE)
    preset = deep_hyper("smoke", obs_normalize="box")
    seen = []
    real = train_mod.greedy_evaluator
    monkeypatch.setattr(train_mod, "greedy_evaluator",
                        lambda model, env, *a: seen.append(env) or real(model, env, *a))
    for algo in ("cdqn", "hcra-dqn"):
        model, _, _ = train_mod.build(deep_variant(algo), machine, "PuckWorld-v0", preset, 0,
                                      200, 1, None)
        obs = model.env.reset()
        assert np.all(np.abs(obs[0, :12]) <= 1.0) and obs[0, :12].min() < 0.0
    (eval_env,) = seen  # the flat path's evaluation env (hcra-dqn's is built by its builder)
    assert isinstance(eval_env.env, ScaledGround)


def test_the_lockstep_option_layer_stores_scaled_grounds():
    """HRM-DQN in lockstep: option rows, SMDP transitions and evaluation envs are scaled
    (acting only: learning_starts past the budget, so no gradient step is taken)."""
    cfg = config("hrm-dqn", SPARSE, 150, learning_starts=1000, obs_normalize="box")
    agent = build(cfg, "hrm-dqn", [0, 1], torch.device("cpu"))
    run(agent, cfg.steps, 1)
    assert isinstance(agent.env_factory(2), ScaledBatch)
    grounds = agent.replay.host["grounds"][:, :150]
    smdp = agent.high.replay.cols["ground"][:, :int(agent.high.replay.sizes().min())]
    assert smdp.shape[1] > 0
    for g in (grounds, smdp):
        assert np.all(np.abs(g) <= 1.0) and g.min() < -0.5
    assert np.abs(grounds[..., 2:4]).max() > 0.2  # velocities scaled (raw |v| <= 0.05)


# ------------------------------------------------------------------------ off = unchanged
@pytest.mark.slow
def test_off_builds_no_wrapper_and_trains_as_without_the_option():
    """A config without the key (as main wrote it) and one with obs_normalize=off train the
    same parameters; box trains different ones."""
    torch.set_num_threads(1)
    kw = {"learning_starts": 40, "train_freq": 2, "target_update_interval": 30}
    without = config("cdqn", SPARSE, 240, **kw)
    assert "obs_normalize" not in without.hypers["cdqn"]
    off = config("cdqn", SPARSE, 240, **kw)
    off.hypers["cdqn"]["obs_normalize"] = "off"
    agents = {}
    for name, cfg in (("without", without), ("off", off),
                      ("box", config("cdqn", SPARSE, 240, obs_normalize="box", **kw))):
        agents[name] = build(cfg, "cdqn", [0, 1], torch.device("cpu"))
        agents[name].evals = run(agents[name], cfg.eval_every, cfg.eval_episodes)[0]
    for name in ("without", "off"):
        assert type(agents[name].env) is VectorPuckWorld
        assert type(agents[name].env_factory(2)) is VectorPuckWorld
    assert torch.equal(agents["without"].q.params, agents["off"].q.params)
    assert torch.equal(agents["without"].q.target, agents["off"].q.target)
    assert not torch.equal(agents["without"].q.params, agents["box"].q.params)


# ------------------------------------------------------------------------ the flag
def test_set_obs_normalize_is_validated_and_recorded(tmp_path, capsys):
    spec = tmp_path / "press3.cra"
    spec.write_text(toy.SPEC)
    base = ["train", str(spec), "--env", toy.ENV_ID, "--algo", "cdqn", "--preset", "smoke",
            "--steps", "60", "--seeds", "1", "--eval-every", "30", "--eval-episodes", "1",
            "--workers", "1", "--quiet"]
    assert main([*base, "--out", str(tmp_path / "bad"), "--set", "obs_normalize=yes"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: --set obs_normalize='yes': must be one of off, box"]
    assert not (tmp_path / "bad").exists()
    assert main([*base, "--out", str(tmp_path / "box"), "--set", "obs_normalize=box"]) == 0
    hyper = json.loads((tmp_path / "box" / "config.json").read_text())["hypers"]["cdqn"]
    assert hyper["obs_normalize"] == "box"
    assert main([*base, "--out", str(tmp_path / "off")]) == 0
    hyper = json.loads((tmp_path / "off" / "config.json").read_text())["hypers"]["cdqn"]
    assert "obs_normalize" not in hyper  # identity of experiments written before the option
