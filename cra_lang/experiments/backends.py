"""Where runs execute: in this process, a local process pool, or a Ray cluster.

The unit of work is (algorithm, seeds): one seed for the process engine, a chunk of seeds for
the lockstep engine (`cra_lang.rl.tabular.lockstep`), one chunk per worker or Ray task, sized
so that the engine's memory bound fits a share of this machine's memory.  Chunking does not
change results: the engine's seed k is the same alone or in any batch.

Local pool workers die with the `cra train` that started them: on Linux the kernel sends them
SIGKILL when it dies (prctl PR_SET_PDEATHSIG), elsewhere (and as a fallback) a watchdog thread
notices that the parent is gone within half a second; a worker also checks its parent just
before it writes a curve.  SIGTERM and SIGINT of the parent stop the pool and its workers; the
finished runs stay on disk for `--resume`.
"""

from __future__ import annotations

import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cra_lang.experiments.config import ExperimentConfig, ExperimentError
from cra_lang.experiments.results import atomic_write_json, curve_path, pending_runs, prepare_out
from cra_lang.experiments.run import (
    load_task,
    train_deep_lockstep_runs,
    train_run,
    uses_lockstep,
    validate,
)
from cra_lang.experiments.summary import summarize
from cra_lang.extras import missing_extra

BACKENDS = ("local", "ray")
PR_SET_PDEATHSIG = 1  # linux/prctl.h
RAY_CONNECT_TIMEOUT_S = 3.0
_WORKER: dict[str, Any] = {"queue": None, "parent": None}  # set in pool workers only
MEMORY_SHARE = 0.5  # of physical memory, split between the workers, for lockstep chunks


@dataclass(frozen=True)
class Unit:
    """One piece of work: `seeds` of `algo`, in the lockstep engine or one seed per process."""

    algo: str
    seeds: tuple[int, ...]
    lockstep: bool
    memory_budget: int | None = None  # bytes a lockstep chunk's tables may grow to

    @property
    def label(self) -> str:
        s = self.seeds
        return f"{self.algo} seed {s[0]}" if len(s) == 1 else \
            f"{self.algo} seeds {s[0]}-{s[-1]} (x{len(s)})"


def run_experiment(config: ExperimentConfig, out: Path, *, backend: str = "local",
                   workers: int | None = None, resume: bool = False,
                   ray_address: str | None = None, show_progress: bool = True,
                   tensorboard: Path | None = None,
                   on_probe: Callable[[Any], None] | None = None) -> dict:
    """Run every unfinished (algo, seed); returns the summaries.  Raises KeyboardInterrupt.

    `on_probe` receives the labelling probe `validate` ran (`rl.probe.ProbeReport`), before
    any run starts.

    With `tensorboard` (a log directory) each unit's runs get their TensorBoard events as soon
    as their curves are saved, and the directory's finished runs that have none get them at
    the end (`experiments/tensorboard.py`).
    """
    if backend not in BACKENDS:
        raise ExperimentError(f"unknown backend {backend!r} ({', '.join(BACKENDS)})")
    if tensorboard is not None and (msg := missing_extra(None, "tensorboard", "--tensorboard")):
        raise ExperimentError(msg)
    report = validate(config)
    if on_probe is not None:
        on_probe(report)
    n_workers = max(1, workers or os.cpu_count() or 1)
    models = memory_models(config, n_workers)  # refuses what cannot fit, before any file
    if backend == "ray":
        ray_preflight(ray_address)
    merged = prepare_out(config, out, resume)
    todo = pending_runs(config, out)  # this call's runs; the summary covers the directory
    on_done = None
    if tensorboard is not None:
        try:
            tensorboard.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise ExperimentError(f"--tensorboard {tensorboard}: cannot create it "
                                  f"({err.strerror or err})") from None
        on_done = _tensorboard_logger(out, tensorboard)
    if todo:
        units = plan_units(config, todo, n_workers, models)
        cfg = config.to_dict()
        if backend == "local":
            run_local(cfg, out, units, workers, show_progress, config.steps, on_done)
        else:
            run_ray(cfg, out, units, ray_address, show_progress, config.steps, on_done)
    if tensorboard is not None:
        from cra_lang.experiments.tensorboard import log_missing

        log_missing(merged.algos, merged.run_seeds(), out, tensorboard)
    return summarize(merged, out)


