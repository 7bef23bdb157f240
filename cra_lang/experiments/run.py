"""Experiments: (algorithm, seed) runs, their output directory, resume, local and Ray backends.

Layout of an experiment directory::

    config.json            everything needed to re-run (spec text, env, preset, versions)
    <algo>/seed_<k>.json   one learning curve per run, written atomically (tmp + os.replace)
    <algo>/summary.json    mean and bootstrap 95% CI over seeds of the headline metrics
    summary.json           the per-algorithm summaries together

A run is finished when its curve file exists; `resume` skips finished runs, so a killed
experiment loses only the runs in flight.  A run is a pure function of (config, algo, seed).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import platform
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

IDENTITY_EXCLUDE = ("versions", "created")


class ExperimentError(ValueError):
    """Bad experiment input: reported as one clear line, nothing overwritten."""


@dataclass(frozen=True)
class ExperimentConfig:
    spec_path: str
    spec_text: str
    env_id: str
    algos: tuple[str, ...]
    preset: str
    hypers: dict[str, dict[str, Any]]
    steps: int
    seeds: int
    base_seed: int = 0
    eval_every: int = 1000
    eval_episodes: int = 5
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    versions: dict[str, str] = field(default_factory=dict)
    created: str = ""

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["algos"] = list(self.algos)
        d["spec_sha256"] = hashlib.sha256(self.spec_text.encode()).hexdigest()
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ExperimentConfig:
        d = {k: v for k, v in d.items() if k != "spec_sha256"}
        d["algos"] = tuple(d["algos"])
        return cls(**d)

    def identity(self) -> dict[str, Any]:
        d = self.to_dict()
        for k in IDENTITY_EXCLUDE:
            d.pop(k, None)
        return d

    def run_seeds(self) -> list[int]:
        return [self.base_seed + k for k in range(self.seeds)]


def versions() -> dict[str, str]:
    import gymnasium

    out = {"python": platform.python_version(), "numpy": np.__version__,
           "gymnasium": gymnasium.__version__}
    try:
        from importlib.metadata import version

        out["cra_lang"] = version("cra-lang")
    except Exception:  # pragma: no cover - not installed as a distribution
        out["cra_lang"] = "unknown"
    try:
        root = Path(__file__).resolve().parent.parent
        out["git"] = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"],
                                    capture_output=True, text=True, timeout=5).stdout.strip()
    except Exception:  # pragma: no cover - no git
        out["git"] = "unknown"
    return out


# ------------------------------------------------------------------------ building blocks
def make_env(env_id: str, env_kwargs: dict[str, Any]):
    """The unwrapped environment (no checker wrappers on the hot path)."""
    import gymnasium as gym

    import cra_lang.envs

    try:
        return gym.make(env_id, **env_kwargs).unwrapped
    except gym.error.Error as err:
        known = ", ".join(sorted(cra_lang.envs.ENV_IDS))
        raise ExperimentError(f"unknown environment {env_id!r} ({err}); known: {known}") from None
    except TypeError as err:
        raise ExperimentError(f"environment {env_id!r} rejected its arguments: {err}") from None


def load_task(spec_text: str, spec_path: str):
    from cra_lang.api import compile as compile_spec
    from cra_lang.api import load

    return compile_spec(load(spec_text, file=spec_path))


def validate(config: ExperimentConfig) -> None:
    """Check everything that can be checked before any run starts."""
    from cra_lang.rl.registry import get_algorithm

    if config.steps <= 0 or config.seeds <= 0:
        raise ExperimentError("--steps and --seeds must be positive")
    if config.eval_every <= 0 or config.eval_episodes <= 0:
        raise ExperimentError("evaluation interval and episodes must be positive")
    for algo in config.algos:
        try:
            get_algorithm(algo)
        except KeyError as err:
            raise ExperimentError(str(err)) from None
    env = make_env(config.env_id, config.env_kwargs)
    task = load_task(config.spec_text, config.spec_path)
    deep = [a for a in config.algos if get_algorithm(a).family == "deep"]
    if deep:
        import importlib.util

        missing_pkgs = [m for m in ("torch", "stable_baselines3")
                        if importlib.util.find_spec(m) is None]
        if missing_pkgs:
            raise ExperimentError(f"{', '.join(deep)} need(s) the deep extra "
                                  f"({', '.join(missing_pkgs)} missing): pip install "
                                  f"torch==2.13.0 && pip install 'cra-lang[deep]'")
    env_props = set(getattr(env, "propositions", ()))
    missing = [p for p in task.propositions if p not in env_props]
    if missing:
        raise ExperimentError(
            f"spec {config.spec_path} uses proposition(s) {', '.join(missing)} that "
            f"{config.env_id} never reports (it reports: {', '.join(sorted(env_props))})")
    tabular = [a for a in config.algos if a not in deep]
    if tabular and not hasattr(env.observation_space, "n"):
        raise ExperimentError(f"{config.env_id} has a continuous observation space; the "
                              f"tabular algorithms ({', '.join(tabular)}) need a Discrete one; "
                              f"use a deep algorithm (dqn, cdqn, ...)")
    if deep:
        from cra_lang.rl.presets import DeepHyper

        for algo in deep:
            try:
                DeepHyper(**config.hypers[algo])
            except TypeError as err:
                raise ExperimentError(f"{algo}: bad deep hyperparameters: {err}") from None
    from cra_lang.rl.presets import TabularHyper

    for algo in tabular:  # build each agent once: emulating RMs, potentials, memory
        try:
            TabularHyper(**config.hypers[algo])
            get_algorithm(algo).factory(task, env, TabularHyper(**config.hypers[algo]),
                                        np.random.default_rng(0), config.steps)
        except (RuntimeError, ValueError, TypeError, MemoryError) as err:
            raise ExperimentError(f"{algo}: {err}") from None
        except Exception as err:  # analysis.TooLarge and friends
            if type(err).__name__ in ("TooLarge", "NoGoal"):
                raise ExperimentError(f"{algo}: {err}") from None
            raise


def atomic_write_json(path: Path, data: Any) -> None:
    """Write JSON so that a reader (or a crash) sees the old file or the new one, never half."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=1, allow_nan=True)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def curve_path(out: Path, algo: str, seed: int) -> Path:
    return out / algo / f"seed_{seed}.json"


