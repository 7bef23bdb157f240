"""HCRA-DQN / HRM-DQN in the lockstep trainer: the SB3 path's options, rows, SMDP transitions,
schedule and updates, and results that do not depend on K.

Curves cannot equal the SB3 path's: that path draws exploration, random options and batch
indices from the global numpy/torch streams (shared by its two DQNs and the env wrappers),
while the lockstep trainer uses per-seed generators so that seed k does not depend on K.  So
each piece is checked against the SB3 path on the same inputs instead.
"""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch
from stable_baselines3.common.logger import configure
from stable_baselines3.common.utils import polyak_update

from cra_lang import load_machine
from cra_lang.rl.deep.env import Products
from cra_lang.rl.deep.hierarchical import (
    OptionEncoder,
    OptionGenerator,
    OptionsEnv,
    OptionSpace,
    build_hierarchical,
)
from cra_lang.rl.deep.lockstep import build, run
from cra_lang.rl.deep.lockstep_options import OptionInputs, OptionRows
from cra_lang.rl.presets import deep_hyper
from cra_lang.rl.registry import deep_variant
from tests.rl.deep.puck_config import DENSE, SPARSE, config

PROPS = ("T1", "T2", "T3", "E")


def flat(net: torch.nn.Module) -> torch.Tensor:
    """An SB3 Q-network's parameters in StackedQ's row layout (weights transposed)."""
    layers = [m for m in net.modules() if isinstance(m, torch.nn.Linear)]
    return torch.cat([torch.cat([m.weight.detach().T.reshape(-1), m.bias.detach()])
                      for m in layers])[None]


@pytest.mark.parametrize("algo,spec", [("hcra-dqn", SPARSE), ("hrm-dqn", SPARSE),
                                       ("hcra-dqn", DENSE), ("hrm-dqn", DENSE)])
def test_option_rows_equal_the_sb3_paths_generator(algo: str, spec: str) -> None:
    """Encoded OptionRows = `OptionGenerator`'s rows (inputs, rewards, done), step by step."""
    machine = load_machine(spec)
    preset = deep_hyper("a4-dense", r_plus=2.0, r_minus=-3.0)
    env = Products.of("PuckWorld-v0", machine).make(5)
    options = OptionSpace(env, "configs" if algo == "hcra-dqn" else "states")
    enc = OptionEncoder(env, options)
    sb3 = OptionGenerator(env, options, enc, preset.r_plus, preset.r_minus)
    ours = OptionRows(deep_variant(algo), machine, env, options, PROPS, preset)
    assert ours.n == options.rows_per_step(env)
    inputs = OptionInputs(options, machine.num_states, machine.num_counters,
                          env.counter_scale or 1.0, torch.device("cpu"))
    rng = np.random.default_rng(0)
    obs, info = env.reset(seed=5)
    ended = 0
    for _ in range(300):
        u, c = info["machine_state"], np.asarray(info["counters"], dtype=np.int64)
        nxt, _, term, trunc, info = env.step(int(rng.integers(5)))
        feats = {k: v[None] for k, v in info["features"].items()} \
            if not machine.is_constant else None
        mask = sum(1 << i for i, p in enumerate(PROPS) if p in info["labels"])
        r = ours(np.array([u]), c[None], ours.label_of(np.array([mask])), feats,
                 np.array([False]))
        g, g2 = env.ground_part(obs), env.ground_part(nxt)
        o_obs = enc(g[None], np.array([0]), c[None])[0]
        w_x, _, w_r, w_next, w_done = sb3(o_obs, np.array(0), np.concatenate([g2, o_obs[12:]]),
                                         info)
        x = inputs(torch.as_tensor(np.tile(g, (ours.n, 1))),
                   torch.as_tensor(r.src_u[0].copy()), torch.as_tensor(r.src_c[0].copy()))
        x2 = inputs(torch.as_tensor(np.tile(g2, (ours.n, 1))),
                    torch.as_tensor(r.dst_u[0].copy()), torch.as_tensor(r.dst_c[0].copy()))
        np.testing.assert_array_equal(x.numpy(), w_x)
        np.testing.assert_array_equal(x2.numpy(), w_next)
        np.testing.assert_allclose(r.reward[0], w_r, atol=1e-9)
        np.testing.assert_array_equal(r.terminal[0], w_done)
        ended += int(w_done.sum())
        obs = nxt
        if term or trunc:
            obs, info = env.reset()
    assert ended > 0  # some options ended: r⁺/r⁻ were exercised


