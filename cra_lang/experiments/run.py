"""One run: train one (algorithm, seed) of an experiment and return its learning curve.

A run is a pure function of (config, algo, seed): the same seeds give the same curve (timing
fields aside).  `validate` checks, before any run starts, everything that can fail for a
reason the user can fix, so that a bad flag costs one line, not a crashed pool.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from cra_lang.analysis.emulating_rm import TooLarge
from cra_lang.experiments.config import ExperimentConfig, ExperimentError
from cra_lang.experiments.results import CURVE_SERIES, curve_path, read_curve
from cra_lang.extras import missing_extra
from cra_lang.rl.probe import ProbeReport
from cra_lang.rl.registry import (
    DEEP,
    TABULAR,
    AlgorithmSpec,
    deep_variant,
    get_algorithm,
    names,
)

# ExperimentConfig, curve_path and read_curve are re-exported for experiments/plots.py
__all__ = ["ExperimentConfig", "curve_path", "load_task", "make_env", "read_curve",
           "train_run", "validate"]


# ------------------------------------------------------------------------ building blocks
def make_env(env_id: str, env_kwargs: dict[str, Any]):
    """The unwrapped environment (no checker wrappers on the hot path)."""
    import gymnasium as gym

    import cra_lang.envs
    from cra_lang.envs.labelling import LabellingError

    try:
        return gym.make(env_id, **env_kwargs).unwrapped
    except LabellingError as err:
        raise ExperimentError(str(err)) from None
    except gym.error.Error as err:
        known = ", ".join(sorted(cra_lang.envs.ENV_IDS))
        raise ExperimentError(f"unknown environment {env_id!r} ({err}); known: {known}") from None
    except (TypeError, ValueError) as err:  # a constructor refusing an argument
        raise ExperimentError(f"environment {env_id!r} rejected its arguments: {err}") from None


def load_task(spec_text: str, spec_path: str, params: dict[str, int] | None = None):
    """The compiled machine of the spec with these parameter values (CraError, with locations,
    when it has errors)."""
    from cra_lang.api import compile as compile_spec
    from cra_lang.api import load

    return compile_spec(load(spec_text, file=spec_path, params=params))


# ------------------------------------------------------------------------ validation
def validate(config: ExperimentConfig) -> ProbeReport:
    """Check everything that can be checked before any run starts (ExperimentError); the
    short labelling probe it runs on the way (`rl/probe.py`) is returned for the caller to
    show."""
    if config.steps <= 0 or config.seeds <= 0:
        raise ExperimentError("--steps and --seeds must be positive")
    if config.eval_every <= 0 or config.eval_episodes <= 0:
        raise ExperimentError("evaluation interval and episodes must be positive")
    specs = _algorithms(config.algos)
    deep = [a for a in config.algos if specs[a].family == DEEP]
    tabular = [a for a in config.algos if specs[a].family == TABULAR]
    env = make_env(config.env_id, config.env_kwargs)
    task = load_task(config.spec_text, config.spec_path, config.params)
    if deep and (msg := missing_extra(None, "deep", ", ".join(deep))):
        raise ExperimentError(msg)
    _check_propositions(config, env, task)
    report = _probe(config, env, task)
    if tabular and not hasattr(env.observation_space, "n"):
        raise ExperimentError(f"{config.env_name} has a continuous observation space; the "
                              f"tabular algorithms ({', '.join(tabular)}) need a Discrete one; "
                              f"use a deep algorithm ({', '.join(names(DEEP))})")
    _check_deep_hypers(config, deep)
    _check_levers(config, deep, task)
    _check_action_space(config, deep, env)
    _check_tabular_builds(config, [specs[a] for a in tabular], env, task)
    _check_engine(config, task)
    return report


ENGINES = ("auto", "lockstep", "process")


def uses_lockstep(config: ExperimentConfig, algo: str, constant_rewards: bool) -> bool:
    """Whether `algo`'s seeds run in the lockstep engine under `config.engine`.

    Tabular: the built-in algorithms on constant-reward specs.  Deep: DQN, CRM-DQN, CDQN, their
    +RS variants, HCRA-DQN and HRM-DQN on an environment with a Box observation and Discrete
    actions (`deep_lockstep`).
    """
    from cra_lang.rl.tabular.lockstep import lockstep_variant

    if config.engine == "process":
        return False
    if get_algorithm(algo).family == DEEP:
        return deep_lockstep(algo, config.env_id, config.env_kwargs)
    return lockstep_variant(algo) is not None and constant_rewards


def deep_lockstep(algo: str, env_id: str, env_kwargs: dict[str, Any] | None = None) -> bool:
    """Whether the deep lockstep trainer runs `algo` on `env_id` (imports no torch): the
    discrete-action deep algorithms on what `cra_lang.envs.vector_box` can step (PuckWorld-v0
    batched, any other labelled env with a Box observation and Discrete actions generic), and
    SAC, c-SAC and CRM-SAC on labelled envs with a Box observation and Box actions (TD3 runs
    on the SB3 path only)."""
    from cra_lang.envs.vector_box import supports_box_lanes
    kind = deep_variant(algo).lockstep_actions
    return kind is not None and supports_box_lanes(env_id, env_kwargs, kind)


def _check_engine(config: ExperimentConfig, task: Any) -> None:
    if config.engine not in ENGINES:
        raise ExperimentError(f"unknown engine {config.engine!r} ({', '.join(ENGINES)})")
    _check_device(config, task)
    _check_lockstep_settings(config, task)
    if config.engine != "lockstep":
        return
    refused = [a for a in config.algos if not uses_lockstep(config, a, task.is_constant)]
    if refused:
        why = ("its reward terms read features" if not task.is_constant
               else "they are not tabular algorithms")
        if all(get_algorithm(a).family == DEEP for a in refused):
            why = ("the deep lockstep trainer runs the discrete-action deep algorithms on "
                   "labelled envs with a Box observation and Discrete actions, and SAC, "
                   "c-sac and crm-sac on ones with Box actions")
            sb3_only = [a for a in refused if deep_variant(a).lockstep_actions is None]
            if sb3_only:
                why = f"{', '.join(sb3_only)} run on the SB3 path only"
        raise ExperimentError(f"--engine lockstep cannot run {', '.join(refused)} ({why}); "
                              f"use --engine process or auto")


# Deep settings only the lockstep trainer implements: field -> (its default, whether a deep
# learner ("dqn" or "sac") has it, the refusal).  SB3 (the process engine's learner) has neither.
_LOCKSTEP_ONLY: dict[str, tuple[Any, Callable[[str], bool], str]] = {
    "actor_rows": ("all", lambda learner: learner == "sac",
                   "actor_rows=real is for sac, c-sac and crm-sac in the deep lockstep trainer"),
    "double_q": (0, lambda learner: learner == "dqn",
                 "double_q=1 is for the DQN-family algorithms in the deep lockstep trainer"),
}


def _check_lockstep_settings(config: ExperimentConfig, task: Any) -> None:
    """A lockstep-only setting away from its default needs a learner that has it, in lockstep."""
    for algo in config.algos:
        hyper = config.hypers.get(algo, {})
        for name, (default, has, refusal) in _LOCKSTEP_ONLY.items():
            if hyper.get(name, default) == default:
                continue
            if (get_algorithm(algo).family != DEEP or not has(deep_variant(algo).learner)
                    or not uses_lockstep(config, algo, task.is_constant)):
                raise ExperimentError(f"{algo}: {refusal} (--engine auto or lockstep)")


def _check_device(config: ExperimentConfig, task: Any) -> None:
    """--device cuda needs a GPU when some run will use it (torch is imported only then)."""
    if config.device not in ("auto", "cpu", "cuda"):
        raise ExperimentError(f"unknown device {config.device!r} (auto, cpu, cuda)")
    if config.device != "cuda":
        return
    if any(get_algorithm(a).family == DEEP and uses_lockstep(config, a, task.is_constant)
           for a in config.algos):
        import torch

        if not torch.cuda.is_available():
            raise ExperimentError("--device cuda: no CUDA device is available here (use "
                                  "--device auto or cpu)")


def _algorithms(algos: tuple[str, ...]) -> dict[str, AlgorithmSpec]:
    try:
        return {a: get_algorithm(a) for a in algos}
    except KeyError as err:
        raise ExperimentError(str(err)) from None


def _check_propositions(config: ExperimentConfig, env: Any, task: Any) -> None:
    env_props = set(getattr(env, "propositions", ()))
    missing = [p for p in task.propositions if p not in env_props]
    if missing:
        raise ExperimentError(
            f"spec {config.spec_path} uses proposition(s) {', '.join(missing)} that "
            f"{config.env_name} never reports (it reports: {', '.join(sorted(env_props))})")


PROBE_STEPS = 200
"""Random steps of the probe before any seed starts: a faulty labelling function fails there,
in one line, and the propositions that held are counted (`rl/probe.py`)."""
PROBE_MAX_STEPS = 2_000
"""Steps the probe goes on to while a proposition the task needs has not held (~30 ms on
OfficeWorldMail, the slowest shipped world to probe)."""


def _probe(config: ExperimentConfig, env: Any, task: Any) -> ProbeReport:
    """The short probe: a faulty labelling fails here, not in the middle of a study."""
    from cra_lang.envs.labelling import LabelledGym, LabellingError
    from cra_lang.rl.probe import probe

    try:
        report = probe(env, task, PROBE_STEPS, name=config.env_name, until_held=PROBE_MAX_STEPS)
        return replace(report, users_labelling=isinstance(env, LabelledGym))
    except (LabellingError, ValueError) as err:  # ValueError: a label the alphabet refuses
        raise ExperimentError(f"{err} (while probing random steps before training)") from None


def _check_action_space(config: ExperimentConfig, deep: list[str], env: Any) -> None:
    """DQN's family needs Discrete actions, SAC/TD3 Box ones: say which before any run."""
    from cra_lang.rl.registry import deep_variant

    discrete = hasattr(env.action_space, "n")
    space = "discrete" if discrete else "box"
    wrong = [a for a in deep if space not in deep_variant(a).action_kinds]
    if wrong:
        kind = "discrete" if discrete else "continuous"
        fit = [n for n in names(DEEP) if space in deep_variant(n).action_kinds]
        raise ExperimentError(f"{config.env_name} has {kind} actions ({env.action_space}); "
                              f"{', '.join(wrong)} cannot act in it (use {', '.join(fit)})")


