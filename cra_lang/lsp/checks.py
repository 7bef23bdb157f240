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
from collections.abc import Awaitable, Callable

from cra_lang.lsp.language import Analysis

DEBOUNCE_S = 0.1
"""Pause in a document's edits before it is checked: shorter than a person notices, longer than
the gap between the keystrokes of a burst (an editor sends one version per keystroke)."""

log = logging.getLogger(__name__)

Check = Callable[[str, str], Awaitable[Analysis]]
"""(text, file) -> the analysis: `worker.run("analyse", ...)`, or a stand-in in tests."""
Publish = Callable[[str, "int | None", str, Analysis], None]
"""(uri, version, text of that version, its analysis)."""


class Checks:
    """The pending check of every open document (at most one each)."""

    def __init__(self, check: Check, publish: Publish, debounce: float = DEBOUNCE_S):
        self.check = check
        self.publish = publish
        self.debounce = debounce
        self.pending: dict[str, asyncio.Task[None]] = {}

    def changed(self, uri: str, version: int | None, text: str, file: str,
                at_once: bool = False) -> None:
        """A new version of a document: drop its older check and schedule this one (after the
        pause, or `at_once`: a document just opened has no burst to wait for)."""
        old = self.pending.pop(uri, None)
        if old is not None:
            old.cancel()
        self.pending[uri] = asyncio.ensure_future(
            self._run(uri, version, text, file, 0.0 if at_once else self.debounce))

    def closed(self, uri: str) -> None:
        old = self.pending.pop(uri, None)
        if old is not None:
            old.cancel()

    async def _run(self, uri: str, version: int | None, text: str, file: str,
                   delay: float) -> None:
        await asyncio.sleep(delay)
        try:
            analysis = await self.check(text, file)
        except asyncio.CancelledError:
            raise
        except Exception:  # a crash of the checker: say so in the log, keep serving
            log.exception("checking %s (version %s) failed", uri, version)
            return
        finally:
            if self.pending.get(uri) is asyncio.current_task():
                del self.pending[uri]
        self.publish(uri, version, text, analysis)

    async def settled(self) -> None:
        """Wait until no check is pending (tests)."""
        while self.pending:
            await asyncio.gather(*self.pending.values(), return_exceptions=True)
