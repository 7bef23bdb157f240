"""`lsp/checks` (which version of a document is checked, and when) with a stand-in checker, and
`lsp/worker` (jobs in child processes: results, failures, a cancelled job's process killed)."""

from __future__ import annotations

import asyncio
import signal
import time
from collections.abc import AsyncIterator

import pytest

from cra_lang.lsp import worker
from cra_lang.lsp.checks import Checks
from cra_lang.lsp.language import Diagnosed, Index

pytestmark = pytest.mark.asyncio


class Recorder:
    """A checker that takes `seconds` per check, and a publisher that records what came."""

    def __init__(self, seconds: float = 0.0):
        self.seconds = seconds
        self.started: list[str] = []
        self.published: list[tuple[str, int | None, str]] = []

    async def check(self, text: str, file: str) -> AsyncIterator[Diagnosed | Index]:
        self.started.append(text)
        await asyncio.sleep(self.seconds)
        yield Diagnosed([], False, {})

    def publish(self, uri: str, version: int | None, text: str, _p: Diagnosed | Index) -> None:
        self.published.append((uri, version, text))


async def test_a_burst_is_checked_once_its_last_version():
    r = Recorder()
    checks = Checks(r.check, r.publish, debounce=0.05)
    for v in range(1, 11):
        checks.changed("a", v, f"text {v}", "a.cra")
        await asyncio.sleep(0.001)
    await checks.settled()
    assert r.started == ["text 10"] and r.published == [("a", 10, "text 10")]


async def test_a_new_version_drops_the_running_check():
    r = Recorder(seconds=0.3)
    checks = Checks(r.check, r.publish, debounce=0.0)
    checks.changed("a", 1, "one", "a.cra")
    await asyncio.sleep(0.1)  # the check of version 1 is running
    checks.changed("a", 2, "two", "a.cra")
    await checks.settled()
    assert r.started == ["one", "two"] and r.published == [("a", 2, "two")]


async def test_documents_are_checked_independently():
    r = Recorder(seconds=0.05)
    checks = Checks(r.check, r.publish, debounce=0.0)
    checks.changed("a", 1, "a1", "a.cra")
    checks.changed("b", 1, "b1", "b.cra")
    checks.changed("a", 2, "a2", "a.cra")  # drops a1, not b1
    checks.closed("c")
    await checks.settled()
    assert sorted(r.published) == [("a", 2, "a2"), ("b", 1, "b1")]


async def test_a_closed_document_is_not_published():
    r = Recorder(seconds=0.1)
    checks = Checks(r.check, r.publish, debounce=0.0)
    checks.changed("a", 1, "a1", "a.cra")
    await asyncio.sleep(0.02)
    checks.closed("a")
    await asyncio.sleep(0.2)
    assert r.published == []


async def test_a_failing_checker_publishes_nothing_and_checks_go_on(caplog):
    calls = []

    async def flaky(text: str, file: str) -> AsyncIterator[Diagnosed]:
        calls.append(text)
        if text == "bad":
            raise worker.JobFailed("boom")
        yield Diagnosed([], False, {})

    published = []
    checks = Checks(flaky, lambda u, v, t, a: published.append(v), debounce=0.0)
    checks.changed("a", 1, "bad", "a.cra")
    await checks.settled()
    checks.changed("a", 2, "good", "a.cra")
    await checks.settled()
    assert published == [2] and "checking a (version 1) failed" in caplog.text


async def test_a_request_after_the_diagnostics_waits_for_the_index():
    events: list[str] = []

    async def two_parts(text: str, file: str) -> AsyncIterator[Diagnosed | Index]:
        yield Diagnosed([], True, {})
        await asyncio.sleep(0.2)  # the index is built and sent
        yield Index({}, {}, {})

    def publish(uri: str, version: int | None, text: str, part: Diagnosed | Index) -> None:
        events.append(type(part).__name__)

    checks = Checks(two_parts, publish, debounce=0.0)
    checks.changed("a", 1, "a1", "a.cra")
    while not events:
        await asyncio.sleep(0.01)
    await checks.indexed("a")  # as a hover right after the diagnostics does
    events.append("request")
    await checks.indexed("b")  # nothing on its way: at once
    assert events == ["Diagnosed", "Index", "request"]


async def test_a_newer_version_lets_an_older_check_send_its_index():
    published: list[tuple[int | None, str]] = []

    async def two_parts(text: str, file: str) -> AsyncIterator[Diagnosed | Index]:
        yield Diagnosed([], text == "parses", {})
        if text == "parses":
            await asyncio.sleep(0.2)  # the index is built and sent
            yield Index({}, {}, {})

    checks = Checks(two_parts, lambda u, v, t, p: published.append((v, type(p).__name__)),
                    debounce=0.0)
    checks.changed("a", 1, "parses", "a.cra")
    while not published:
        await asyncio.sleep(0.01)
    checks.changed("a", 2, "broken", "a.cra")  # while version 1's index is on its way
    await checks.settled()
    assert published == [(1, "Diagnosed"), (2, "Diagnosed"), (1, "Index")]


async def test_a_job_runs_in_a_child_process():
    text = "states s0 start s0 accept d\ns0 -> dd on true\n"
    diagnosed, idx = [part async for part in worker.parts("analyse", text, "x.cra")]
    assert diagnosed.parsed and "unknown state 'dd'" in diagnosed.diagnostics[0].message
    assert set(idx.symbols) == {"s0", "d"}
    (broken,) = [part async for part in worker.parts("analyse", "states s0 ]", "x.cra")]
    assert not broken.parsed and set(broken.scanned) == {"s0"}
    new, problem = await worker.run("format", "states s0 ]\n", "x.cra")
    assert new is None and "syntax error" in problem.message


async def test_a_cancelled_job_is_killed_at_once(monkeypatch):
    ended: list[int | None] = []
    reap = worker._reap

    def record(proc) -> None:
        proc.join()
        ended.append(proc.exitcode)
        reap(proc)

    monkeypatch.setattr(worker, "_reap", record)
    text = "\n".join(["states " + ", ".join(f"u{i}" for i in range(4000)), "start u0",
                      "accept done", *(f"u{i} -> u{i} otherwise" for i in range(4000))])
    job = asyncio.ensure_future(worker.run("format", text, "big.cra"))
    await asyncio.sleep(0.3)
    t = time.perf_counter()
    job.cancel()
    with pytest.raises(asyncio.CancelledError):
        await job
    assert time.perf_counter() - t < 0.5
    await asyncio.sleep(0.2)
    assert ended == [-signal.SIGKILL]  # killed, not left to finish its seconds of work


async def test_a_job_that_raises_says_why():
    with pytest.raises(worker.JobFailed, match="AttributeError"):
        await worker.run("format", None, "x.cra")
