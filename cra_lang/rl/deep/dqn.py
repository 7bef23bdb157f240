"""The deep algorithms as parameters of one SB3 DQN + the counterfactual buffer.

DQN, CRM-DQN (Algorithm 3), CDQN (Algorithm 4) and their RS-CRA variants (Section 6.4.2) are
the same `stable_baselines3.DQN`; they differ only in which counterfactual set the buffer
stores, how batch and buffer are scaled and how many gradient steps follow each env step (β).
HCRA-DQN and HRM-DQN (Algorithm 6) add an option layer, in `cra_lang.rl.deep.hierarchical`.
"""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from cra_lang.machine.counterfactual import counterfactual_outcomes
from cra_lang.machine.machine import Machine
from cra_lang.rl.deep.buffer import CounterfactualReplayBuffer, Experience, Generator
from cra_lang.rl.presets import DeepHyper, deep_hyper
from cra_lang.rl.product import CRAEnv, as_machine


@dataclass(frozen=True)
class DeepAlgo:
    """One registry entry: what differs between the thesis's deep algorithms.

    `counterfactuals`: "none" (real transition only), "states" (every machine state at the real
    counter values: CRM on the machine's states) or "configs" (every configuration of the
    reachable set: CDQN).  `scale` multiplies batch and buffer by the number of non-terminal
    machine states |U| (Algorithms 3, 4 line 1 and 15/20).  `beta` True uses the preset's β.
    """

    name: str
    counterfactuals: str
    scale: bool
    beta: bool
    shaping: bool = False
    hierarchical: bool = False
    description: str = ""


ALGORITHMS: dict[str, DeepAlgo] = {a.name: a for a in (
    DeepAlgo("dqn", "none", False, False, description="DQN on the product MDP (baseline)"),
    DeepAlgo("crm-dqn", "states", True, False,
             description="Algorithm 3: counterfactuals over machine states, batch/buffer × |U|"),
    DeepAlgo("cdqn", "configs", True, True,
             description="Algorithm 4: counterfactuals over configurations, β gradient steps"),
    DeepAlgo("crm-dqn+rs", "states", True, False, shaping=True,
             description="CRM-DQN trained on the RS-CRA shaped reward"),
    DeepAlgo("cdqn+rs", "configs", True, True, shaping=True,
             description="CDQN trained on the RS-CRA shaped reward (Section 6.4.2)"),
    DeepAlgo("hcra-dqn", "configs", True, True, hierarchical=True,
             description="Algorithm 6: options between configurations, one network each level"),
    DeepAlgo("hrm-dqn", "states", True, False, hierarchical=True,
             description="HRM: options between machine states, CRM-style counterfactuals"),
)}


def get_algo(name: str) -> DeepAlgo:
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise ValueError(f"unknown deep algorithm {name!r} (known: {', '.join(ALGORITHMS)})"
                         ) from None


# ---------------------------------------------------------------------- product and encoding
def counter_scale(machine: Machine, configs) -> float:
    """Divide counters by their largest reachable magnitude so the network sees [-1, 1]."""
    c = np.abs(configs.counters)
    return float(max(1, c.max())) if c.size else 1.0


def configuration_set(machine: Machine):
    """The reachable configurations within the horizon, else (too many) the growing seen set.

    The search runs on a copy with zero rewards: `reachable` steps with `step_batch`, which
    scores reward terms and would need features it has no use for.
    """
    from dataclasses import replace

    from cra_lang.lang.rewards import ZERO
    from cra_lang.machine.counterfactual import ReachableConfigurations, SeenConfigurations

    if machine.horizon is None:
        return SeenConfigurations(machine)
    try:
        return ReachableConfigurations(replace(machine, rewards=(ZERO,) * len(machine.rewards)))
    except ValueError:
        return SeenConfigurations(machine)


def make_product(env_id: str, machine: Machine, seed: int | None = None,
                 env_kwargs: dict[str, Any] | None = None, scale: float | None = None
                 ) -> CRAEnv:
    import cra_lang.envs  # noqa: F401 - registers the environments

    ground = gym.make(env_id, **(env_kwargs or {}))
    env = CRAEnv(ground, machine, configurations=configuration_set(machine),
                 counter_scale=scale)
    if seed is not None:
        env.reset(seed=seed)
        env.action_space.seed(seed)
    return env


