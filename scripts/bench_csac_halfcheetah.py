"""Counterfactual SAC env steps/s on the HalfCheetah laps task: cra-lang's c-sac vs pycrm's.

    PYTHONPATH=. python scripts/bench_csac_halfcheetah.py [--steps N] [--repeats R]
        [--no-learning] [--out FILE.json]

Both sides run SB3's SAC with the same settings (MLP, batch, learning_starts, train_freq,
gradient steps) on HalfCheetahPos-v5 (HalfCheetah-v5 observing x) and add the same number of
counterfactual rows per env step: ours `c-sac` on specs/halfcheetah/laps.cra (its 4 reachable
configurations: out/back x more in {1, 0}); pycrm's `CounterfactualSAC`
(pyrewardmachines 1.1.1, pycrm.agents.sb3.sac.csac) on the same machine written as a pycrm
`CountingRewardMachine` below (2 non-terminal states x counter values {0, 1} = 4).  The rewards
agree up to the velocity: pycrm's reward functions see observations only, so they read the
torso's x velocity from the observation (qvel[0]) where ours reads info["x_velocity"] (the
finite difference); the work per step is the same, which `verify_equal_work` checks first.

What differs is the library around SB3: labelling, machine stepping, counterfactual generation
and buffer insertion (pycrm: one `replay_buffer.add` per row; ours: one batched add).
`--no-learning` sets learning_starts beyond the run, so only that overhead is timed.
`--lockstep-seeds 1 3` (the default) also times our deep lockstep trainer's c-sac
(`rl/deep/lockstep_sac.py`: the same SAC update in stacked tensors, no SB3) with 1 and 3 seeds
in one process, reported as aggregate env steps/s (every seed's steps) and as ratios to pycrm.
Runs are interleaved (ours, pycrm, ours, ...) and the medians reported; quote the load average
with them.
Needs the deep, mujoco and bench extras.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from enum import Enum, auto
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cra_lang.bench.common import environment  # noqa: E402
from cra_lang.bench.timing import interleaved_runs  # noqa: E402

ENV_ID = "HalfCheetahPos-v5"
MARKER = 2.0
COUNTERFACTUALS = 4
NO_LEARNING_STARTS = 10**9


def settings(learning: bool) -> dict[str, Any]:
    """The SAC settings both sides are built with."""
    return {"learning_rate": 3e-4, "batch_size": 64, "learning_starts":
            100 if learning else NO_LEARNING_STARTS, "train_freq": 1, "gradient_steps": 1,
            "tau": 0.005, "gamma": 0.99, "net_arch": [64, 64]}


# ---------------------------------------------------------------- pycrm's side
def pycrm_env() -> Any:
    """The laps machine, labelling and cross product in pycrm 1.1.1's API."""
    from pycrm.automaton import CountingRewardMachine
    from pycrm.crossproduct import CrossProduct
    from pycrm.label import LabellingFunction

    class Symbol(Enum):
        EAST = auto()
        WEST = auto()

    class Labels(LabellingFunction[np.ndarray, np.ndarray]):
        @LabellingFunction.event
        def east(self, obs: np.ndarray, action: Any, next_obs: np.ndarray) -> Any:
            return Symbol.EAST if next_obs[0] > MARKER else None

        @LabellingFunction.event
        def west(self, obs: np.ndarray, action: Any, next_obs: np.ndarray) -> Any:
            return Symbol.WEST if next_obs[0] < -MARKER else None

    def dense(sign: float):
        def reward(obs: np.ndarray, action: Any, next_obs: np.ndarray) -> float:
            ctrl = -0.1 * float(np.sum(np.square(action)))
            return sign * float(np.clip(next_obs[9], -20.0, 20.0)) + ctrl
        return reward

    order = {0: ("EAST / (-)", "/ (-)"), 1: ("WEST / (NZ)", "WEST / (Z)", "/ (-)")}

    class Laps(CountingRewardMachine):
        def __init__(self) -> None:
            super().__init__(env_prop_enum=Symbol)

        @property
        def u_0(self) -> int:
            return 0

        @property
        def c_0(self) -> tuple[int, ...]:
            return (1,)

        def sample_counter_configurations(self) -> list[tuple[int, ...]]:
            return [(0,), (1,)]

        def _get_state_transition_function(self) -> dict:
            return {0: {"EAST / (-)": 1, "/ (-)": 0},
                    1: {"WEST / (NZ)": 0, "WEST / (Z)": -1, "/ (-)": 1}}

        def _get_counter_transition_function(self) -> dict:
            return {0: {e: (0,) for e in order[0]},
                    1: {"WEST / (NZ)": (-1,), "WEST / (Z)": (0,), "/ (-)": (0,)}}

        def _get_reward_transition_function(self) -> dict:
            return {0: {"EAST / (-)": 10, "/ (-)": dense(1.0)},
                    1: {"WEST / (NZ)": 10, "WEST / (Z)": 10, "/ (-)": dense(-1.0)}}

    class Product(CrossProduct):
        def __init__(self) -> None:
            super().__init__(gym.make(ENV_ID), Laps(), Labels(), 1000)
            n = 18 + len(self.crm.U) + len(self.crm.F) + len(self.crm.c_0)
            self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), dtype=np.float32)
            self.action_space = self.ground_env.action_space

        def _get_obs(self, ground_obs: np.ndarray, u: int, c: tuple[int, ...]) -> np.ndarray:
            return super()._get_obs(ground_obs, u, c).astype(np.float32)

    return Product()