def _tensorboard_logger(out: Path, logdir: Path) -> Callable[[Unit], None]:
    """After a unit's curves are saved (in this process, whatever ran them): their events."""
    from cra_lang.experiments.tensorboard import log_saved

    def on_done(unit: Unit) -> None:
        try:
            log_saved(out, logdir, unit.algo, unit.seeds)
        except OSError as err:  # a full disk must not stop the study: the curves are saved
            print(f"warning: --tensorboard {logdir}: cannot write the events of {unit.label} "
                  f"({err.strerror or err}); `cra train --resume --tensorboard` writes them "
                  f"later", file=sys.stderr)

    return on_done


def plan_units(config: ExperimentConfig, todo: list[tuple[str, int]],
               workers: int, models: dict[str, Any] | None = None) -> list[Unit]:
    """Group the pending (algo, seed) runs into units: lockstep chunks or single seeds
    (`models`: `memory_models`' figures, when the caller has them)."""
    constant = load_task(config.spec_text, config.spec_path, config.params).is_constant
    by_algo: dict[str, list[int]] = {}
    for a, s in todo:
        by_algo.setdefault(a, []).append(s)
    units: list[Unit] = []
    for algo, seeds in by_algo.items():
        if not uses_lockstep(config, algo, constant):
            _refuse_lockstep_only(config, algo)
            units += [Unit(algo, (s,), False) for s in seeds]
            continue
        size = chunk_size(config, algo, -(-len(seeds) // workers), workers,
                          (models or {}).get(algo))
        budget = worker_budget(workers)
        units += [Unit(algo, tuple(seeds[i:i + size]), True, budget)
                  for i in range(0, len(seeds), size)]
    return units


def _refuse_lockstep_only(config: ExperimentConfig, algo: str) -> None:
    """Settings only the lockstep engine honours are an error on the process engine."""
    dtype = config.hypers.get(algo, {}).get("q_dtype", "float64")
    if dtype != "float64":
        raise ExperimentError(f"{algo}: q_dtype={dtype} needs the lockstep engine, but {algo} "
                              f"runs one process per seed here (--engine {config.engine}; "
                              f"feature rewards and deep algorithms the deep lockstep trainer "
                              f"cannot step use that "
                              f"engine), whose Q tables are float64")


def worker_budget(workers: int) -> int:
    """Bytes of memory one worker's lockstep chunk may use: a share of physical memory."""
    return int(_physical_memory() * MEMORY_SHARE / max(workers, 1))


def memory_models(config: ExperimentConfig, workers: int) -> dict[str, Any]:
    """{algo: its lockstep memory model} for the tabular algorithms the engine runs here;
    ExperimentError, before anything is written, when the exact model says that not even one
    seed fits a worker's share (CRM's emulating RM is enumerated before the first step)."""
    from cra_lang.rl.tabular.lockstep import lockstep_variant, memory_model

    constant = load_task(config.spec_text, config.spec_path, config.params).is_constant
    models = {}
    for algo in config.algos:
        variant = lockstep_variant(algo)  # exact: the flat learners on the emulating RM
        if variant is None or not variant.emulating or variant.hierarchical or \
                not uses_lockstep(config, algo, constant):
            continue
        model = models[algo] = memory_model(config, algo)  # compiles the learning machine
        budget = worker_budget(workers)
        if model.exact and model.fixed + model.per_seed > budget:
            raise ExperimentError(_one_seed_too_big(config, algo, model, workers))
    return models


def _one_seed_too_big(config: ExperimentConfig, algo: str, model: Any, workers: int) -> str:
    """What works when one seed's exact tables exceed a worker's share: fewer workers (when
    some number of them fits), float32 tables, a shorter emulating-RM horizon."""
    from cra_lang.rl.tabular.lockstep_tables import memory_text

    need, budget = model.fixed + model.per_seed, worker_budget(workers)
    fixes = []
    fitting = [w for w in range(workers - 1, 0, -1) if need <= worker_budget(w)]
    if fitting:
        fixes.append(f"--workers {fitting[0]} (a {memory_text(worker_budget(fitting[0]))} "
                     f"share)")
    if config.hypers.get(algo, {}).get("q_dtype", "float64") == "float64" and \
            model.fixed + model.per_seed // 2 <= budget:
        fixes.append("--set q_dtype=float32 (half the memory)")
    fixes.append(f"a smaller emulating RM with --set rm_horizon=N, N < {model.horizon} "
                 f"(scripts/experiments/officeworld_mail.sh uses 60 on OfficeWorldMail)")
    return (f"{algo}: one seed's Q tables need {memory_text(need)} "
            f"({model.configurations - 1:,} configurations of the emulating reward machine at "
            f"horizon {model.horizon}), over "
            f"the {memory_text(budget)} memory share of each of {workers} worker(s); run "
            f"with " + ", or ".join(fixes))


def chunk_size(config: ExperimentConfig, algo: str, wanted: int, workers: int,
               model: Any = None) -> int:
    """`wanted` seeds per chunk, fewer when the engine's exact memory bound would not fit.

    A loose bound (configurations of a counting machine that grow as they are met) does not
    shrink the chunk: the engine checks its tables against the share as they grow instead, and
    a chunk that outgrows it stops with the number of seeds that would fit.
    """
    from cra_lang.rl.registry import DEEP, get_algorithm
    from cra_lang.rl.tabular.lockstep import memory_model, seeds_that_fit

    budget = worker_budget(workers)
    if get_algorithm(algo).family == DEEP:
        return _deep_chunk(config, algo, wanted, budget)
    if model is None:
        model = memory_model(config, algo)  # compiles the learning machine: once per algorithm
    need = model.fixed + wanted * model.per_seed
    if need <= budget or not model.exact:
        return wanted
    fit = max(seeds_that_fit(config, algo, budget, model=model), 1)
    print(f"warning: {algo}: {wanted} seeds per chunk need {need / 2**30:.1f} GiB, over the "
          f"{budget / 2**30:.1f} GiB share per worker; running chunks of {fit}", file=sys.stderr)
    return fit


def _deep_chunk(config: ExperimentConfig, algo: str, wanted: int, budget: int) -> int:
    """Deep lockstep: seeds per chunk whose replay buffers fit the memory share."""
    from cra_lang.rl.deep.memory import buffer_bytes_per_seed

    per_seed = buffer_bytes_per_seed(config, algo)
    fit = max(1, budget // max(per_seed, 1))
    if fit < wanted:
        print(f"warning: {algo}: {wanted} seeds per chunk need {wanted * per_seed / 2**30:.1f} "
              f"GiB of replay buffers, over the {budget / 2**30:.1f} GiB share per worker; "
              f"running chunks of {fit}", file=sys.stderr)
    return min(wanted, fit)


def _physical_memory() -> int:
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 8 * 2**30


def run_unit(config: ExperimentConfig, unit: Unit,
             progress: Callable[[int], None] | None) -> list[dict[str, Any]]:
    """Train a unit: its seeds in lockstep, or its one seed in this process."""
    if unit.lockstep:
        from cra_lang.rl.registry import DEEP, get_algorithm
        from cra_lang.rl.tabular.lockstep import train_lockstep

        if get_algorithm(unit.algo).family == DEEP:
            return train_deep_lockstep_runs(config, unit.algo, unit.seeds, progress)

        from cra_lang.rl.tabular.lockstep_tables import LockstepMemoryError

        try:
            return train_lockstep(config, unit.algo, unit.seeds, progress,
                                  memory_budget=unit.memory_budget)
        except LockstepMemoryError as err:
            raise ExperimentError(f"{unit.label}: {err}") from None
    return [train_run(config, unit.algo, seed, progress) for seed in unit.seeds]


def run_and_save(config_dict: dict[str, Any], out: str, unit: Unit) -> str:
    """Worker entry point (picklable): train a unit, then write its curves atomically."""
    config = ExperimentConfig.from_dict(config_dict)
    queue = _WORKER["queue"]
    progress = None if queue is None else (lambda t: queue.put((unit, t)))
    curves = run_unit(config, unit, progress)
    _exit_if_orphaned()  # never write into a directory whose experiment was killed
    for curve in curves:
        atomic_write_json(curve_path(Path(out), unit.algo, curve["seed"]), curve)
    return unit.label


def _progress_bars(show: bool):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), TextColumn("{task.fields[rate]}"), disable=not show,
                    transient=False)


