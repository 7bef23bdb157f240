"""A raw JSON-RPC client for `cra lsp` over stdio (standard library only): the tests that send
what a well-behaved LSP client library never would (malformed params, lone surrogates) and
those that time the server, with every message stamped on arrival."""

from __future__ import annotations

import json
import os
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]


class Server:
    """`python -m cra_lang.cli lsp` as a child; `request` waits for the answer to its id,
    `wait_for` for a notification; both give up after `timeout` seconds."""

    def __init__(self) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "cra_lang.cli", "lsp"], cwd=ROOT,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
            stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        self.inbox: queue.Queue[tuple[float, dict[str, Any]]] = queue.Queue()
        self.seen: list[tuple[float, dict[str, Any]]] = []
        self.next_id = 0
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        out = self.proc.stdout
        assert out is not None
        while True:
            length = 0
            while (line := out.readline()) not in (b"\r\n", b""):
                if line.lower().startswith(b"content-length:"):
                    length = int(line.split(b":")[1])
            if not line:
                return
            self.inbox.put((time.perf_counter(), json.loads(out.read(length))))

    def send(self, msg: dict[str, Any]) -> None:
        body = json.dumps({"jsonrpc": "2.0", **msg}).encode()  # ensure_ascii: \ud800 travels
        assert self.proc.stdin is not None
        self.proc.stdin.write(b"Content-Length: %d\r\n\r\n%s" % (len(body), body))
        self.proc.stdin.flush()

    def notify(self, method: str, params: Any) -> None:
        self.send({"method": method, "params": params})

    def start_request(self, method: str, params: Any) -> int:
        self.next_id += 1
        self.send({"id": self.next_id, "method": method, "params": params})
        return self.next_id

    def wait_for(self, test: Any, timeout: float = 30.0) -> tuple[float, dict[str, Any]]:
        """The first message (already seen or arriving) that `test` takes, with its time."""
        for i, (t, msg) in enumerate(self.seen):
            if test(msg):
                del self.seen[i]
                return t, msg
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no such message within {timeout} s")
            try:
                t, msg = self.inbox.get(timeout=left)
            except queue.Empty:
                continue
            if "id" in msg and "method" in msg:  # a request of the server's: answer it
                self.send({"id": msg["id"], "result": None})
            elif test(msg):
                return t, msg
            else:
                self.seen.append((t, msg))

    def answer(self, msg_id: int, timeout: float = 30.0) -> tuple[float, dict[str, Any]]:
        return self.wait_for(lambda m: m.get("id") == msg_id and "method" not in m, timeout)

    def request(self, method: str, params: Any, timeout: float = 30.0) -> dict[str, Any]:
        return self.answer(self.start_request(method, params), timeout)[1]

    def diagnostics(self, uri: str, timeout: float = 30.0) -> tuple[float, dict[str, Any]]:
        return self.wait_for(lambda m: m.get("method") == "textDocument/publishDiagnostics"
                             and m["params"]["uri"] == uri, timeout)

    def initialize(self) -> dict[str, Any]:
        got = self.request("initialize", {"processId": os.getpid(), "rootUri": None,
                                          "capabilities": {}})
        self.notify("initialized", {})
        return got

    def open(self, uri: str, text: str, version: int = 1) -> dict[str, Any]:
        """Open a document and wait for its first diagnostics."""
        self.notify("textDocument/didOpen", {"textDocument": {
            "uri": uri, "languageId": "cra", "version": version, "text": text}})
        return self.diagnostics(uri)[1]

    def close(self) -> int:
        """Shut down and exit politely; the exit status."""
        try:
            self.request("shutdown", None, timeout=10)
            self.notify("exit", None)
            return self.proc.wait(timeout=10)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()


def uri(name: str) -> str:
    return (ROOT / "tests" / "lsp" / name).as_uri()


def position(text: str, needle: str, offset: int = 0) -> dict[str, int]:
    """The UTF-16 position of `needle` (+ offset code points) in text."""
    i = text.index(needle) + offset
    start = text.rfind("\n", 0, i) + 1
    units = sum(2 if ord(c) > 0xFFFF else 1 for c in text[start:i])
    return {"line": text.count("\n", 0, i), "character": units}