def build_pycrm(steps: int, s: dict[str, Any]) -> tuple[Any, int]:
    from pycrm.agents.sb3.sac.csac import CounterfactualSAC
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = DummyVecEnv([pycrm_env])
    kw = {k: v for k, v in s.items() if k != "net_arch"}
    model = CounterfactualSAC("MlpPolicy", env, buffer_size=steps * COUNTERFACTUALS + 1,
                              policy_kwargs={"net_arch": s["net_arch"]}, seed=0, device="cpu",
                              **kw)
    cp = env.envs[0]
    obs, _ = cp.reset(seed=0)
    g = cp.to_ground_obs(obs)
    return model, len(cp.generate_counterfactual_experience(g, np.zeros(6), g)[3])


# ---------------------------------------------------------------- our side
SPEC = ROOT / "specs" / "halfcheetah" / "laps.cra"


def our_preset(steps: int, s: dict[str, Any]) -> Any:
    """The sb3-continuous preset with the benchmark's settings (both of our sides use it)."""
    from cra_lang.rl.presets import deep_hyper

    return deep_hyper("sb3-continuous", **{k: s[k] for k in (
        "learning_rate", "batch_size", "learning_starts", "train_freq", "gradient_steps", "tau",
        "gamma")}, net_arch=tuple(s["net_arch"]), buffer_size=steps * COUNTERFACTUALS + 1)


def labelled_kwargs(machine: Any) -> dict[str, Any]:
    """LabelledGym-v0's arguments, as `cra train --labels` builds them for the laps task."""
    return {"env": ENV_ID, "labels": "cra_lang.envs.halfcheetah_tasks:laps",
            "propositions": list(machine.propositions), "exclusive": True}


def build_ours(steps: int, s: dict[str, Any]) -> tuple[Any, int]:
    from cra_lang import load_machine
    from cra_lang.rl.deep.continuous import build_continuous
    from cra_lang.rl.registry import deep_variant

    machine = load_machine(SPEC)
    model, gen_env = build_continuous(deep_variant("c-sac"), machine, "LabelledGym-v0",
                                      our_preset(steps, s), 0, steps,
                                      env_kwargs=labelled_kwargs(machine))
    return model, len(gen_env.configs.live_ids())


def build_lockstep(steps: int, s: dict[str, Any], k: int) -> Any:
    """Our deep lockstep trainer's c-sac (`rl/deep/lockstep_sac.py`) on k seeds."""
    from types import SimpleNamespace

    import torch

    from cra_lang import load_machine
    from cra_lang.rl.deep.lockstep import build

    config = SimpleNamespace(spec_text=SPEC.read_text(), spec_path=str(SPEC),
                             env_id="LabelledGym-v0",
                             env_kwargs=labelled_kwargs(load_machine(SPEC)),
                             hypers={"c-sac": our_preset(steps, s).to_dict()}, steps=steps,
                             eval_every=steps, eval_episodes=1, device="cpu")
    return build(config, "c-sac", list(range(k)), torch.device("cpu"))


def lockstep_work(agent: Any) -> dict[str, Any]:
    h = agent.hyper
    return {"batch_size": agent.plan.batch, "gradient_steps": agent.plan.gradient_steps,
            "train_freq": h.train_freq, "learning_starts": h.learning_starts, "tau": h.tau,
            "gamma": h.gamma, "net_arch": list(h.net_arch), "device": str(agent.device),
            "counterfactuals_per_step": agent.gen.n}