def _add_bars(bars: Any, units: list[Unit], steps: int) -> dict[Unit, Any]:
    return {u: bars.add_task(u.label, total=steps, rate="") for u in units}


def _advance(bars: Any, task: Any, unit: Unit, t: int) -> None:
    """Move a unit's bar to step t, with the aggregate env steps/s over its seeds."""
    elapsed = bars.tasks[task].elapsed or 0.0
    rate = f"{len(unit.seeds) * t / elapsed:,.0f} steps/s" if elapsed > 0 else ""
    bars.update(task, completed=t, rate=rate)


# ------------------------------------------------------------------------ local
def run_local(cfg: dict[str, Any], out: Path, units: list[Unit], workers: int | None,
              show: bool, steps: int, on_done: Callable[[Unit], None] | None = None) -> None:
    """Run the units here (one worker) or in a pool of spawned processes; `on_done(unit)` is
    called here once a unit's curves are saved."""
    workers = max(1, min(workers or os.cpu_count() or 1, len(units)))
    with _progress_bars(show) as bars:
        tasks = _add_bars(bars, units, steps)
        if workers == 1:
            config = ExperimentConfig.from_dict(cfg)
            for u in units:
                for curve in run_unit(config, u, lambda t, u=u: _advance(bars, tasks[u], u, t)):
                    atomic_write_json(curve_path(out, u.algo, curve["seed"]), curve)
                if on_done is not None:
                    on_done(u)
            return
        _run_pool(cfg, out, units, workers, bars, tasks, steps, on_done)


