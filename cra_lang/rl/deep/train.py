"""`train_deep`: one deep run, from a variant name to a greedy-evaluation learning curve.

Builds the model of the variant (`dqn.build_dqn`, `hierarchical.build_hierarchical`, for
SAC/TD3 `continuous.build_continuous`, for PPO `ppo.build_ppo`), runs
SB3's own `learn` with the evaluation callback, and writes curve.csv, curve.json and SB3's
progress.csv when given a folder.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from cra_lang.machine.machine import Machine
from cra_lang.rl.deep.continuous import build_continuous
from cra_lang.rl.deep.dqn import build_dqn
from cra_lang.rl.deep.env import make_product
from cra_lang.rl.deep.evaluation import Evaluate, eval_callback, greedy_evaluator
from cra_lang.rl.deep.hierarchical import build_hierarchical
from cra_lang.rl.deep.ppo import build_ppo
from cra_lang.rl.deep.segments import Decisions, lever_refusal
from cra_lang.rl.presets import DeepHyper, deep_hyper
from cra_lang.rl.product import as_machine
from cra_lang.rl.registry import DeepAlgo, deep_variant

Record = list[tuple[int, float, float, float]]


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


def build(algo: DeepAlgo, machine: Machine, env_id: str, preset: DeepHyper, seed: int,
          steps: int, n_envs: int, env_kwargs: dict[str, Any] | None
          ) -> tuple[Any, Evaluate, list]:
    """(SB3 model, greedy evaluator, extra callbacks) of one variant."""
    refusal = lever_refusal(algo, preset)
    if refusal is not None:
        raise ValueError(refusal)
    if algo.hierarchical:
        return build_hierarchical(algo, machine, env_id, preset, seed, steps, env_kwargs)
    builder = (build_ppo if algo.learner == "ppo" else build_continuous if algo.continuous
               else build_dqn)
    model, gen_env = builder(algo, machine, env_id, preset, seed, steps, n_envs, env_kwargs)
    eval_env = make_product(env_id, machine, env_kwargs=env_kwargs,
                            scale=gen_env.counter_scale, obs_normalize=preset.obs_normalize,
                            counter_encoding=preset.counter_encoding)
    return model, greedy_evaluator(model, eval_env, preset.eval_episodes, seed,
                                   preset.action_repeat), []


def learn(model, evaluate: Evaluate, callbacks: list, steps: int, every: int, clock: int = 1
          ) -> tuple[Record, float, float]:
    """SB3's `learn` with greedy evaluations: (record, wall seconds, evaluation seconds).

    `steps` and `every` count SB3's steps (decisions with action repeat); the record counts
    env steps, `clock` of them per SB3 step.
    """
    from stable_baselines3.common.callbacks import CallbackList

    eval_s = [0.0]

    def timed() -> tuple[float, float, float]:
        t = time.perf_counter()
        result = evaluate()
        eval_s[0] += time.perf_counter() - t
        return result

    record: Record = [(0, *evaluate())]
    t0 = time.perf_counter()
    model.learn(steps, callback=CallbackList([*callbacks,
                                              eval_callback(timed, every, record, clock)]))
    wall = time.perf_counter() - t0
    if record[-1][0] < model.num_timesteps * clock:
        record.append((model.num_timesteps * clock, *evaluate()))
    return record, wall, eval_s[0]


def write_curve(out: Path, record: Record, curve: Curve, meta: dict[str, Any]) -> None:
    with open(out / "curve.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["step", "return", "success", "progress"])
        w.writerows(record)
    (out / "curve.json").write_text(json.dumps({**meta, **curve.to_json()}, indent=1))


def train_deep(algo: str, spec: str | Path | Machine, env_id: str, steps: int, seed: int,
               out_dir: str | Path | None = None, preset: str | DeepHyper = "a3-sparse",
               n_envs: int = 1, env_kwargs: dict[str, Any] | None = None,
               threads: int = 1, numerics: str | None = None) -> Curve:
    """Train one deep algorithm for `steps` env steps; greedy evaluation every `eval_every`.

    Writes (when `out_dir` is given) curve.csv, curve.json and SB3's progress.csv there.
    `numerics` is a `cra_lang.rl.deep.numerics` mode (None: `CRA_NUMERICS` or the default).
    """
    import torch

    from cra_lang.rl.deep.numerics import ensure

    ensure(numerics)  # before SB3's first torch operation
    torch.set_num_threads(threads)
    a = deep_variant(algo)
    p = deep_hyper(preset) if isinstance(preset, str) else preset
    machine = as_machine(spec)
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    model, evaluate, callbacks = build(a, machine, env_id, p, seed, steps, n_envs, env_kwargs)
    model.set_logger(configure_logger(out))
    dec = Decisions.of(p, steps)  # k = 1: SB3's steps are env steps
    record, wall, eval_s = learn(model, evaluate, callbacks, dec.total, dec.eval_every,
                                 dec.repeat)
    curve = Curve(*(tuple(r[i] for r in record) for i in range(4)), wall,
                  model.num_timesteps * dec.repeat / max(wall - eval_s, 1e-9))
    if out is not None:
        write_curve(out, record, curve, {"algo": a.name, "env": env_id, "machine": machine.name,
                                         "seed": seed, "steps": steps, "preset": asdict(p)})
    return curve


__all__ = ["Curve", "train_deep"]