def _check_deep_hypers(config: ExperimentConfig, deep: list[str]) -> None:
    from cra_lang.rl.presets import DeepHyper

    for algo in deep:
        try:
            DeepHyper(**config.hypers[algo])
        except (TypeError, ValueError) as err:
            raise ExperimentError(f"{algo}: bad deep hyperparameters: {err}") from None


def _check_levers(config: ExperimentConfig, deep: list[str], task: Any) -> None:
    """Action repeat and n-step returns need a learner that has them (`segments`); one-hot
    and thermometer counters need bounded ones (`cra_lang.rl.encoding`)."""
    from cra_lang.rl.deep.segments import lever_refusal
    from cra_lang.rl.encoding import UnboundedCounters, counter_code
    from cra_lang.rl.presets import DeepHyper

    for algo in deep:
        hyper = DeepHyper(**config.hypers[algo])
        refusal = lever_refusal(deep_variant(algo), hyper)
        if refusal is not None:
            raise ExperimentError(f"{algo}: {refusal}")
        try:
            counter_code(task, hyper.counter_encoding)
        except UnboundedCounters as err:
            raise ExperimentError(f"{algo}: {err}") from None


def _check_tabular_builds(config: ExperimentConfig, specs: list[AlgorithmSpec], env: Any,
                          task: Any) -> None:
    """Build each agent once: emulating RMs, potentials and memory fail here, not in a run."""
    from cra_lang.rl.presets import TabularHyper

    for spec in specs:
        try:
            hyper = TabularHyper(**config.hypers[spec.name])
            spec.factory(task, env, hyper, np.random.default_rng(0), config.steps)
        except (RuntimeError, ValueError, TypeError, MemoryError, TooLarge) as err:
            # ValueError includes analysis.potentials.NoGoal, RuntimeError MissingAnalysis
            raise ExperimentError(f"{spec.name}: {err}") from None


