"""Benchmark (not a test): env steps/s of CDQN on PuckWorld, cra-lang vs pyrewardmachines.

Both sides run SB3's DQN with the same MLP (64, 64), batch size, β = 4 gradient steps per
train_freq = 4 env steps, learning_starts and the same number of counterfactual transitions per
env step (33: cra-lang's reachable live configurations of t1t2t3_sparse.cra; pycrm: 3 machine
states × 11 counter configurations).  Differences measured are therefore what each library
does around SB3: labelling, machine stepping, counterfactual generation and buffer insertion.

pycrm side: `pycrm.agents.sb3.dqn.cdqn.CounterfactualDQN` (pyrewardmachines 1.1.1) on a
re-creation of the PuckWorld example of the pycrm repository, which the wheel does not ship:
TristanBester/pycrm, examples/discrete/core/{ground.py, label.py, machine.py, crossproduct.py}
(ground dynamics, labelling thresholds, transition expressions and reward functions copied;
the debug `print` in reset dropped, observations float32 instead of the example's int32
(which would truncate positions in SB3's buffers), the CRM ported to the 1.1.1 `pycrm` import
path, and `sample_counter_configurations` widened from [(0, 0, 0)] to 11 configurations so both
sides generate the same number of counterfactuals).

    .venv/bin/python scripts/bench_cdqn.py --steps 5000 --repeats 3 [--profile] [--no-learning]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import sys
import time
from enum import Enum, auto
from pathlib import Path

import gymnasium as gym
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
COUNTERFACTUALS = 33
COMMON = {"learning_rate": 1e-4, "learning_starts": 1000, "batch_size": 96, "train_freq": 4,
          "gradient_steps": 4, "target_update_interval": 10_000, "tau": 1.0,
          "exploration_fraction": 0.1, "exploration_final_eps": 0.01,
          "policy_kwargs": {"net_arch": [64, 64]}, "device": "cpu"}


# ------------------------------------------------------------------ pycrm example, re-created
class PycrmPuckWorld(gym.Env):
    """examples/discrete/core/ground.py of TristanBester/pycrm (rendering and print removed)."""

    RIGHT, LEFT, UP, DOWN = 0, 1, 2, 3

    def __init__(self):
        super().__init__()
        self.observation_space = gym.spaces.Box(low=-np.inf, high=np.inf, shape=(12,))
        self.action_space = gym.spaces.Discrete(4)
        self.target_one_pos = np.array([0.0, 0.0])
        self.target_two_pos = np.array([0.0, 0.0])
        self.target_three_pos = np.array([0.0, 0.0])

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.agent_pos = np.array([0.0, 0.0])
        self.agent_vel = np.array([0.0, 0.0])
        self.adversary_pos = np.array([0.8, 0.8])
        self._set_target_one_pos()
        self._set_target_two_pos()
        self._set_target_three_pos()
        return self._get_obs(), {}

    def step(self, action):
        self._update_agent_position_velocity(action)
        self._update_adversary_position()
        if np.linalg.norm(self.agent_pos - self.target_one_pos) < 0.15:
            self._set_target_one_pos()
        if np.linalg.norm(self.agent_pos - self.target_two_pos) < 0.15:
            self._set_target_two_pos()
        if np.linalg.norm(self.agent_pos - self.target_three_pos) < 0.15:
            self._set_target_three_pos()
        return self._get_obs(), 0.0, False, False, {}

    def _update_agent_position_velocity(self, action):
        if action == self.RIGHT:
            self.agent_vel[0] += 0.05
        elif action == self.LEFT:
            self.agent_vel[0] -= 0.05
        elif action == self.UP:
            self.agent_vel[1] += 0.05
        elif action == self.DOWN:
            self.agent_vel[1] -= 0.05
        self.agent_vel += np.random.normal(0, 0.01, size=2)
        self.agent_vel = np.clip(self.agent_vel, -0.15, 0.15)
        self.agent_pos += self.agent_vel
        for k in range(2):
            if self.agent_pos[k] < -1.0:
                self.agent_pos[k] = 1.0
            elif self.agent_pos[k] > 1.0:
                self.agent_pos[k] = -1.0

    def _update_adversary_position(self):
        d = self.agent_pos - self.adversary_pos
        self.adversary_pos += np.sign(d) * 0.005

    def _get_obs(self):
        return np.concatenate((self.agent_pos, self.agent_vel, self.target_one_pos,
                               self.target_two_pos, self.target_three_pos,
                               self.adversary_pos), dtype=np.float32)

    def _resample(self, others):
        while True:
            p = np.random.uniform(-1.0, 1.0, size=2)
            if all(np.linalg.norm(p - o) > 0.45 for o in others):
                return p

    def _set_target_one_pos(self):
        self.target_one_pos = self._resample([self.target_two_pos, self.target_three_pos])

    def _set_target_two_pos(self):
        self.target_two_pos = self._resample([self.target_one_pos, self.target_three_pos])

    def _set_target_three_pos(self):
        self.target_three_pos = self._resample([self.target_one_pos, self.target_two_pos])


class Symbol(Enum):
    T_1 = auto()
    T_2 = auto()
    T_3 = auto()
    A = auto()


def make_pycrm_env(max_steps: int = 1000):
    """The example's labelling function, CRM and cross product on pycrm 1.1.1."""
    from pycrm.automaton import CountingRewardMachine
    from pycrm.crossproduct import CrossProduct
    from pycrm.label import LabellingFunction

    class PuckWorldLabellingFunction(LabellingFunction[np.ndarray, np.ndarray]):
        TARGET_THRESHOLD = 0.125
        ADVERSARY_THRESHOLD = 0.1

        def _near(self, next_obs, lo, thr):
            return np.linalg.norm(next_obs[:2] - next_obs[lo:lo + 2]) < thr

        @LabellingFunction.event
        def test_target_one(self, obs, action, next_obs):
            return Symbol.T_1 if self._near(next_obs, 4, self.TARGET_THRESHOLD) else None

        @LabellingFunction.event
        def test_target_two(self, obs, action, next_obs):
            return Symbol.T_2 if self._near(next_obs, 6, self.TARGET_THRESHOLD) else None

        @LabellingFunction.event
        def test_target_three(self, obs, action, next_obs):
            return Symbol.T_3 if self._near(next_obs, 8, self.TARGET_THRESHOLD) else None

        @LabellingFunction.event
        def test_adversary(self, obs, action, next_obs):
            return Symbol.A if self._near(next_obs, 10, self.ADVERSARY_THRESHOLD) else None

    def nav(lo, offset):
        def reward(obs, action, next_obs):
            return -float(np.linalg.norm(next_obs[:2] - next_obs[lo:lo + 2])) - offset
        return reward

    order = {0: ("T_1 / (Z,-,-)", "T_1 / (NZ,-,-)", "T_2 / (-,-,-)", "T_3 / (-,-,-)",
                 "A / (-,-,-)", "/ (-,-,-)"),
             1: ("T_1 / (-,-,-)", "T_2 / (-,Z,-)", "T_2 / (-,NZ,-)", "T_3 / (-,-,-)",
                 "A / (-,-,-)", "/ (-,-,-)"),
             2: ("T_1 / (-,-,-)", "T_2 / (-,-,-)", "T_3 / (-,-,Z)", "T_3 / (-,-,NZ)",
                 "A / (-,-,-)", "/ (-,-,-)")}

    class PuckWorldCountingRewardMachine(CountingRewardMachine):
        def __init__(self):
            super().__init__(env_prop_enum=Symbol)

        @property
        def u_0(self):
            return 0

        @property
        def c_0(self):
            return (0, 0, 0)

        def sample_counter_configurations(self):
            # widened from [(0, 0, 0)]: 3 states x 11 = 33 counterfactuals, as on our side
            return [(k, k, k) for k in range(11)]

        def _get_state_transition_function(self):
            nxt = {0: {"T_1 / (Z,-,-)": 1}, 1: {"T_2 / (-,Z,-)": 2}, 2: {"T_3 / (-,-,Z)": -1}}
            return {u: {e: nxt[u].get(e, u) for e in order[u]} for u in order}

        def _get_counter_transition_function(self):
            dec = {0: {"T_1 / (NZ,-,-)": (-1, 0, 0)}, 1: {"T_2 / (-,NZ,-)": (0, -1, 0)},
                   2: {"T_3 / (-,-,NZ)": (0, 0, -1)}}
            return {u: {e: dec[u].get(e, (0, 0, 0)) for e in order[u]} for u in order}

        def _get_reward_transition_function(self):
            hit = {0: ("T_1 / (Z,-,-)", "T_1 / (NZ,-,-)"), 1: ("T_2 / (-,Z,-)", "T_2 / (-,NZ,-)"),
                   2: ("T_3 / (-,-,Z)", "T_3 / (-,-,NZ)")}
            navs = {0: nav(4, 10), 1: nav(6, 5), 2: nav(8, 0)}
            return {u: {e: (100 if e in hit[u] else navs[u]) for e in order[u]} for u in order}

    class PuckWorldCrossProduct(CrossProduct):
        def __init__(self, ground_env, crm, lf, max_steps):
            super().__init__(ground_env, crm, lf, max_steps)
            # the example declares int32, which would truncate positions in SB3's buffers
            self.observation_space = gym.spaces.Box(low=-np.inf, high=np.inf, shape=(16,),
                                                    dtype=np.float32)
            self.action_space = self.ground_env.action_space

        def _get_obs(self, ground_obs, u, c):
            return np.concatenate((ground_obs, np.array([u, *c]))).astype(np.float32)

        def to_ground_obs(self, obs):
            return obs[:12]

    return PuckWorldCrossProduct(PycrmPuckWorld(), PuckWorldCountingRewardMachine(),
                                 PuckWorldLabellingFunction(), max_steps)