def sb3_pair(algo: str, **hyper):
    preset = deep_hyper("smoke", **hyper)
    model, _, _ = build_hierarchical(deep_variant(algo), load_machine(SPARSE),
                                             "PuckWorld-v0", preset, 3, 1000)
    model.set_logger(configure(None, []))
    return model, preset


def controller_of(model):
    """The SB3 path's `Controller` (the OptionsEnv inside the option DQN's vec env)."""
    return model.get_env().envs[0].controller


@pytest.mark.parametrize("algo", ["hcra-dqn", "hrm-dqn"])
def test_sizes_and_updates_agree_with_the_sb3_path(algo: str) -> None:
    """Same networks, batches, β, buffers; from SB3's weights, 60 updates of both levels on
    the same batches agree to 1e-5 (the policy over options through the per-seed Adam)."""
    torch.set_num_threads(1)
    hyper = {"learning_rate": 1e-3, "learning_starts": 0, "beta": 3}
    model, _ = sb3_pair(algo, **hyper)
    ctl = controller_of(model)
    ctl.model.set_logger(configure(None, []))
    agent = build(config(algo, SPARSE, 1000, max_steps=1000, **hyper), algo, [3],
                  torch.device("cpu"))
    assert agent.plan.batch == model.batch_size and agent.plan.batch == ctl.batch
    assert agent.plan.gradient_steps == model.gradient_steps == ctl.grad_steps
    assert agent.plan.buffer_rows == model.buffer_size
    assert agent.high.plan.buffer_rows == ctl.model.buffer_size
    assert agent.high.n_slots == int(ctl.model.action_space.n)
    for ours, net in ((agent.q, model.q_net), (agent.high.q, ctl.model.q_net)):
        assert ours.params.shape == flat(net).shape
        ours.params.copy_(flat(net)[0])
        ours.target.copy_(flat(net)[0])
    rng = np.random.default_rng(1)
    for ours, sb3 in ((agent.q, model), (agent.high.q, ctl.model)):
        sb3.max_grad_norm = 0.05  # low: clipping engages
        ours.cfg = replace(ours.cfg, max_grad_norm=0.05)
        dim, n_act, b = sb3.observation_space.shape[0], int(sb3.action_space.n), sb3.batch_size
        data = [(torch.tensor(rng.uniform(0, 1, (b, dim)), dtype=torch.float32),
                 torch.tensor(rng.integers(0, n_act, (b, 1))),
                 torch.tensor(rng.uniform(0, 1, (b, dim)), dtype=torch.float32),
                 torch.tensor(rng.random((b, 1)) < 0.1, dtype=torch.float32),
                 torch.tensor(rng.normal(0, 30, (b, 1)), dtype=torch.float32))
                for _ in range(20 * sb3.gradient_steps)]
        from stable_baselines3.common.buffers import ReplayBufferSamples

        feed = iter([ReplayBufferSamples(*d) for d in data])
        sb3.replay_buffer.sample = lambda batch_size, env=None, feed=feed: next(feed)
        masked = ours is agent.high.q
        for call in range(20):
            sb3.train(gradient_steps=sb3.gradient_steps, batch_size=b)
            for o, a, o2, d, r in data[call * sb3.gradient_steps:(call + 1) * sb3.gradient_steps]:
                ours.update(o[None], a[None, :, 0], r[None, :, 0], o2[None], d[None, :, 0],
                            active=torch.tensor([True]) if masked else None)
            if call % 3 == 2:
                polyak_update(sb3.q_net.parameters(), sb3.q_net_target.parameters(), 1.0)
                ours.sync_target()
        assert torch.allclose(flat(sb3.q_net), ours.params, atol=1e-5, rtol=0)
        assert torch.allclose(flat(sb3.q_net_target), ours.target, atol=1e-5, rtol=0)
        assert not torch.allclose(flat(sb3.q_net), ours.target)


