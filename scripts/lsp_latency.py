"""How `cra lsp` answers while a big document is being edited: the figures in docs/language.md,
"Editor support" ("Big documents").

    python scripts/lsp_latency.py [--states 20000] [--bursts 10,20] [--tree DIR]

Drives the real server (`python -m cra_lang.cli lsp`, PYTHONPATH = --tree, default this
checkout) over standard input and output with a raw JSON-RPC client (standard library only, so
it measures any version of the server the same way).  It opens a small spec (anbcn) and a
generated one of N states (a chain, two rules per state), then:

1. **keystroke bursts**: K one-character edits of the big document, `--interval` apart (a
   quick typist), then at once a hover on the small document: how long the hover took, when
   the big document's diagnostics for its last version came, and how many diagnostics it was
   sent on the way (each one is a check that ran);
2. **hover on a state** of the big document: the reply's size;
3. **format and cancel**: "format document" on the big document, `$/cancelRequest` after
   `--cancel-after` seconds, then at once a hover on the small document: when each answer came.

The "before" figures in the docs are this script run on a checkout of the old commit
(`git archive COMMIT | tar -x -C /tmp/before`, then `--tree /tmp/before`).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
SMALL = ROOT / "specs" / "letterworld" / "anbcn.cra"


def big_spec(n: int) -> str:
    """A chain of n states, each with a rule on `a` and an `otherwise`; the last line names an
    unknown state `x` that the keystrokes lengthen (so each version has its own diagnostic)."""
    lines = ["machine big", "horizon 100", "propositions a, b exclusive", "counters k",
             "states " + ", ".join(f"u{i}" for i in range(n)), "start u0", "accept done", ""]
    for i in range(n):
        lines.append(f"u{i} -> {f'u{i + 1}' if i + 1 < n else 'done'} on a do k += 1  # step {i}")
        lines.append(f"u{i} -> u{i} otherwise")
    lines.append("u0 -> x on b")
    return "\n".join(lines) + "\n"


class Client:
    """A JSON-RPC client over a child's stdio: requests by id, notifications kept in order,
    each incoming message stamped with its arrival time."""

    def __init__(self, proc: asyncio.subprocess.Process):
        self.proc = proc
        self.next_id = 0
        self.waiting: dict[int, asyncio.Future[tuple[float, dict[str, Any], int]]] = {}
        self.notes: list[tuple[float, dict[str, Any]]] = []
        self.noted = asyncio.Event()
        self.reader = asyncio.ensure_future(self._read())

    async def _read(self) -> None:
        out = self.proc.stdout
        assert out is not None
        while True:
            length = 0
            while (line := await out.readline()) not in (b"\r\n", b""):
                if line.lower().startswith(b"content-length:"):
                    length = int(line.split(b":")[1])
            if not line:
                return
            body = await out.readexactly(length)
            msg, now = json.loads(body), time.perf_counter()
            if "id" in msg and "method" not in msg:
                self.waiting.pop(msg["id"]).set_result((now, msg, length))
            elif "id" in msg:  # a request from the server (e.g. workDoneProgress): say yes
                self.send({"jsonrpc": "2.0", "id": msg["id"], "result": None})
            else:
                self.notes.append((now, msg))
                self.noted.set()

    def send(self, msg: dict[str, Any]) -> None:
        body = json.dumps(msg).encode()
        assert self.proc.stdin is not None
        self.proc.stdin.write(b"Content-Length: %d\r\n\r\n%s" % (len(body), body))

    def request(self, method: str, params: Any
                ) -> tuple[int, asyncio.Future[tuple[float, dict[str, Any], int]]]:
        """Send a request; the future gives (arrival time, response, body bytes)."""
        self.next_id += 1
        fut = asyncio.get_running_loop().create_future()
        self.waiting[self.next_id] = fut
        self.send({"jsonrpc": "2.0", "id": self.next_id, "method": method, "params": params})
        return self.next_id, fut

    def notify(self, method: str, params: Any) -> None:
        self.send({"jsonrpc": "2.0", "method": method, "params": params})

    async def diagnostics(self, uri: str, since: int, accept: Any = None,
                          timeout: float = 600.0) -> tuple[float, dict[str, Any]]:
        """The first diagnostics for `uri` at index >= since that `accept` takes."""
        deadline = time.perf_counter() + timeout
        i = since
        while True:
            while i < len(self.notes):
                now, msg = self.notes[i]
                i += 1
                if msg.get("method") == "textDocument/publishDiagnostics" \
                        and msg["params"]["uri"] == uri and (accept is None or accept(msg)):
                    return now, msg
            self.noted.clear()
            await asyncio.wait_for(self.noted.wait(), max(deadline - time.perf_counter(), 0))

    def published(self, uri: str, since: int) -> int:
        return sum(1 for _t, m in self.notes[since:]
                   if m.get("method") == "textDocument/publishDiagnostics"
                   and m["params"]["uri"] == uri)


def _hover_params(uri: str, line: int, character: int) -> dict[str, Any]:
    return {"textDocument": {"uri": uri}, "position": {"line": line, "character": character}}


async def measure(args: argparse.Namespace) -> None:
    env = {**os.environ, "PYTHONPATH": str(args.tree)}
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "cra_lang.cli", "lsp", env=env, cwd=str(args.tree),
        stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE, limit=2**26)
    c = Client(proc)
    _id, fut = c.request("initialize", {"processId": os.getpid(), "rootUri": None,
                                        "capabilities": {}})
    await fut
    c.notify("initialized", {})
    small, big = SMALL.as_uri(), (ROOT / "big_generated.cra").as_uri()
    small_text, text = SMALL.read_text(), big_spec(args.states)
    hover_small = _hover_params(small, small_text.split("\n").index("u1 -> done on n == 0 "
                                                                    "reward 1"), 0)
    c.notify("textDocument/didOpen", {"textDocument": {"uri": small, "languageId": "cra",
                                                       "version": 1, "text": small_text}})
    await c.diagnostics(small, 0)
    t0, since = time.perf_counter(), len(c.notes)
    c.notify("textDocument/didOpen", {"textDocument": {"uri": big, "languageId": "cra",
                                                       "version": 1, "text": text}})
    t, _ = await c.diagnostics(big, since)
    print(f"big document: {args.states} states, {len(text) / 1e6:.1f} MB; "
          f"first diagnostics after {t - t0:.2f} s")

    last = text.count("\n") - 1
    column, version, typed = len("u0 -> x"), 1, ""
    for burst in args.bursts:
        since = len(c.notes)
        for _ in range(burst):
            version += 1
            typed += str(version % 10)
            at = {"line": last, "character": column + len(typed) - 1}
            c.notify("textDocument/didChange", {
                "textDocument": {"uri": big, "version": version},
                "contentChanges": [{"range": {"start": at, "end": at}, "text": typed[-1]}]})
            t_last = time.perf_counter()
            await asyncio.sleep(args.interval)
        t_hover = time.perf_counter()
        _id, fut = c.request("textDocument/hover", hover_small)
        t_answer, _msg, _n = await fut
        name = "x" + typed
        t_diag, _ = await c.diagnostics(
            big, since, lambda m, name=name: any(f"'{name}'" in d["message"]
                                                 for d in m["params"]["diagnostics"]))
        await asyncio.sleep(0.5)  # anything still coming for older versions
        print(f"{burst:3d} keystrokes {args.interval * 1000:.0f} ms apart: hover on the small "
              f"document {t_answer - t_hover:.2f} s; the last version's diagnostics "
              f"{t_diag - t_last:.2f} s after the last keystroke; "
              f"{c.published(big, since)} diagnostics sent for the big document")

    _id, fut = c.request("textDocument/hover", _hover_params(big, 9, 1))
    t_sent = time.perf_counter()
    t_answer, _msg, size = await fut
    print(f"hover on a state of the big document: {size / 1e3:.1f} KB in "
          f"{t_answer - t_sent:.2f} s")

    t_sent = time.perf_counter()
    fid, ffut = c.request("textDocument/formatting", {
        "textDocument": {"uri": big}, "options": {"tabSize": 4, "insertSpaces": True}})
    await asyncio.sleep(args.cancel_after)
    c.notify("$/cancelRequest", {"id": fid})
    t_cancel = time.perf_counter()
    _id, fut = c.request("textDocument/hover", hover_small)
    t_hover, _msg, _n = await fut
    t_format, fmsg, _n = await ffut
    outcome = (f"error {fmsg['error']['code']} ({fmsg['error']['message']})" if "error" in fmsg
               else "the formatted text")
    print(f"format, cancelled after {args.cancel_after:.1f} s: answered "
          f"{t_format - t_cancel:.2f} s after the cancel ({t_format - t_sent:.2f} s after the "
          f"request) with {outcome}; a hover on the small document sent after the cancel: "
          f"{t_hover - t_cancel:.2f} s")

    _id, fut = c.request("shutdown", None)
    await fut
    c.notify("exit", None)
    await asyncio.wait_for(proc.wait(), 30)
    c.reader.cancel()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--states", type=int, default=20000)
    p.add_argument("--bursts", default="10,20", help="keystrokes per burst (default 10,20)")
    p.add_argument("--interval", type=float, default=0.05, help="seconds between keystrokes")
    p.add_argument("--cancel-after", type=float, default=0.5)
    p.add_argument("--tree", type=Path, default=ROOT, help="source tree of the server")
    args = p.parse_args()
    args.bursts = [int(b) for b in args.bursts.split(",")]
    print(f"server from {args.tree}; load average {os.getloadavg()[0]:.2f}")
    asyncio.run(measure(args))


if __name__ == "__main__":
    main()