# ------------------------------------------------------------------ the two agents
def build_ours(steps: int):
    from cra_lang import load_machine
    from cra_lang.rl.deep.dqn import build_dqn
    from cra_lang.rl.deep.variants import get_algo
    from cra_lang.rl.presets import deep_hyper

    machine = load_machine(ROOT / "specs/puckworld/t1t2t3_sparse.cra")
    kw = dict(COMMON)
    preset = deep_hyper("a3-sparse", beta=4, **{k: kw[k] for k in (
        "learning_rate", "learning_starts", "train_freq", "target_update_interval", "tau",
        "exploration_fraction", "exploration_final_eps")}, batch_size=32, gradient_steps=1)
    model, gen_env = build_dqn(get_algo("cdqn"), machine, "PuckWorld-v0", preset, 0, steps)
    assert model.batch_size == COMMON["batch_size"] and model.gradient_steps == 4
    assert len(gen_env.configs.live_ids()) == COUNTERFACTUALS
    return model


def build_pycrm(steps: int):
    from pycrm.agents.sb3.dqn.cdqn import CounterfactualDQN
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = DummyVecEnv([make_pycrm_env])
    return CounterfactualDQN("MlpPolicy", env, buffer_size=steps * COUNTERFACTUALS + 1,
                             seed=0, **COMMON)


