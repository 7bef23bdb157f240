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
import inspect
import multiprocessing
import multiprocessing.connection
import traceback
from collections.abc import AsyncIterator, Callable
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
    """Run one job in the child.  It sends ("part", item) for each item a generator job yields,
    then ("done", None); ("ok", result) for a plain one; ("error", traceback) if it raises."""
    try:
        result = JOBS[job](*args)
        if inspect.isgenerator(result):
            for item in result:
                conn.send(("part", item))
            conn.send(("done", None))
        else:
            conn.send(("ok", result))
    except Exception:
        conn.send(("error", traceback.format_exc()))
    conn.close()


def _receive(conn: multiprocessing.connection.Connection) -> tuple[str, Any]:
    try:
        return conn.recv()
    except (EOFError, OSError):
        return "died", None


def _reap(proc: multiprocessing.process.BaseProcess) -> None:
    proc.join()
    proc.close()


async def parts(job: str, *args: Any) -> AsyncIterator[Any]:
    """Run `JOBS[job](*args)` in a child process and yield what it sends as it comes (each
    item of a generator job; the result of a plain one).  Cancelling the consuming task kills
    the child at once."""
    ctx = _context()
    ours, theirs = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(theirs, job, args), daemon=True,
                       name=f"cra-lsp-{job}")
    loop = asyncio.get_running_loop()
    try:
        proc.start()
    finally:
        theirs.close()  # the child's end is the child's: EOF here once it exits
    answer: asyncio.Future[tuple[str, Any]] | None = None
    try:
        while True:
            answer = loop.run_in_executor(None, _receive, ours)
            status, value = await asyncio.shield(answer)  # cancelled: the read goes on...
            if status in ("part", "ok"):
                yield value
            if status != "part":
                break
    finally:
        if proc.is_alive():
            proc.kill()  # ...until this kill ends it with EOF
        if answer is None:
            ours.close()
        else:  # closed once nothing reads it
            answer.add_done_callback(lambda _f: ours.close())
        loop.run_in_executor(None, _reap, proc)
    if status == "error":
        raise JobFailed(value)
    if status == "died":
        raise JobFailed(f"the {job} process died")


async def run(job: str, *args: Any) -> Any:
    """The one result of a plain job (`parts` for a generator job)."""
    results = [value async for value in parts(job, *args)]
    return results[-1]