# ------------------------------------------------------------------------ one run
def train_run(config: ExperimentConfig, algo: str, seed: int,
              progress: Callable[[int], None] | None = None) -> dict[str, Any]:
    """Train one agent and return its learning curve (a JSON-able dict)."""
    spec = get_algorithm(algo)
    if spec.family == DEEP:
        return _train_deep_run(config, algo, seed)
    return _train_tabular_run(config, spec, seed, progress)


@dataclass
class _Curve:
    """The curve of a tabular run: one entry per greedy evaluation, episodes in between."""

    agent: Any
    task: Any
    eval_env: Any
    eval_seeds: list[int]
    seed: int
    series: dict[str, list] = field(default_factory=lambda: {k: [] for k in CURVE_SERIES})
    start: float = field(default_factory=time.perf_counter)
    last_flux: float = 0.0
    last_step: int = 0
    ep_returns: list[float] = field(default_factory=list)
    ep_success: list[bool] = field(default_factory=list)
    n_episodes: int = 0

    def episode(self, ret: float, success: bool) -> None:
        self.ep_returns.append(ret)
        self.ep_success.append(success)
        self.n_episodes += 1

    def record(self, t: int) -> None:
        """Evaluate the greedy policy at step t; the training episodes since the last one."""
        from cra_lang.rl.evaluation import evaluate

        res = evaluate(self.agent, self.task, self.eval_env, self.eval_seeds,
                       rng_seed=self.seed + t)
        s = self.series
        s["steps"].append(t)
        s["success"].append(res.success)
        s["eval_return"].append(res.ret)
        s["eval_length"].append(res.length)
        s["eval_success_length"].append(
            None if np.isnan(res.success_length) else res.success_length)
        s["train_return"].append(float(np.mean(self.ep_returns)) if self.ep_returns else None)
        s["train_success"].append(float(np.mean(self.ep_success)) if self.ep_success else None)
        s["episodes"].append(self.n_episodes)
        s["wall"].append(time.perf_counter() - self.start)
        span = max(t - self.last_step, 1)
        s["flux"].append((self.agent.flux - self.last_flux) / span)
        self.last_flux, self.last_step = self.agent.flux, t
        self.ep_returns.clear()
        self.ep_success.clear()


