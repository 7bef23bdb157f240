"""`cra lsp` given what a client library would never send, over a raw JSON-RPC connection:
a lone surrogate in a document, requests whose params do not fit the method, requests for a
document that is not open.  Every request gets an answer, and the server goes on serving."""

from __future__ import annotations

import pytest

pytest.importorskip("pygls")

from tests.lsp.rpc import Server, position, uri

INVALID_PARAMS = -32602


def test_a_lone_surrogate_still_gets_its_diagnostics(server: Server):
    text = "# \ud800 before the error\nstates s0 start s0 accept d\nmachine m\ud800\n"
    got = server.open(uri("surrogate.cra"), text)
    (d,) = got["params"]["diagnostics"]
    assert "unexpected character" in d["message"]
    col = text.split("\n")[2].index("\ud800")  # one UTF-16 unit, as the client counts it
    assert d["range"]["start"] == {"line": 2, "character": col}
    assert d["range"]["end"] == {"line": 2, "character": col + 1}


def test_hover_after_a_lone_surrogate_in_a_comment(server: Server):
    text = "machine m  # \ud800 s0 here\nstates s0\nstart s0\naccept done\n" \
           "s0 -> done on true\n"
    doc = uri("surrogate_hover.cra")
    server.open(doc, text)
    in_comment = server.request("textDocument/hover", {
        "textDocument": {"uri": doc}, "position": position(text, "s0 here")})
    assert "error" not in in_comment and in_comment["result"] is None
    state = server.request("textDocument/hover", {
        "textDocument": {"uri": doc}, "position": position(text, "s0 -> done")})
    assert state["result"]["contents"]["value"].startswith("**state** `s0`")


@pytest.mark.parametrize("params", [
    {"textDocument": 5, "position": {"line": 0, "character": 0}},
    {"textDocument": {"uri": "file:///x.cra"}, "position": {"line": -1, "character": 0}},
    {"textDocument": {"uri": "file:///x.cra"}},
    None,
    [1, 2],
])
def test_malformed_params_get_invalid_params(server: Server, params):
    got = server.request("textDocument/hover", params, timeout=10)
    assert got["error"]["code"] == INVALID_PARAMS, got
    assert "textDocument/hover" in got["error"]["message"]


def test_the_server_goes_on_after_malformed_messages(server: Server):
    server.notify("textDocument/didOpen", {"textDocument": 5})  # a notification: no answer
    bad = server.start_request("textDocument/formatting", {"textDocument": []})
    doc = uri("after_malformed.cra")
    text = "states s0 start s0 accept d\ns0 -> d on true\n"
    server.open(doc, text)
    assert server.answer(bad, timeout=10)[1]["error"]["code"] == INVALID_PARAMS
    got = server.request("textDocument/definition", {
        "textDocument": {"uri": doc}, "position": position(text, "s0 -> d")})
    assert got["result"]["range"]["start"] == {"line": 0, "character": 7}


def test_a_document_that_is_not_open(server: Server):
    missing = {"textDocument": {"uri": uri("never_opened.cra")},
               "position": {"line": 0, "character": 0}}
    for method in ("textDocument/hover", "textDocument/definition"):
        assert server.request(method, missing) == {"jsonrpc": "2.0", "id": server.next_id,
                                                   "result": None}
    got = server.request("textDocument/formatting", {
        "textDocument": missing["textDocument"], "options": {"tabSize": 4,
                                                             "insertSpaces": True}})
    assert "error" not in got and got["result"] is None
