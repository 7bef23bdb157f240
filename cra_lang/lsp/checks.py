"""When the editor server checks a document: only its newest version, once the edits pause, in a
child process (`worker`), so that no check holds a request.

Each keystroke is a new version.  Checking every version in turn, on the request loop, made a
20,000-state spec answer a hover on another document 19-27 s after ten quick keystrokes (the
figures are in docs/language.md, "Big documents").  Here a new version cancels the document's
pending check (one still waiting out the pause is dropped; one running is killed with its
process) and is checked itself after DEBOUNCE_S without a newer one; each document has its own
pending check, so one document's edits never delay another's diagnostics.  A check that has
published its diagnostics and only has its index left to send is let finish: the index of the
last version that parsed is what hover, definition and completion use meanwhile.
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
    """The pending check of every open document (at most one each), and the checks that have
    published their diagnostics and are still sending their index."""

    def __init__(self, check: Check, publish: Publish, debounce: float = DEBOUNCE_S):
        self.check = check
        self.publish = publish
        self.debounce = debounce
        self.pending: dict[str, asyncio.Task[None]] = {}
        self.finishing: dict[str, set[asyncio.Task[None]]] = {}
        """Per document, older checks whose diagnostics are out: a newer version does not kill
        them, so the index of a version that parsed is not lost on the way."""
        self.streaming: set[asyncio.Task[None]] = set()
        """Checks whose diagnostics are out and whose index is on its way (`indexed`)."""

    def changed(self, uri: str, version: int | None, text: str, file: str,
                at_once: bool = False) -> None:
        """A new version of a document: drop its older check (unless that one only has its
        index left to send) and schedule this one (after the pause, or `at_once`: a document
        just opened has no burst to wait for)."""
        old = self.pending.pop(uri, None)
        if old is not None and old in self.streaming:
            self.finishing.setdefault(uri, set()).add(old)
        elif old is not None:
            old.cancel()
        self.pending[uri] = asyncio.ensure_future(
            self._run(uri, version, text, file, 0.0 if at_once else self.debounce))

    def closed(self, uri: str) -> None:
        for task in (self.pending.pop(uri, None), *self.finishing.pop(uri, ())):
            if task is not None:
                task.cancel()

    async def _run(self, uri: str, version: int | None, text: str, file: str,
                   delay: float) -> None:
        await asyncio.sleep(delay)
        mine = asyncio.current_task()
        assert mine is not None
        try:
            async for part in self.check(text, file):
                if isinstance(part, Index) or self.pending.get(uri) is mine:
                    self.publish(uri, version, text, part)  # never an older version's diagnostics
                self.streaming.add(mine)
        except asyncio.CancelledError:
            raise
        except Exception:  # a crash of the checker: say so in the log, keep serving
            log.exception("checking %s (version %s) failed", uri, version)
        finally:
            self.streaming.discard(mine)
            if self.pending.get(uri) is mine:
                del self.pending[uri]
            older = self.finishing.get(uri)
            if older is not None:
                older.discard(mine)
                if not older:
                    del self.finishing[uri]

    async def indexed(self, uri: str, timeout: float = 5.0) -> None:
        """Wait, if the document's diagnostics are out and the rest of its check is on its way,
        for the rest (milliseconds for a small spec, about 0.5 s for 20,000 states), so that a
        request right after the diagnostics sees the names they speak of."""
        tasks = {t for t in (self.pending.get(uri), *self.finishing.get(uri, ()))
                 if t is not None and t in self.streaming}
        if tasks:
            await asyncio.wait(tasks, timeout=timeout)

    async def settled(self) -> None:
        """Wait until no check is pending or finishing (tests)."""
        while self.pending or self.finishing:
            tasks = [*self.pending.values(), *(t for ts in self.finishing.values() for t in ts)]
            await asyncio.gather(*tasks, return_exceptions=True)