def _train_tabular_run(config: ExperimentConfig, spec: AlgorithmSpec, seed: int,
                       progress: Callable[[int], None] | None) -> dict[str, Any]:
    from cra_lang.rl.labels import LabelReader
    from cra_lang.rl.presets import TabularHyper

    hyper = TabularHyper(**config.hypers[spec.name])
    env = make_env(config.env_id, config.env_kwargs)
    eval_env = make_env(config.env_id, config.env_kwargs)
    task = load_task(config.spec_text, config.spec_path, config.params)
    labels = LabelReader(task)
    rng = np.random.default_rng(seed)
    agent = spec.factory(task, env, hyper, rng, config.steps)
    eval_seeds = [1_000_000 + seed * config.eval_episodes + i
                  for i in range(config.eval_episodes)]
    curve = _Curve(agent, task, eval_env, eval_seeds, seed)
    curve.record(0)
    _interact(config, env, agent, task, labels, curve, seed, progress)
    return _tabular_result(spec.name, seed, curve, config.steps)


def _interact(config: ExperimentConfig, env: Any, agent: Any, task: Any, labels: Any,
              curve: _Curve, seed: int, progress: Callable[[int], None] | None) -> None:
    """The training loop: act, learn, step the task machine, evaluate every eval_every."""
    obs, _ = env.reset(seed=seed)
    agent.begin(obs)
    u, c = task.initial()
    ep_ret = 0.0
    for t in range(1, config.steps + 1):
        action = agent.act(obs)
        nxt, _, terminated, truncated, info = env.step(action)
        feats = info.get("features")
        done = agent.learn(obs, action, nxt, info["labels"], feats, terminated, truncated)
        u, c, r = task.step(u, c, labels(info["labels"]), feats)
        ep_ret += r
        if done or terminated or truncated:
            curve.episode(ep_ret, bool(task.succeeded(u, ep_ret)))
            obs, _ = env.reset()
            agent.begin(obs)
            u, c = task.initial()
            ep_ret = 0.0
        else:
            obs = nxt
        if t % config.eval_every == 0 or t == config.steps:
            curve.record(t)
            if progress is not None:
                progress(t)