@dataclass(frozen=True)
class Decoder:
    """Machine configurations back from product observations (Appendix C layout, batched)."""

    n_states: int
    n_counters: int
    scale: float

    @classmethod
    def of(cls, env: CRAEnv) -> Decoder:
        return cls(env.machine.num_states, env.machine.num_counters, env.counter_scale or 1.0)

    def __call__(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        obs = np.asarray(obs).reshape(-1, np.asarray(obs).shape[-1])
        k, u = self.n_counters, self.n_states
        end = obs.shape[1] - k
        states = np.argmax(obs[:, end - u:end], axis=1)
        counters = np.rint(obs[:, end:].astype(np.float64) * self.scale).astype(np.int64)
        return states, counters


class _StatesAt:
    """The configuration set {<u, c_t> : u non-terminal} for the real counters c_t (CRM)."""

    def __init__(self, machine: Machine, counters: np.ndarray):
        live = np.flatnonzero(~machine.terminal)
        self.machine = machine
        self.states = live
        self.counters = np.repeat(np.asarray(counters, dtype=np.int64).reshape(1, -1),
                                  live.size, axis=0)

    def __len__(self) -> int:
        return int(self.states.size)

    def live_ids(self) -> np.ndarray:
        return np.arange(self.states.size)

    def ids_of(self, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        return np.full(np.asarray(states).shape, -1, dtype=np.int64)


class StateGenerator:
    """CRM's counterfactuals: every machine state at the real counter values (Algorithm 3).

    The outcomes come from `counterfactual_outcomes` (one batched step) over `_StatesAt`; the
    real counters are read back from the product observation.
    """

    def __init__(self, env: CRAEnv):
        self.env = env
        self.decode = Decoder.of(env)

    def __call__(self, obs, action, next_obs, info) -> Experience:
        env = self.env
        _, c = self.decode(obs)
        label, feats = env.step_label(info), env.step_features(info)
        out = counterfactual_outcomes(env.machine, _StatesAt(env.machine, c[0]), label, feats)
        o = env.encode(env.ground_part(obs), out.states, out.counters)
        o_next = env.encode(env.ground_part(next_obs), out.next_states, out.next_counters)
        actions = np.repeat(np.asarray(action)[None], len(out), axis=0)
        terminal = out.terminal | bool(info.get("ground_terminated", False))
        return o, actions, out.rewards, o_next, terminal


class Shaped:
    """RS-CRA: a generator whose rewards become r + γΦ(u', c') − Φ(u, c) (Section 6.4.2).

    Φ is 0 on terminal configurations, so shaping leaves episodic optimal policies unchanged.
    """

    def __init__(self, generator: Generator, phi: Callable[[np.ndarray, np.ndarray], np.ndarray],
                 gamma: float, decoder: Decoder, terminal: np.ndarray):
        self.generator, self.phi, self.gamma = generator, phi, gamma
        self.decode, self.terminal = decoder, terminal

    def __call__(self, obs, action, next_obs, info) -> Experience:
        o, a, r, o_next, term = self.generator(obs, action, next_obs, info)
        s, c = self.decode(o)
        s2, c2 = self.decode(o_next)
        phi2 = np.where(self.terminal[s2], 0.0, self.phi(s2, c2))
        return o, a, r + self.gamma * phi2 - self.phi(s, c), o_next, term


def potential(machine: Machine, omega: float) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The RS-CRA potential Φ(states, counters) of Section 6.3.1 (`cra_lang.analysis`)."""
    from cra_lang.analysis.potentials import rs_cra_potential

    if machine.horizon is None:
        raise ValueError(f"+RS needs a horizon; spec {machine.name!r} declares none")
    return rs_cra_potential(machine, machine.horizon, omega=omega).phi


def make_generator(algo: DeepAlgo, env: CRAEnv, preset: DeepHyper) -> Generator | None:
    if algo.counterfactuals == "none":
        gen = None
    elif algo.counterfactuals == "states":
        gen = StateGenerator(env)
    else:
        gen = env.counterfactual_experience
    if algo.shaping:
        phi = potential(env.machine, preset.omega)
        gen = Shaped(gen, phi, preset.gamma, Decoder.of(env), env.machine.terminal)
    return gen


def rows_per_step(algo: DeepAlgo, env: CRAEnv) -> int:
    if algo.counterfactuals == "none":
        return 1
    if algo.counterfactuals == "states":
        return int((~env.machine.terminal).sum())
    return max(1, len(env.configs.live_ids()))


def num_live_states(machine: Machine) -> int:
    return max(1, int((~machine.terminal).sum()))


def dqn_kwargs(algo: DeepAlgo, preset: DeepHyper, machine: Machine, total_steps: int,
               rows: int) -> dict[str, Any]:
    """SB3 DQN arguments for `algo`: |U| scaling, β, and a buffer no larger than can fill."""
    kw = preset.sb3_kwargs()
    if algo.scale:
        u = num_live_states(machine)
        kw["batch_size"] *= u
        kw["buffer_size"] *= u
    if algo.beta:
        kw["gradient_steps"] *= preset.beta
    # memory only: a ring that never wraps within the run behaves identically
    kw["buffer_size"] = int(min(kw["buffer_size"], total_steps * rows + 1))
    return kw


# ---------------------------------------------------------------------- evaluation
@dataclass(frozen=True)
class Curve:
    """Greedy-evaluation learning curve of one run."""

    steps: tuple[int, ...]
    returns: tuple[float, ...]
    success: tuple[float, ...]
    progress: tuple[float, ...]
    wall_s: float  # training wall time, evaluations included
    env_steps_per_s: float  # evaluations excluded

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def machine_of(env: gym.Env) -> Machine:
    """The machine of a CRAEnv, or of the CRAEnv inside a wrapper."""
    while not isinstance(env, CRAEnv):
        env = env.env
    return env.machine


def greedy_episodes(policy: Callable[[np.ndarray], int], env: gym.Env, episodes: int,
                    seed: int) -> tuple[float, float, float]:
    """Mean machine return, acceptance rate and progress over greedy episodes.

    Progress counts the steps on which the configuration changed to a non-rejecting one (for
    PuckWorld: tracking steps plus phase changes, 33 at most), so a sparse task that no agent
    completes yet still shows how far its greedy policy gets.
    """
    total, wins, progress = 0.0, 0, 0
    m = machine_of(env)
    for ep in range(episodes):
        obs, info = env.reset(seed=seed + ep)
        conf = (info["machine_state"], tuple(info["counters"]))
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(policy(obs))
            total += r
            done = term or trunc
            nxt = (info["machine_state"], tuple(info["counters"]))
            progress += nxt != conf and not m.rejecting[nxt[0]]
            conf = nxt
        wins += bool(m.accepting[conf[0]])
    return total / episodes, wins / episodes, progress / episodes


def _eval_callback(evaluate: Callable[[], tuple[float, float, float]], every: int,
                   record: list):
    from stable_baselines3.common.callbacks import BaseCallback

    class Evaluate(BaseCallback):
        """Greedy episodes every `every` env steps; results also go to the SB3 logger."""

        def _on_step(self) -> bool:
            if self.num_timesteps // every > len(record) - 1:
                ret, win, prog = evaluate()
                record.append((self.num_timesteps, ret, win, prog))
                self.logger.record("eval/return", ret)
                self.logger.record("eval/success", win)
                self.logger.record("eval/progress", prog)
            return True

    return Evaluate()


def configure_logger(out_dir: Path | None):
    """SB3 CSV logger, plus TensorBoard when the `tensorboard` package is installed."""
    from stable_baselines3.common.logger import configure

    if out_dir is None:
        return configure(None, [])
    formats = ["csv"]
    try:
        import tensorboard  # noqa: F401

        formats.append("tensorboard")
    except ImportError:
        pass
    return configure(str(out_dir), formats)


def vec_env(factories: list[Callable[[], gym.Env]]):
    """SB3's DummyVecEnv without the per-step deepcopy of every info dict.

    The product env returns a fresh info dict each step (labels, features, configuration), so
    the defensive deepcopy SB3 makes is pure cost: a third of the non-learning time of a CDQN
    step on PuckWorld (scripts/bench_cdqn.py --profile).
    """
    from stable_baselines3.common.vec_env import DummyVecEnv

    class SharedInfoVecEnv(DummyVecEnv):
        def step_wait(self):
            for i in range(self.num_envs):
                obs, self.buf_rews[i], term, trunc, self.buf_infos[i] = self.envs[i].step(
                    self.actions[i])
                self.buf_dones[i] = term or trunc
                self.buf_infos[i]["TimeLimit.truncated"] = trunc and not term
                if self.buf_dones[i]:
                    self.buf_infos[i]["terminal_observation"] = obs
                    obs, self.reset_infos[i] = self.envs[i].reset()
                self._save_obs(i, obs)
            return (self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones),
                    list(self.buf_infos))

    return SharedInfoVecEnv(factories)


def build_dqn(algo: DeepAlgo, machine: Machine, env_id: str, preset: DeepHyper, seed: int,
              total_steps: int, n_envs: int = 1, env_kwargs: dict[str, Any] | None = None):
    """(SB3 DQN, generator env) for a non-hierarchical algorithm."""
    from stable_baselines3 import DQN

    probe = make_product(env_id, machine, env_kwargs=env_kwargs)
    scale = counter_scale(machine, probe.configs)
    gen_env = make_product(env_id, machine, env_kwargs=env_kwargs, scale=scale)
    venv = vec_env([lambda i=i: make_product(env_id, machine, seed + 1000 * i, env_kwargs,
                                                 scale) for i in range(n_envs)])
    venv.seed(seed)
    kw = dqn_kwargs(algo, preset, machine, total_steps, rows_per_step(algo, gen_env))
    model = DQN("MlpPolicy", venv, seed=seed, device="cpu",
                replay_buffer_class=CounterfactualReplayBuffer,
                replay_buffer_kwargs={"generator": make_generator(algo, gen_env, preset)}, **kw)
    return model, gen_env


def train_deep(algo: str, spec: str | Path | Machine, env_id: str, steps: int, seed: int,
               out_dir: str | Path | None = None, preset: str | DeepHyper = "a3-sparse",
               n_envs: int = 1, env_kwargs: dict[str, Any] | None = None,
               threads: int = 1) -> Curve:
    """Train one deep algorithm for `steps` env steps; greedy evaluation every `eval_every`.

    Writes (when `out_dir` is given) curve.csv, curve.json and SB3's progress.csv there.
    """
    import torch

    torch.set_num_threads(threads)
    a = get_algo(algo)
    p = deep_hyper(preset) if isinstance(preset, str) else preset
    machine = as_machine(spec)
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    if a.hierarchical:
        from cra_lang.rl.deep.hierarchical import build_hierarchical

        model, evaluate, extra = build_hierarchical(a, machine, env_id, p, seed, steps,
                                                    env_kwargs)
    else:
        model, gen_env = build_dqn(a, machine, env_id, p, seed, steps, n_envs, env_kwargs)
        extra = []
        eval_env = make_product(env_id, machine, env_kwargs=env_kwargs,
                                scale=gen_env.counter_scale)

        def policy(obs: np.ndarray) -> int:
            return int(model.predict(obs, deterministic=True)[0])

        def evaluate() -> tuple[float, float, float]:
            return greedy_episodes(policy, eval_env, p.eval_episodes, 10_000 + seed * 100)

    model.set_logger(configure_logger(out))
    eval_s = [0.0]

    def timed() -> tuple[float, float, float]:
        t = time.perf_counter()
        result = evaluate()
        eval_s[0] += time.perf_counter() - t
        return result

    record: list[tuple[int, float, float, float]] = [(0, *evaluate())]
    t0 = time.perf_counter()
    from stable_baselines3.common.callbacks import CallbackList

    model.learn(steps, callback=CallbackList(
        [*extra, _eval_callback(timed, p.eval_every, record)]))
    wall = time.perf_counter() - t0
    if record[-1][0] < model.num_timesteps:
        record.append((model.num_timesteps, *evaluate()))
    curve = Curve(*(tuple(r[i] for r in record) for i in range(4)), wall,
                  model.num_timesteps / max(wall - eval_s[0], 1e-9))
    if out is not None:
        with open(out / "curve.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["step", "return", "success", "progress"])
            w.writerows(record)
        meta = {"algo": a.name, "env": env_id, "machine": machine.name, "seed": seed,
                "steps": steps, "preset": asdict(p), **curve.to_json()}
        (out / "curve.json").write_text(json.dumps(meta, indent=1))
    return curve


__all__ = ["ALGORITHMS", "Curve", "DeepAlgo", "get_algo", "train_deep"]
