"""The counterfactual buffer stores exactly what the generator returns, per env, with SB3 flags."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

pytest.importorskip("stable_baselines3")

from stable_baselines3 import DQN, SAC
from stable_baselines3.common.vec_env import DummyVecEnv

from cra_lang.rl.deep.buffer import CounterfactualReplayBuffer


class Clock(gym.Env):
    """obs = [env id, episode, t]; truncated after `limit` steps, terminated at t == `end`."""

    def __init__(self, env_id: int, limit: int = 5, end: int | None = None,
                 continuous: bool = False):
        self.env_id, self.limit, self.end = env_id, limit, end
        self.observation_space = spaces.Box(-1e6, 1e6, shape=(3,), dtype=np.float32)
        self.action_space = (spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32) if continuous
                             else spaces.Discrete(2))
        self.episode, self.t = -1, 0

    def _obs(self):
        return np.array([self.env_id, self.episode, self.t], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.episode, self.t = self.episode + 1, 0
        return self._obs(), {"labels": frozenset()}

    def step(self, action):
        self.t += 1
        terminated = self.end is not None and self.t == self.end
        truncated = self.t >= self.limit and not terminated
        return self._obs(), 0.0, terminated, truncated, {"labels": frozenset({"a"})}


class Recorder:
    """A toy generator: 1 + t % 3 rows per step, row j terminal iff j == 1; records its output."""

    def __init__(self):
        self.calls: list[tuple] = []

    def __call__(self, obs, action, next_obs, info):
        m = 1 + int(obs[2]) % 3
        j = np.arange(m, dtype=np.float32)
        o = np.repeat(obs[None], m, axis=0)
        o[:, 2] += 100 * j  # make every row distinguishable
        nxt = np.repeat(next_obs[None], m, axis=0)
        out = (o, np.repeat(np.asarray(action)[None], m, axis=0), j + obs[0] * 10, nxt, j == 1)
        self.calls.append((obs.copy(), next_obs.copy(), info, out))
        return out


def _run(n_envs: int, end: int | None, algo=DQN, continuous=False, steps=40):
    rec = Recorder()
    env = DummyVecEnv([lambda i=i: Clock(i, end=end, continuous=continuous)
                       for i in range(n_envs)])
    model = algo("MlpPolicy", env, learning_starts=10_000, buffer_size=10_000, seed=0,
                 replay_buffer_class=CounterfactualReplayBuffer,
                 replay_buffer_kwargs={"generator": rec}, device="cpu")
    model.learn(steps)
    return rec, model.replay_buffer


@pytest.mark.parametrize("end", [None, 3])
def test_buffer_holds_every_env_and_exactly_the_generated_rows(end):
    rec, buf = _run(n_envs=2, end=end)
    obs, nxt, _, rew, _, _ = buf.stored()
    want_obs = np.concatenate([c[3][0] for c in rec.calls])
    np.testing.assert_array_equal(obs, want_obs)
    np.testing.assert_array_equal(rew, np.concatenate([c[3][2] for c in rec.calls]))
    np.testing.assert_array_equal(nxt, np.concatenate([c[3][3] for c in rec.calls]))
    # every env contributed, each with its own transitions
    assert set(np.unique(obs[:, 0])) == {0.0, 1.0}
    assert len(rec.calls) == 40  # 20 vec steps x 2 envs (train_freq 4 divides it)
    # the generator saw the terminal observation, never the post-reset one
    for o, n, _, _ in rec.calls:
        assert n[1] == o[1] and n[2] == o[2] + 1 and n[0] == o[0]


def test_terminal_and_timeout_flags():
    rec, buf = _run(n_envs=2, end=None)  # only time-limit truncation at t = 5
    _, nxt, _, _, done, timeout = buf.stored()
    term_row = np.concatenate([c[3][4] for c in rec.calls])
    cut = nxt[:, 2] == 5
    np.testing.assert_array_equal(done.astype(bool), term_row | cut)
    np.testing.assert_array_equal(timeout.astype(bool), cut & ~term_row)
    assert cut.any() and (cut & ~term_row).any()


def test_real_termination_is_not_a_timeout():
    rec, buf = _run(n_envs=1, end=3)
    _, _, _, _, done, timeout = buf.stored()
    term_row = np.concatenate([c[3][4] for c in rec.calls])
    # the real env terminated at t = 3 but the generator decides each row's terminal flag
    np.testing.assert_array_equal(done.astype(bool), term_row)
    assert not timeout.any()


def test_no_generator_is_plain_replay():
    env = DummyVecEnv([lambda i=i: Clock(i) for i in range(2)])
    model = DQN("MlpPolicy", env, learning_starts=10_000, buffer_size=1000, seed=0,
                replay_buffer_class=CounterfactualReplayBuffer, device="cpu")
    model.learn(20)
    obs, nxt, _, _, done, timeout = model.replay_buffer.stored()
    assert obs.shape[0] == model.num_timesteps
    np.testing.assert_array_equal(nxt[:, 2], obs[:, 2] + 1)
    np.testing.assert_array_equal(done.astype(bool), nxt[:, 2] == 5)
    np.testing.assert_array_equal(timeout, done)


def test_ring_wraps_and_keeps_newest():
    buf = CounterfactualReplayBuffer(7, spaces.Box(-1, 1, (1,)), spaces.Discrete(2),
                                     device="cpu")
    for start in range(0, 20, 4):
        rows = np.arange(start, start + 4, dtype=np.float32)[:, None]
        z = np.zeros(4)
        buf.extend_rows(rows, rows, z, z, z, z)
    assert buf.full and buf.size() == 7
    np.testing.assert_array_equal(buf.stored()[0][:, 0], np.arange(13, 20))
    big = np.arange(30, dtype=np.float32)[:, None]
    z = np.zeros(30)
    buf.extend_rows(big, big, z, z, z, z)
    np.testing.assert_array_equal(buf.stored()[0][:, 0], np.arange(23, 30))
    assert buf.sample(5).observations.shape == (5, 1)


def test_sac_uses_the_same_buffer():
    rec, buf = _run(n_envs=2, end=None, algo=SAC, continuous=True, steps=20)
    assert buf.size() == sum(c[3][0].shape[0] for c in rec.calls)
    assert buf.actions.shape[-1] == 1


def test_product_generator_rows_per_env_with_machine_terminal_flags():
    """The real generator (CRAEnv over reachable configurations) through the training vec env."""
    from cra_lang import load_machine
    from cra_lang.rl.deep.dqn import build_dqn
    from cra_lang.rl.deep.env import Decoder
    from cra_lang.rl.deep.variants import get_algo
    from cra_lang.rl.presets import deep_hyper
    from tests.rl.deep import toy

    machine = load_machine(toy.SPEC)
    model, gen_env = build_dqn(get_algo("cdqn"), machine, toy.ENV_ID,
                               deep_hyper("smoke", learning_starts=10_000), 0, 64, n_envs=2)
    buf = model.replay_buffer
    calls = []

    def recording(obs, action, next_obs, info, _gen=buf.generator):
        out = _gen(obs, action, next_obs, info)
        calls.append(out)
        return out

    buf.generator = recording
    model.learn(64)
    assert len(calls) == model.num_timesteps  # one generator call per env per vec step
    live = len(gen_env.configs.live_ids())
    assert all(c[0].shape[0] == live for c in calls)  # the whole reachable live set each time
    obs, nxt, _, rew, done, timeout = buf.stored()
    np.testing.assert_array_equal(obs, np.concatenate([c[0] for c in calls]))
    np.testing.assert_array_equal(rew, np.concatenate([c[2] for c in calls]))
    states, _ = Decoder.of(gen_env)(nxt)
    terminal = machine.terminal[states]
    np.testing.assert_array_equal(terminal, np.concatenate([c[4] for c in calls]))
    # done where the row's own configuration ends or the 8-step limit cut it; timeouts only there
    assert set(np.flatnonzero(terminal)) <= set(np.flatnonzero(done))
    assert not (timeout.astype(bool) & terminal).any()
    assert rew[terminal & (rew > 0)].size > 0  # some counterfactual row reached `done`


@pytest.mark.parametrize("algo_name", ["SAC", "TD3"])
def test_continuous_agents_with_a_spec(algo_name):
    """SAC and TD3 take the same buffer and the product generator on a continuous toy env."""
    import stable_baselines3

    from cra_lang import load_machine
    from cra_lang.rl.deep.env import configuration_set
    from cra_lang.rl.product import CRAEnv
    from tests.rl.deep import toy

    machine = load_machine(toy.SPEC)

    def make():
        return CRAEnv(gym.make(toy.CONTINUOUS_ENV_ID), machine,
                      configurations=configuration_set(machine), counter_scale=3.0)

    gen_env = make()
    venv = DummyVecEnv([make, make])
    algo = getattr(stable_baselines3, algo_name)
    model = algo("MlpPolicy", venv, learning_starts=40, buffer_size=5000, seed=0,
                 train_freq=4, gradient_steps=1, device="cpu",
                 replay_buffer_class=CounterfactualReplayBuffer,
                 replay_buffer_kwargs={"generator": gen_env.counterfactual_experience})
    model.learn(80)
    live = len(gen_env.configs.live_ids())
    buf = model.replay_buffer
    assert buf.size() == model.num_timesteps * live
    _, _, act, rew, done, _ = buf.stored()
    assert act.shape[1] == 1 and np.abs(act).max() <= 1.0
    assert rew.max() == 1.0 and done.any()  # some counterfactual row reached `done`