def slot_rule(ground_x: np.ndarray, n: int) -> np.ndarray:
    """A deterministic stand-in for the policy over options (both sides use it)."""
    return (np.abs(np.asarray(ground_x, dtype=np.float64)) * 997).astype(np.int64) % n


@pytest.mark.parametrize("algo,spec", [("hcra-dqn", SPARSE), ("hrm-dqn", DENSE)])
def test_smdp_transitions_equal_the_sb3_options_env(algo: str, spec: str) -> None:
    """Same actions and option choices: the same SMDP transitions reach the policy over options
    (start observation, slot, discounted option return, end observation, terminal)."""
    steps, seed = 400, 7
    cfg = config(algo, spec, steps, max_steps=60, learning_starts=0, train_freq=10 ** 6,
                 exploration_fraction=0.0, exploration_final_eps=0.0)
    agent = build(cfg, algo, [seed], torch.device("cpu"))
    n = agent.high.n_slots
    actions = np.random.default_rng(0).integers(0, 5, steps + 1)
    agent.high.eps = 0.0
    agent.high.greedy = lambda obs, u, c: slot_rule(obs[..., 0], n)
    agent.act = lambda obs, u, c, t: np.array([actions[t]])
    run(agent, steps, 1)

    machine = load_machine(spec)
    products = Products.of("PuckWorld-v0", machine, {"max_steps": 60})
    env = products.make()
    options = OptionSpace(env, "configs" if algo == "hcra-dqn" else "states")
    stored: list[tuple] = []
    ctl = SimpleNamespace(gamma=deep_hyper("smoke").gamma,
                          choose=lambda obs_p, greedy: int(slot_rule(obs_p[0], n)),
                          store=lambda *row: stored.append(row))
    oenv = OptionsEnv(env, options, OptionEncoder(env, options), ctl)
    oenv.reset(seed=seed)
    for t in range(1, steps + 1):
        _, _, term, trunc, _ = oenv.step(int(actions[t]))
        if term or trunc:
            oenv.reset()
    r = agent.high.replay
    assert int(r.count[0]) == len(stored) > 5
    cols = {k: v[0, :len(stored)] for k, v in r.cols.items()}
    for i, (start, slot, ret, end, term, _) in enumerate(stored):
        np.testing.assert_array_equal(env.encode(cols["ground"][i], cols["u"][i:i + 1],
                                                 cols["c"][i:i + 1]).reshape(-1), start)
        np.testing.assert_array_equal(env.encode(cols["next_ground"][i], cols["next_u"][i:i + 1],
                                                 cols["next_c"][i:i + 1]).reshape(-1), end)
        assert cols["slot"][i] == slot and cols["done"][i] == float(term)
        assert cols["reward"][i] == pytest.approx(ret, abs=1e-4)