def read_curve(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if data.get("complete") else None


# ------------------------------------------------------------------------ one run
def train_run(config: ExperimentConfig, algo: str, seed: int,
              progress: Callable[[int], None] | None = None) -> dict[str, Any]:
    """Train one agent and return its learning curve (a JSON-able dict)."""
    from cra_lang.rl.registry import get_algorithm

    if get_algorithm(algo).family == "deep":
        return _train_deep_run(config, algo, seed)
    from cra_lang.rl.evaluation import area_under_curve, evaluate, steps_to_solve
    from cra_lang.rl.presets import TabularHyper
    from cra_lang.rl.tabular.common import LabelReader

    hyper = TabularHyper(**config.hypers[algo])
    env = make_env(config.env_id, config.env_kwargs)
    eval_env = make_env(config.env_id, config.env_kwargs)
    task = load_task(config.spec_text, config.spec_path)
    labels = LabelReader(task)
    rng = np.random.default_rng(seed)
    agent = get_algorithm(algo).factory(task, env, hyper, rng, config.steps)
    eval_seeds = [1_000_000 + seed * config.eval_episodes + i
                  for i in range(config.eval_episodes)]

    curve: dict[str, list] = {k: [] for k in (
        "steps", "success", "eval_return", "eval_length", "eval_success_length",
        "train_return", "train_success", "episodes", "wall", "flux")}
    start = time.perf_counter()
    last_flux, last_step = 0.0, 0
    ep_returns: list[float] = []
    ep_success: list[bool] = []
    n_episodes = 0

    def record(t: int) -> None:
        nonlocal last_flux, last_step
        res = evaluate(agent, task, eval_env, eval_seeds, rng_seed=seed + t)
        curve["steps"].append(t)
        curve["success"].append(res.success)
        curve["eval_return"].append(res.ret)
        curve["eval_length"].append(res.length)
        curve["eval_success_length"].append(
            None if np.isnan(res.success_length) else res.success_length)
        curve["train_return"].append(float(np.mean(ep_returns)) if ep_returns else None)
        curve["train_success"].append(float(np.mean(ep_success)) if ep_success else None)
        curve["episodes"].append(n_episodes)
        curve["wall"].append(time.perf_counter() - start)
        span = max(t - last_step, 1)
        curve["flux"].append((agent.flux - last_flux) / span)
        last_flux, last_step = agent.flux, t
        ep_returns.clear()
        ep_success.clear()

    record(0)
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
            ep_returns.append(ep_ret)
            ep_success.append(bool(task.accepting[u]))
            n_episodes += 1
            obs, _ = env.reset()
            agent.begin(obs)
            u, c = task.initial()
            ep_ret = 0.0
        else:
            obs = nxt
        if t % config.eval_every == 0 or t == config.steps:
            record(t)
            if progress is not None:
                progress(t)
    wall = time.perf_counter() - start
    sts = steps_to_solve(curve["steps"], curve["success"])
    return {
        "algo": algo, "seed": seed, "complete": True, **curve,
        "steps_to_solve": sts,
        "final_success": curve["success"][-1],
        "auc": area_under_curve(curve["steps"], curve["success"]),
        "wall_time": wall, "steps_per_second": config.steps / wall if wall > 0 else None,
        "agent": agent.stats(),
    }


def _train_deep_run(config: ExperimentConfig, algo: str, seed: int) -> dict[str, Any]:
    """A deep run (SB3's own loop, `cra_lang.rl.deep`), in the same curve layout as tabular runs."""
    from dataclasses import replace

    from cra_lang.rl.deep.dqn import train_deep
    from cra_lang.rl.evaluation import area_under_curve, steps_to_solve
    from cra_lang.rl.presets import DeepHyper

    preset = replace(DeepHyper(**config.hypers[algo]), eval_every=config.eval_every,
                     eval_episodes=config.eval_episodes)
    task = load_task(config.spec_text, config.spec_path)
    c = train_deep(algo, task, config.env_id, config.steps, seed, out_dir=None, preset=preset,
                   env_kwargs=config.env_kwargs)
    n = len(c.steps)
    curve = {"steps": list(c.steps), "success": list(c.success),
             "eval_return": list(c.returns), "progress": list(c.progress)}
    for key in ("eval_length", "eval_success_length", "train_return", "train_success",
                "episodes", "wall", "flux"):
        curve[key] = [None] * n
    return {
        "algo": algo, "seed": seed, "complete": True, "family": "deep", **curve,
        "steps_to_solve": steps_to_solve(curve["steps"], curve["success"]),
        "final_success": curve["success"][-1],
        "auc": area_under_curve(curve["steps"], curve["success"]),
        "wall_time": c.wall_s, "steps_per_second": c.env_steps_per_s,
        "agent": {"configurations": None, "q_bytes": None},
    }


def run_and_save(config_dict: dict[str, Any], out: str, algo: str, seed: int,
                 queue: Any = None) -> str:
    """Worker entry point (picklable): train, then write the curve atomically."""
    config = ExperimentConfig.from_dict(config_dict)
    progress = None
    if queue is not None:
        def progress(t: int) -> None:
            queue.put((algo, seed, t))
    curve = train_run(config, algo, seed, progress)
    atomic_write_json(curve_path(Path(out), algo, seed), curve)
    return f"{algo}/{seed}"


# ------------------------------------------------------------------------ experiments
EXTENDABLE = ("algos", "seeds", "hypers")  # what --resume may grow in an existing directory


def merge_configs(old: ExperimentConfig, new: ExperimentConfig) -> ExperimentConfig:
    """`old` grown by `new`'s extra algorithms and seeds, or ExperimentError if they differ.

    An algorithm both name must have the same hyperparameters: its finished curves are reused.
    """
    a, b = old.identity(), new.identity()
    diff = sorted(k for k in set(a) | set(b) if k not in EXTENDABLE and a.get(k) != b.get(k))
    diff += sorted(f"hyperparameters of {algo}" for algo in new.algos
                   if algo in old.hypers and old.hypers[algo] != new.hypers[algo])
    if diff:
        raise ExperimentError(f"differs in: {', '.join(diff)}")
    algos = old.algos + tuple(x for x in new.algos if x not in old.algos)
    hypers = {**new.hypers, **old.hypers}
    return dataclasses.replace(old, algos=algos, hypers=hypers,
                               seeds=max(old.seeds, new.seeds))


def prepare_out(config: ExperimentConfig, out: Path, resume: bool) -> ExperimentConfig:
    """Refuse another experiment's directory; write config.json; return the directory's config.

    With `resume` an experiment may be extended by more seeds or algorithms (config.json is
    rewritten to the union); anything else that differs is refused without touching the files.
    """
    cfg_path = out / "config.json"
    if cfg_path.exists():
        try:
            old = ExperimentConfig.from_dict(json.loads(cfg_path.read_text(encoding="utf-8")))
        except (ValueError, TypeError, KeyError) as err:
            raise ExperimentError(f"{cfg_path} is not a cra train config ({err}); "
                                  f"choose another --out") from None
        try:
            merged = merge_configs(old, config)
        except ExperimentError as err:
            raise ExperimentError(f"{out} holds another experiment ({err}); "
                                  f"choose another --out") from None
        if not resume:
            raise ExperimentError(f"{out} already holds this experiment; pass --resume to "
                                  f"finish or extend it, or choose another --out")
        if merged.identity() != old.identity():
            atomic_write_json(cfg_path, merged.to_dict())
        return merged
    if out.exists() and any(out.iterdir()) and not resume:
        raise ExperimentError(f"{out} exists and is not empty; choose another --out")
    atomic_write_json(cfg_path, config.to_dict())
    return config


def pending_runs(config: ExperimentConfig, out: Path) -> list[tuple[str, int]]:
    return [(a, s) for a in config.algos for s in config.run_seeds()
            if read_curve(curve_path(out, a, s)) is None]


def run_experiment(config: ExperimentConfig, out: Path, *, backend: str = "local",
                   workers: int | None = None, resume: bool = False,
                   ray_address: str | None = None, show_progress: bool = True) -> dict:
    """Run every unfinished (algo, seed); returns the summaries.  Raises KeyboardInterrupt."""
    validate(config)
    merged = prepare_out(config, out, resume)
    todo = pending_runs(config, out)  # this call's runs; the summary covers the directory
    cfg = config.to_dict()
    if todo:
        if backend == "local":
            _run_local(cfg, out, todo, workers, show_progress, config.steps)
        elif backend == "ray":
            _run_ray(cfg, out, todo, ray_address, show_progress, config.steps)
        else:
            raise ExperimentError(f"unknown backend {backend!r} (local, ray)")
    return summarize(merged, out)


def _progress_bars(show: bool):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), disable=not show, transient=False)


