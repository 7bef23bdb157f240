"""The deep lockstep trainer: SB3's schedule and rows, and results that do not depend on K."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch

from cra_lang import load_machine
from cra_lang.rl.deep.dqn import build_dqn
from cra_lang.rl.deep.env import Products
from cra_lang.rl.deep.generators import make_generator
from cra_lang.rl.deep.lockstep import build, epsilon, run, supports
from cra_lang.rl.deep.rows import BatchedRows
from cra_lang.rl.presets import deep_hyper
from cra_lang.rl.registry import deep_variant
from tests.rl.deep.puck_config import DENSE, SPARSE, config


@pytest.mark.slow
@pytest.mark.parametrize("algo,spec", [("cdqn", SPARSE), ("crm-dqn+rs", DENSE), ("dqn", DENSE)])
def test_seed_alone_equals_seed_in_a_batch_of_ten(algo: str, spec: str) -> None:
    torch.set_num_threads(1)
    cfg = config(algo, spec, 240, learning_starts=40, train_freq=2, target_update_interval=30)
    ten = build(cfg, algo, list(range(10)), torch.device("cpu"))
    evals_ten, _, _ = run(ten, cfg.eval_every, cfg.eval_episodes)
    alone = build(cfg, algo, [6], torch.device("cpu"))
    evals_one, _, _ = run(alone, cfg.eval_every, cfg.eval_episodes)
    assert alone.updates > 0
    assert torch.equal(ten.q.params[6], alone.q.params[0])
    assert torch.equal(ten.q.target[6], alone.q.target[0])
    for (t, e10), (t1, e1) in zip(evals_ten, evals_one, strict=True):
        assert t == t1
        for key in ("return", "success", "progress"):
            assert e10[key][6] == e1[key][0]
    assert not torch.equal(ten.q.params[6], ten.q.params[5])  # seeds really differ


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["cdqn", "hcra-dqn"])
def test_double_q_keeps_seeds_apart_and_changes_the_curve(algo: str) -> None:
    """double_q=1: seed k alone still equals seed k in a batch, and it trains other weights."""
    torch.set_num_threads(1)
    small = {"learning_starts": 40, "train_freq": 2, "target_update_interval": 30}
    cfg = config(algo, DENSE, 200, double_q=1, **small)
    three = build(cfg, algo, [0, 1, 2], torch.device("cpu"))
    run(three, cfg.eval_every, cfg.eval_episodes)
    alone = build(cfg, algo, [2], torch.device("cpu"))
    run(alone, cfg.eval_every, cfg.eval_episodes)
    assert alone.updates > 0 and torch.equal(three.q.params[2], alone.q.params[0])
    plain = build(config(algo, DENSE, 200, **small), algo, [2], torch.device("cpu"))
    run(plain, cfg.eval_every, cfg.eval_episodes)
    assert not torch.equal(plain.q.params[0], alone.q.params[0])


def test_schedule_is_sb3s(monkeypatch: pytest.MonkeyPatch) -> None:
    """Train calls (with β gradient steps, |U|-scaled batch), target updates and ε per step."""
    steps, hyper = 400, {"learning_starts": 50, "train_freq": 3, "target_update_interval": 70,
                         "exploration_fraction": 0.5, "beta": 3}
    preset = deep_hyper("smoke", **hyper)
    model, _ = build_dqn(deep_variant("cdqn"), load_machine(SPARSE), "PuckWorld-v0", preset, 0,
                         steps)
    sb3: dict[str, list] = {"train": [], "target": [], "eps": []}
    model.train = lambda gradient_steps, batch_size: sb3["train"].append(
        (model.num_timesteps, gradient_steps, batch_size))
    import stable_baselines3.dqn.dqn as sb3_dqn

    def polyak(*args, **kwargs) -> None:  # SB3 calls it twice per update (weights, BN stats)
        if not sb3["target"] or sb3["target"][-1] != model.num_timesteps:
            sb3["target"].append(model.num_timesteps)

    monkeypatch.setattr(sb3_dqn, "polyak_update", polyak)
    model.learn(steps)
    assert sb3["target"] and sb3["train"]
    cfg = config("cdqn", SPARSE, steps, **hyper)
    agent = build(cfg, "cdqn", [0], torch.device("cpu"))
    ours: dict[str, list] = {"train": [], "target": []}
    agent.train = lambda: ours["train"].append(
        (t, agent.plan.gradient_steps, agent.plan.batch))
    agent.q.sync_target = lambda: ours["target"].append(t)
    for t in range(1, steps + 1):
        agent.replay.steps = t  # the buffer is non-empty, as after a real step
        agent.after_step(t)
        model._current_progress_remaining = 1.0 - t / steps
        assert agent.eps == pytest.approx(model.exploration_schedule(1.0 - t / steps))
    # SB3 rounds the budget up to whole rollouts of train_freq steps (402 here); we stop at 400
    assert sb3["train"][-1][0] > steps
    assert ours["train"] == [x for x in sb3["train"] if x[0] <= steps]
    assert ours["target"] == [t for t in sb3["target"] if t <= steps]
    assert epsilon(preset, 0, steps) == 1.0


@pytest.mark.parametrize("algo,spec", [("cdqn", SPARSE), ("crm-dqn", SPARSE), ("dqn", SPARSE),
                                       ("cdqn+rs", DENSE), ("crm-dqn+rs", DENSE)])
def test_rows_equal_the_sb3_paths_generator(algo: str, spec: str) -> None:
    """Encoded rows of BatchedRows = the SB3 buffer's generator rows, step by step."""
    machine = load_machine(spec)
    preset = deep_hyper("a4-dense")
    products = Products.of("PuckWorld-v0", machine)
    env = products.make(5)
    a = deep_variant(algo)
    gen = make_generator(a, env, preset)
    rows = BatchedRows(a, machine, env.configs, ("T1", "T2", "T3", "E"), preset.gamma,
                       preset.omega)
    rng = np.random.default_rng(0)
    obs, info = env.reset(seed=5)
    for _ in range(300):
        u, c = info["machine_state"], np.asarray(info["counters"], dtype=np.int64)
        nxt, rew, term, trunc, info = env.step(int(rng.integers(5)))
        feats = {k: v[None] for k, v in info["features"].items()} \
            if not machine.is_constant else None
        mask = sum(1 << i for i, p in enumerate(("T1", "T2", "T3", "E")) if p in info["labels"])
        r = rows(np.array([u]), c[None], rows.label_of(np.array([mask])), feats)
        if gen is None:  # DQN: the real transition only
            assert (r.src_u[0, 0], r.dst_u[0, 0]) == (u, info["machine_state"])
            assert r.reward[0, 0] == pytest.approx(rew) and r.terminal[0, 0] == term
        else:
            w_obs, _, w_rew, w_next, w_term = gen(obs, np.array(0), nxt, info)
            enc = env.encode(env.ground_part(obs), r.src_u[0], r.src_c[0])
            enc_next = env.encode(env.ground_part(nxt), r.dst_u[0], r.dst_c[0])
            np.testing.assert_array_equal(enc, w_obs)
            np.testing.assert_array_equal(enc_next, w_next)
            np.testing.assert_allclose(r.reward[0], w_rew, atol=1e-9)
            np.testing.assert_array_equal(r.terminal[0], w_term)
        obs = nxt
        if term or trunc:
            obs, info = env.reset()