def _run_pool(cfg: dict[str, Any], out: Path, units: list[Unit], workers: int,
              bars: Any, tasks: dict, steps: int,
              on_done: Callable[[Unit], None] | None) -> None:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    before = set(mp.active_children())
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=worker_init,
                               initargs=(queue, os.getpid()))
    try:
        with _sigterm_interrupts():
            futures = {pool.submit(run_and_save, cfg, str(out), u): u for u in units}
            pending = set(futures)
            while pending:
                done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                while not queue.empty():
                    u, t = queue.get_nowait()
                    _advance(bars, tasks[u], u, t)
                for f in done:
                    f.result()  # re-raise a worker's error
                    bars.update(tasks[futures[f]], completed=steps)
                    if on_done is not None:
                        on_done(futures[f])
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        _stop_children(set(mp.active_children()) - before)
        raise
    pool.shutdown()


@contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt (as SIGINT does) so that the pool is shut down."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, _frame: Any) -> None:
        raise KeyboardInterrupt(f"signal {signum}")

    old = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _stop_children(children: set) -> None:
    """Terminate the pool's worker processes (a cancelled pool lets running tasks finish)."""
    for p in children:
        p.terminate()
    deadline = time.monotonic() + 5
    for p in children:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()


def worker_init(queue: Any, parent: int) -> None:
    """Pool worker set-up: progress queue, die with the parent, leave SIGINT to the parent."""
    _WORKER["queue"], _WORKER["parent"] = queue, parent
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _set_parent_death_signal()
    _exit_if_orphaned()  # the parent died before the death signal was armed
    threading.Thread(target=_watch_parent, daemon=True, name="cra-parent-watchdog").start()


def _set_parent_death_signal() -> None:
    """Linux: the kernel SIGKILLs this process when its parent dies (no-op elsewhere)."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # no prctl: the watchdog remains
        pass


def _exit_if_orphaned() -> None:
    parent = _WORKER["parent"]
    if parent is not None and os.getppid() != parent:
        os._exit(1)


def _watch_parent() -> None:
    while True:
        time.sleep(0.5)
        _exit_if_orphaned()


# ------------------------------------------------------------------------ ray
def ray_preflight(address: str | None) -> None:
    """Fail fast: a closed --ray-address port or a missing ray extra is one line, not a hang."""
    if address:
        endpoint = _ray_endpoint(address)
        if endpoint is not None:
            try:
                socket.create_connection(endpoint, timeout=RAY_CONNECT_TIMEOUT_S).close()
            except OSError as err:
                raise ExperimentError(
                    f"cannot reach the Ray cluster at --ray-address {address} "
                    f"({err.strerror or err}); start it with `ray start --head` or leave "
                    f"--ray-address out to run Ray locally") from None
    msg = missing_extra(None, "ray", "--backend ray")
    if msg:
        raise ExperimentError(msg)


def _ray_endpoint(address: str) -> tuple[str, int] | None:
    """(host, port) of a Ray address; None for "auto"/"local" (Ray finds the cluster itself)."""
    if address in ("auto", "local"):
        return None
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "", address
    host, sep, port = rest.rpartition(":")
    if not sep:
        host, port = rest, "10001" if scheme == "ray" else "6379"
    try:
        return host.strip("[]") or "127.0.0.1", int(port)
    except ValueError:
        raise ExperimentError(f"--ray-address {address!r} is not HOST:PORT") from None


def run_ray(cfg: dict[str, Any], out: Path, units: list[Unit], address: str | None,
            show: bool, steps: int, on_done: Callable[[Unit], None] | None = None) -> None:
    """Each unit as a Ray task (a local Ray with 2 CPUs unless `address`)."""
    import ray

    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=2, log_to_driver=False, include_dashboard=False)
        started = True
    refs: dict = {}
    try:
        remote = ray.remote(run_and_save)
        refs = {remote.remote(cfg, str(out.resolve()), u): u for u in units}
        with _progress_bars(show) as bars:
            tasks = _add_bars(bars, units, steps)
            pending = list(refs)
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    ray.get(ref)
                    bars.update(tasks[refs[ref]], completed=steps)
                    if on_done is not None:
                        on_done(refs[ref])
    except BaseException:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()