def _run_local(cfg, out: Path, todo, workers, show, steps) -> None:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    workers = max(1, min(workers or os.cpu_count() or 1, len(todo)))
    with _progress_bars(show) as bars:
        tasks = {(a, s): bars.add_task(f"{a} seed {s}", total=steps) for a, s in todo}
        if workers == 1:
            for a, s in todo:
                cfg_obj = ExperimentConfig.from_dict(cfg)
                curve = train_run(cfg_obj, a, s,
                                  lambda t, k=(a, s): bars.update(tasks[k], completed=t))
                atomic_write_json(curve_path(out, a, s), curve)
            return
        ctx = mp.get_context("spawn")
        manager = ctx.Manager()
        queue = manager.Queue()
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
        try:
            futures = {pool.submit(run_and_save, cfg, str(out), a, s, queue): (a, s)
                       for a, s in todo}
            pending = set(futures)
            while pending:
                done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                while not queue.empty():
                    a, s, t = queue.get_nowait()
                    bars.update(tasks[(a, s)], completed=t)
                for f in done:
                    f.result()  # re-raise a worker's error
                    bars.update(tasks[futures[f]], completed=steps)
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            manager.shutdown()
            raise
        pool.shutdown()
        manager.shutdown()


def _run_ray(cfg, out: Path, todo, address, show, steps) -> None:
    try:
        import ray
    except ModuleNotFoundError:
        raise ExperimentError("--backend ray needs the ray extra (pip install "
                              "'cra-lang[ray]')") from None
    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=2, log_to_driver=False, include_dashboard=False)
        started = True
    try:
        remote = ray.remote(run_and_save)
        refs = {remote.remote(cfg, str(out.resolve()), a, s): (a, s) for a, s in todo}
        with _progress_bars(show) as bars:
            tasks = {k: bars.add_task(f"{k[0]} seed {k[1]}", total=steps) for k in todo}
            pending = list(refs)
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    ray.get(ref)
                    bars.update(tasks[refs[ref]], completed=steps)
    except BaseException:
        for ref in list(locals().get("refs", {})):
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()