def lockstep_run(steps: int, s: dict[str, Any], k: int, cpu: list[float]):
    """Aggregate seconds per env step (all k seeds) of one lockstep run without evaluations;
    its CPU seconds per env step go to `cpu`."""
    from cra_lang.rl.deep.lockstep import run as run_lockstep

    def run(_round: int) -> float:
        agent = build_lockstep(steps, s, k)
        t0, c0 = time.perf_counter(), time.process_time()
        run_lockstep(agent, steps, 1, evaluate_runs=False)
        cpu.append((time.process_time() - c0) / (k * steps))
        return (time.perf_counter() - t0) / (k * steps)
    return run


def work(model: Any, counterfactuals: int) -> dict[str, Any]:
    return {"batch_size": model.batch_size, "gradient_steps": model.gradient_steps,
            "train_freq": model.train_freq.frequency, "learning_starts": model.learning_starts,
            "tau": model.tau, "gamma": model.gamma, "net_arch": list(model.policy.net_arch),
            "device": str(model.device), "counterfactuals_per_step": counterfactuals}


def verify_equal_work(steps: int, s: dict[str, Any]) -> dict[str, Any]:
    a, b = work(*build_ours(steps, s)), work(*build_pycrm(steps, s))
    for name, other in (("pycrm", b), ("lockstep", lockstep_work(build_lockstep(steps, s, 1)))):
        differ = {k: (a[k], other[k]) for k in a if a[k] != other[k]}
        if differ:
            raise SystemExit(f"error: the models do not do the same work (ours, {name}): "
                             f"{differ}")
    if a["counterfactuals_per_step"] != COUNTERFACTUALS:
        raise SystemExit(f"error: {a['counterfactuals_per_step']} counterfactuals per step")
    return a


def learn_run(build, steps: int, s: dict[str, Any], cpu: list[float]):
    """Wall seconds per step of one `learn(steps)`; its CPU seconds per step go to `cpu` (on a
    shared host the CPU figure is the steadier one: torch runs one thread)."""
    def run(_round: int) -> float:
        model, _ = build(steps, s)
        t0, c0 = time.perf_counter(), time.process_time()
        model.learn(steps)
        cpu.append((time.process_time() - c0) / steps)
        return (time.perf_counter() - t0) / steps
    return run


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-learning", action="store_true")
    parser.add_argument("--out", type=Path)
    parser.add_argument("--lockstep-seeds", type=int, nargs="*", default=[1, 3],
                        help="also time the deep lockstep trainer's c-sac with these numbers "
                             "of seeds (aggregate env steps/s); none to skip")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    s = settings(not args.no_learning)
    verified = verify_equal_work(args.steps, s)
    cpu0 = time.process_time()
    cpu: dict[str, list[float]] = {"ours": [], "pycrm": []}
    runs = {"ours": learn_run(build_ours, args.steps, s, cpu["ours"]),
            "pycrm": learn_run(build_pycrm, args.steps, s, cpu["pycrm"])}
    for k in args.lockstep_seeds:
        cpu[f"lockstep_{k}"] = []
        runs[f"lockstep_{k}"] = lockstep_run(args.steps, s, k, cpu[f"lockstep_{k}"])
    t = interleaved_runs(runs, args.repeats, None)
    o, p = t["ours"], t["pycrm"]
    result = {"benchmark": "c-sac halfcheetah laps", "steps": args.steps,
              "repeats": args.repeats, "no_learning": args.no_learning, "verified": verified,
              "ours_steps_per_s": [1 / x for x in o.samples],
              "pycrm_steps_per_s": [1 / x for x in p.samples],
              "ours_median": o.rate, "pycrm_median": p.rate, "ratio": p.median / o.median,
              "ours_cpu_steps_per_s": [1 / x for x in cpu["ours"]],
              "pycrm_cpu_steps_per_s": [1 / x for x in cpu["pycrm"]],
              "cpu_ratio": float(np.median(cpu["pycrm"]) / np.median(cpu["ours"])),
              "lockstep": {name: {
                  "seeds": int(name.split("_")[1]),
                  "aggregate_steps_per_s": [1 / x for x in t[name].samples],
                  "median": t[name].rate, "ratio_to_pycrm": p.median / t[name].median,
                  "cpu_steps_per_s": [1 / x for x in cpu[name]],
                  "cpu_ratio_to_pycrm": float(np.median(cpu["pycrm"]) / np.median(cpu[name]))}
                  for name in runs if name.startswith("lockstep_")},
              "cpu_s": time.process_time() - cpu0, "load_after": os.getloadavg(),
              "environment": environment()}
    text = json.dumps(result, indent=1)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
