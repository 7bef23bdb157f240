"""Where runs execute: in this process, a local process pool, or a Ray cluster.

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
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from cra_lang.experiments.config import ExperimentConfig, ExperimentError
from cra_lang.experiments.results import atomic_write_json, curve_path, pending_runs, prepare_out
from cra_lang.experiments.run import train_run, validate
from cra_lang.experiments.summary import summarize
from cra_lang.rl.registry import missing_extra

BACKENDS = ("local", "ray")
PR_SET_PDEATHSIG = 1  # linux/prctl.h
RAY_CONNECT_TIMEOUT_S = 3.0
_WORKER: dict[str, Any] = {"queue": None, "parent": None}  # set in pool workers only


def run_experiment(config: ExperimentConfig, out: Path, *, backend: str = "local",
                   workers: int | None = None, resume: bool = False,
                   ray_address: str | None = None, show_progress: bool = True) -> dict:
    """Run every unfinished (algo, seed); returns the summaries.  Raises KeyboardInterrupt."""
    if backend not in BACKENDS:
        raise ExperimentError(f"unknown backend {backend!r} ({', '.join(BACKENDS)})")
    validate(config)
    if backend == "ray":
        ray_preflight(ray_address)
    merged = prepare_out(config, out, resume)
    todo = pending_runs(config, out)  # this call's runs; the summary covers the directory
    if todo:
        cfg = config.to_dict()
        if backend == "local":
            run_local(cfg, out, todo, workers, show_progress, config.steps)
        else:
            run_ray(cfg, out, todo, ray_address, show_progress, config.steps)
    return summarize(merged, out)


def run_and_save(config_dict: dict[str, Any], out: str, algo: str, seed: int) -> str:
    """Worker entry point (picklable): train, then write the curve atomically."""
    config = ExperimentConfig.from_dict(config_dict)
    queue = _WORKER["queue"]
    progress = None if queue is None else (lambda t: queue.put((algo, seed, t)))
    curve = train_run(config, algo, seed, progress)
    _exit_if_orphaned()  # never write into a directory whose experiment was killed
    atomic_write_json(curve_path(Path(out), algo, seed), curve)
    return f"{algo}/{seed}"


def _progress_bars(show: bool):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), disable=not show, transient=False)


# ------------------------------------------------------------------------ local
def run_local(cfg: dict[str, Any], out: Path, todo: list[tuple[str, int]], workers: int | None,
              show: bool, steps: int) -> None:
    """Run `todo` here (one worker) or in a pool of spawned processes."""
    workers = max(1, min(workers or os.cpu_count() or 1, len(todo)))
    with _progress_bars(show) as bars:
        tasks = {(a, s): bars.add_task(f"{a} seed {s}", total=steps) for a, s in todo}
        if workers == 1:
            config = ExperimentConfig.from_dict(cfg)
            for a, s in todo:
                curve = train_run(config, a, s,
                                  lambda t, k=(a, s): bars.update(tasks[k], completed=t))
                atomic_write_json(curve_path(out, a, s), curve)
            return
        _run_pool(cfg, out, todo, workers, bars, tasks, steps)


def _run_pool(cfg: dict[str, Any], out: Path, todo: list[tuple[str, int]], workers: int,
              bars: Any, tasks: dict, steps: int) -> None:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    before = set(mp.active_children())
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=worker_init,
                               initargs=(queue, os.getpid()))
    try:
        with _sigterm_interrupts():
            futures = {pool.submit(run_and_save, cfg, str(out), a, s): (a, s) for a, s in todo}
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
    msg = missing_extra("ray", "--backend ray")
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


def run_ray(cfg: dict[str, Any], out: Path, todo: list[tuple[str, int]], address: str | None,
            show: bool, steps: int) -> None:
    """Each (algo, seed) as a Ray task (a local Ray with 2 CPUs unless `address`)."""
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
        for ref in refs:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()
