"""The editor server the LSP tests talk to over JSON-RPC, one per test module."""

from __future__ import annotations

import pytest

from tests.lsp.rpc import Server


@pytest.fixture(scope="module")
def server():
    s = Server()
    s.initialize()
    yield s
    assert s.close() == 0