def time_learn(model, steps: int) -> float:
    t0 = time.perf_counter()
    model.learn(steps)
    return steps / (time.perf_counter() - t0)


def profile(build, steps: int, top: int = 14) -> str:
    model = build(steps)
    prof = cProfile.Profile()
    prof.enable()
    model.learn(steps)
    prof.disable()
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(top)
    return s.getvalue()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="CDQN env steps/s: cra-lang vs pycrm 1.1.1")
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--no-learning", action="store_true",
                    help="learning_starts past the run: times everything but the gradient steps")
    args = ap.parse_args(argv)
    if args.no_learning:
        COMMON["learning_starts"] = 10**9
    import torch

    torch.set_num_threads(1)
    ours, theirs = [], []
    for _ in range(args.repeats):  # interleaved, so load changes hit both sides alike
        ours.append(time_learn(build_ours(args.steps), args.steps))
        theirs.append(time_learn(build_pycrm(args.steps), args.steps))
    o, t = float(np.median(ours)), float(np.median(theirs))
    print(f"cra-lang CDQN: {o:.0f} env steps/s  (runs: {', '.join(f'{x:.0f}' for x in ours)})")
    print(f"pycrm    CDQN: {t:.0f} env steps/s  (runs: {', '.join(f'{x:.0f}' for x in theirs)})")
    print(f"ratio: {o / t:.2f}x")
    result = {"steps": args.steps, "repeats": args.repeats, "ours": ours, "pycrm": theirs,
              "no_learning": args.no_learning,
              "ratio": o / t, "counterfactuals_per_step": COUNTERFACTUALS, **{
                  k: v for k, v in COMMON.items() if k != "policy_kwargs"}}
    if args.profile:
        result["profile_ours"] = profile(build_ours, args.steps)
        result["profile_pycrm"] = profile(build_pycrm, args.steps)
        print(result["profile_ours"])
        print(result["profile_pycrm"])
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
