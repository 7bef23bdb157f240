"""When the editor server checks a document: only its newest version, once the edits pause, in a
child process (`worker`), so that no check holds a request.

Each keystroke is a new version.  Checking every version in turn made a 20,000-state spec (about
1.3 s a check) answer a hover on another document 13 s after ten quick keystrokes (the figures
are in docs/language.md, "Big documents").  Here a new version cancels the document's pending
check (one still waiting out the pause is dropped; one running is killed with its process) and
is checked itself after DEBOUNCE_S without a newer one; each document has its own pending check,
so one document's edits never delay another's diagnostics.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator, Callable

from cra_lang.lsp.language import Diagnosed, Index

DEBOUNCE_S = 0.1
"""Pause in a document's edits before it is checked: shorter than a person notices, longer than
the gap between the keystrokes of a burst (an editor sends one version per keystroke)."""

log = logging.getLogger(__name__)

Part = Diagnosed | Index
Check = Callable[[str, str], AsyncIterator[Part]]
"""(text, file) -> the parts of its analysis as they come: `worker.parts("analyse", ...)`, or
a stand-in in tests."""
Publish = Callable[[str, "int | None", str, Part], None]
"""(uri, version, text of that version, one part of its analysis)."""


class Checks:
    """The pending check of every open document (at most one each)."""

    def __init__(self, check: Check, publish: Publish, debounce: float = DEBOUNCE_S):
        self.check = check
        self.publish = publish
        self.debounce = debounce
        self.pending: dict[str, asyncio.Task[None]] = {}
        self.streaming: set[str] = set()
        """Documents whose check has published its diagnostics and is still sending the rest
        (the index): a request on one waits for it (`indexed`)."""

    def changed(self, uri: str, version: int | None, text: str, file: str,
                at_once: bool = False) -> None:
        """A new version of a document: drop its older check and schedule this one (after the
        pause, or `at_once`: a document just opened has no burst to wait for)."""
        old = self.pending.pop(uri, None)
        if old is not None:
            old.cancel()
        self.streaming.discard(uri)
        self.pending[uri] = asyncio.ensure_future(
            self._run(uri, version, text, file, 0.0 if at_once else self.debounce))

    def closed(self, uri: str) -> None:
        old = self.pending.pop(uri, None)
        if old is not None:
            old.cancel()
        self.streaming.discard(uri)

    async def _run(self, uri: str, version: int | None, text: str, file: str,
                   delay: float) -> None:
        await asyncio.sleep(delay)
        mine = asyncio.current_task()
        try:
            async for part in self.check(text, file):
                self.publish(uri, version, text, part)
                if self.pending.get(uri) is mine:
                    self.streaming.add(uri)
        except asyncio.CancelledError:
            raise
        except Exception:  # a crash of the checker: say so in the log, keep serving
            log.exception("checking %s (version %s) failed", uri, version)
        finally:
            if self.pending.get(uri) is mine:
                del self.pending[uri]
                self.streaming.discard(uri)

    async def indexed(self, uri: str, timeout: float = 5.0) -> None:
        """Wait, if the document's diagnostics are out and the rest of its check is on its way,
        for the rest (milliseconds for a small spec, about 0.5 s for 20,000 states), so that a
        request right after the diagnostics sees the names they speak of."""
        task = self.pending.get(uri)
        if uri in self.streaming and task is not None:
            await asyncio.wait({task}, timeout=timeout)

    async def settled(self) -> None:
        """Wait until no check is pending (tests)."""
        while self.pending:
            await asyncio.gather(*self.pending.values(), return_exceptions=True)