def test_supports_the_discrete_deep_algorithms_on_puckworld() -> None:
    assert supports("cdqn", "PuckWorld-v0") and supports("dqn", "PuckWorld-v0")
    assert supports("hcra-dqn", "PuckWorld-v0") and supports("hrm-dqn", "PuckWorld-v0")
    assert not supports("sac", "PuckWorld-v0")
    assert not supports("cql", "PuckWorld-v0")
    assert not supports("cdqn", "OfficeWorld-v0")


def test_the_specs_parameters_reach_the_trainer() -> None:
    """`--param N=1` trains on N = 1 (the barrier study of issue 29 found runs that silently
    trained on the spec's default N = 10): the machine and the memory plan read the params."""
    from cra_lang.rl.deep.memory import buffer_bytes_per_seed

    spec = "specs/puckworld/t1t2t3_dense_n.cra"
    cfg = config("cdqn", spec, 60, learning_starts=40)
    cfg.params = {"N": 1}
    one = build(cfg, "cdqn", [0], torch.device("cpu"))
    cfg.params = {}
    ten = build(cfg, "cdqn", [0], torch.device("cpu"))
    assert one.machine.initial()[1] == (1, 1, 1) and ten.machine.initial()[1] == (10, 10, 10)
    assert one.gen.n < ten.gen.n  # fewer reachable configurations to learn from
    cfg.params = {"N": 1}
    small = buffer_bytes_per_seed(cfg, "cdqn")
    cfg.params = {}
    assert small < buffer_bytes_per_seed(cfg, "cdqn")