def _tabular_result(algo: str, seed: int, curve: _Curve, steps: int) -> dict[str, Any]:
    from cra_lang.rl.evaluation import area_under_curve, steps_to_solve

    wall = time.perf_counter() - curve.start
    s = curve.series
    return {
        "algo": algo, "seed": seed, "complete": True, **s,
        "steps_to_solve": steps_to_solve(s["steps"], s["success"]),
        "final_success": s["success"][-1],
        "auc": area_under_curve(s["steps"], s["success"]),
        "wall_time": wall, "steps_per_second": steps / wall if wall > 0 else None,
        "agent": curve.agent.stats(),
    }


def train_deep_lockstep_runs(config: ExperimentConfig, algo: str, seeds: tuple[int, ...],
                             progress: Callable[[int], None] | None = None
                             ) -> list[dict[str, Any]]:
    """The deep lockstep trainer's seeds (`cra_lang.rl.deep.lockstep`) as run curves."""
    from cra_lang.rl.deep.lockstep import train_deep_lockstep

    return [_deep_result(algo, c["seed"], c["steps"], c["success"], c["returns"],
                         c["progress"], c["wall_s"], c["env_steps_per_s"], c["facts"])
            for c in train_deep_lockstep(config, algo, seeds, progress)]


def _deep_result(algo: str, seed: int, steps: list, success: list, returns: list,
                 progress: list, wall: float, rate: float,
                 facts: dict[str, Any]) -> dict[str, Any]:
    """A deep run's curve in the tabular runs' layout."""
    from cra_lang.rl.evaluation import area_under_curve, steps_to_solve

    n = len(steps)
    curve = {"steps": list(steps), "success": list(success), "eval_return": list(returns),
             "progress": list(progress)}
    for key in CURVE_SERIES:
        curve.setdefault(key, [None] * n)
    return {
        "algo": algo, "seed": seed, "complete": True, "family": "deep", **curve,
        "steps_to_solve": steps_to_solve(curve["steps"], curve["success"]),
        "final_success": curve["success"][-1],
        "auc": area_under_curve(curve["steps"], curve["success"]),
        "wall_time": wall, "steps_per_second": rate,
        "agent": {"configurations": None, "q_bytes": None, **facts},
    }


def _train_deep_run(config: ExperimentConfig, algo: str, seed: int) -> dict[str, Any]:
    """A deep run (SB3's own loop, `cra_lang.rl.deep`), in the same curve layout as tabular runs."""
    from cra_lang.rl.deep.numerics import ensure
    from cra_lang.rl.deep.train import train_deep
    from cra_lang.rl.presets import DeepHyper

    preset = replace(DeepHyper(**config.hypers[algo]), eval_every=config.eval_every,
                     eval_episodes=config.eval_episodes)
    task = load_task(config.spec_text, config.spec_path, config.params)
    c = train_deep(algo, task, config.env_id, config.steps, seed, out_dir=None,
                       preset=preset, env_kwargs=config.env_kwargs, numerics=config.numerics)
    facts = {"numerics": ensure(config.numerics).describe()}
    return _deep_result(algo, seed, c.steps, c.success, c.returns, c.progress, c.wall_s,
                        c.env_steps_per_s, facts)