# ------------------------------------------------------------------------ summaries
def _mean_or_none(values: list) -> float | None:
    vals = [v for v in values if v is not None]
    return float(np.mean(vals)) if vals else None


def summarize(config: ExperimentConfig, out: Path, n_resamples: int = 10_000) -> dict:
    """Per-algorithm mean and bootstrap CI over seeds; writes <algo>/summary.json."""
    from cra_lang.experiments.stats import bootstrap_ci

    result: dict[str, Any] = {}
    for algo in config.algos:
        curves = [c for s in config.run_seeds()
                  if (c := read_curve(curve_path(out, algo, s))) is not None]
        if not curves:
            continue
        solved = [c["steps_to_solve"] for c in curves if c["steps_to_solve"] is not None]
        censored = [c["steps_to_solve"] if c["steps_to_solve"] is not None else config.steps
                    for c in curves]
        summary = {
            "algo": algo, "runs": len(curves), "solved_runs": len(solved),
            "steps_to_solve": bootstrap_ci(censored, n_resamples).to_dict(),
            "steps_to_solve_note": "unsolved runs count as the full budget (censored)",
            "steps_to_solve_solved_only": (bootstrap_ci(solved, n_resamples).to_dict()
                                           if solved else None),
            "final_success": bootstrap_ci([c["final_success"] for c in curves],
                                          n_resamples).to_dict(),
            "auc": bootstrap_ci([c["auc"] for c in curves], n_resamples).to_dict(),
            "steps_per_second": float(np.mean([c["steps_per_second"] for c in curves])),
            "configurations": _mean_or_none([c["agent"].get("configurations")
                                             for c in curves]),
            "q_bytes": _mean_or_none([c["agent"].get("q_bytes") for c in curves]),
        }
        atomic_write_json(out / algo / "summary.json", summary)
        result[algo] = summary
    atomic_write_json(out / "summary.json", result)
    return result
