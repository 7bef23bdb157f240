"""The editor server's work off its request loop: every check and every format of a document runs
in a child process of its own.

Why a process per job: a check of a 20,000-state spec takes over a second and a format ten, all
of it Python holding the GIL, so in the server's process (or a thread of it) it would hold every
other request; and a job nobody wants any more (a newer version arrived, the client cancelled)
can be stopped at once only by killing its process.  Children come from a fork server that has
already imported the language (a job starts in milliseconds, and a killed one costs nothing to
replace); where there is no fork server (Windows) they are spawned.

A child answers through a private pipe (pickled, between this process and its own child), never
through standard output, which is the editor's channel; `server.serve` also points the process's
standard output at standard error before any child exists, so a stray print cannot reach the
editor from anywhere.
"""

from __future__ import annotations

import asyncio
import functools
import multiprocessing
import multiprocessing.connection
import traceback
from collections.abc import Callable
from typing import Any

from cra_lang.lsp import language

JOBS: dict[str, Callable[..., Any]] = {"analyse": language.analyse,
                                       "format": language.format_document}
"""What a child may be asked to run, by name (nothing else is ever called)."""


class JobFailed(Exception):
    """A job raised (its traceback is the message) or its process died without answering."""


@functools.cache
def _context() -> multiprocessing.context.BaseContext:
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["cra_lang.lsp.language"])
        return ctx
    return multiprocessing.get_context("spawn")


def _child(conn: multiprocessing.connection.Connection, job: str, args: tuple[Any, ...]) -> None:
    """Run one job in the child and send back ("ok", result) or ("error", traceback)."""
    try:
        answer: tuple[str, Any] = ("ok", JOBS[job](*args))
    except Exception:
        answer = ("error", traceback.format_exc())
    conn.send(answer)
    conn.close()


def _receive(conn: multiprocessing.connection.Connection) -> tuple[str, Any]:
    try:
        return conn.recv()
    except (EOFError, OSError):
        return "died", None


def _reap(proc: multiprocessing.process.BaseProcess) -> None:
    proc.join()
    proc.close()


async def run(job: str, *args: Any) -> Any:
    """Run `JOBS[job](*args)` in a child process and return its result; cancelling the
    awaiting task kills the child at once."""
    ctx = _context()
    ours, theirs = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(theirs, job, args), daemon=True,
                       name=f"cra-lsp-{job}")
    loop = asyncio.get_running_loop()
    try:
        proc.start()
    finally:
        theirs.close()  # the child's end is the child's: EOF here once it exits
    answer = loop.run_in_executor(None, _receive, ours)
    answer.add_done_callback(lambda _f: ours.close())  # only once nothing reads it
    try:
        status, value = await asyncio.shield(answer)
    finally:
        if proc.is_alive():
            proc.kill()  # cancelled: the reader then sees EOF
        loop.run_in_executor(None, _reap, proc)
    if status == "ok":
        return value
    raise JobFailed(value if status == "error" else f"the {job} process died")