def test_high_level_schedule_is_the_controllers() -> None:
    """Train calls, target copies and ε of the policy over options, step by step."""
    steps, hyper = 300, {"learning_starts": 40, "train_freq": 3, "target_update_interval": 50,
                         "exploration_fraction": 0.5, "beta": 2}
    model, _ = sb3_pair("hcra-dqn", **hyper)
    ctl = controller_of(model)
    ctl.model.set_logger(configure(None, []))
    sb3: dict[str, list] = {"train": [], "target": []}
    ctl.model.train = lambda gradient_steps, batch_size: sb3["train"].append(
        (ctl.model.num_timesteps, gradient_steps, batch_size))
    import stable_baselines3.common.utils as sb3_utils

    target = []
    real = sb3_utils.polyak_update
    sb3_utils.polyak_update = lambda *a, **k: target.append(ctl.model.num_timesteps)
    agent = build(config("hcra-dqn", SPARSE, steps, **hyper), "hcra-dqn", [0],
                  torch.device("cpu"))
    ours: dict[str, list] = {"train": [], "target": []}
    high = agent.high
    high.train = lambda: ours["train"].append((t, high.plan.gradient_steps, high.plan.batch))
    high.q.sync_target = lambda: ours["target"].append(t)
    ctl.model.replay_buffer.size = lambda: 1
    try:
        for t in range(1, steps + 1):
            ctl.on_env_step(1.0 - t / steps)
            high.after_step(t)
            assert high.eps == pytest.approx(ctl.model.exploration_rate)
    finally:
        sb3_utils.polyak_update = real
    assert ours["train"] == sb3["train"] and ours["train"]
    assert ours["target"] == sorted(set(target)) and ours["target"]


@pytest.mark.slow
@pytest.mark.parametrize("algo,spec", [("hcra-dqn", SPARSE), ("hrm-dqn", DENSE)])
def test_seed_alone_equals_seed_in_a_batch_of_three(algo: str, spec: str) -> None:
    torch.set_num_threads(1)
    cfg = config(algo, spec, 300, max_steps=60, learning_starts=40, train_freq=2,
                 target_update_interval=30)
    three = build(cfg, algo, [4, 5, 6], torch.device("cpu"))
    evals_three, _, _ = run(three, cfg.eval_every, cfg.eval_episodes)
    alone = build(cfg, algo, [5], torch.device("cpu"))
    evals_one, _, _ = run(alone, cfg.eval_every, cfg.eval_episodes)
    assert alone.updates > 0 and alone.high.updates > 0
    for a, b in ((three.q, alone.q), (three.high.q, alone.high.q)):
        assert torch.equal(a.params[1], b.params[0]) and torch.equal(a.target[1], b.target[0])
        assert not torch.equal(a.params[0], a.params[1])
    assert torch.equal(three.high.q.seed_steps[1], alone.high.q.seed_steps[0])
    assert int(three.high.replay.count[1]) == int(alone.high.replay.count[0]) > 0
    for (t, e3), (t1, e1) in zip(evals_three, evals_one, strict=True):
        assert t == t1
        for key in ("return", "success", "progress"):
            assert e3[key][1] == e1[key][0]


def test_the_engine_entry_point_and_memory_plan() -> None:
    """`train_deep_lockstep` runs HRM-DQN seeds; the chunk planner counts its option rows."""
    from cra_lang.rl.deep.lockstep import train_deep_lockstep
    from cra_lang.rl.deep.memory import buffer_bytes_per_seed, rows_per_step

    cfg = config("hrm-dqn", SPARSE, 80, max_steps=40, learning_starts=20, train_freq=4)
    machine = load_machine(SPARSE)
    agent = build(cfg, "hrm-dqn", [0], torch.device("cpu"))
    assert rows_per_step("hrm-dqn", machine, "PuckWorld-v0", {}) == agent.gen.n
    assert rows_per_step("hcra-dqn", machine, "PuckWorld-v0", {}) == build(
        config("hcra-dqn", SPARSE, 80), "hcra-dqn", [0], torch.device("cpu")).gen.n
    assert buffer_bytes_per_seed(cfg, "hrm-dqn") > 80 * agent.gen.n * 30
    curves = train_deep_lockstep(cfg, "hrm-dqn", [0, 1])
    assert [c["seed"] for c in curves] == [0, 1] and curves[0]["steps"] == [0, 40, 80]
    assert curves[0]["facts"]["engine"] == "lockstep"
    assert curves[0]["facts"]["rows_per_step"] == agent.gen.n
    assert curves[0]["facts"]["high_updates"] > 0
