"""`cra lsp` driven by a real LSP client over stdio (pytest-lsp): one server process for the
module, one document per test.  Diagnostics are compared with `cra check`'s own."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

pytest.importorskip("pygls")
pytest_lsp = pytest.importorskip("pytest_lsp")

from lsprotocol import types  # noqa: E402
from pytest_lsp import ClientServerConfig, LanguageClient, client_capabilities  # noqa: E402

from cra_lang.lang.fmt import format_text  # noqa: E402
from cra_lang.lsp.language import diagnostics as check_diagnostics  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
ANBCN = ROOT / "specs/letterworld/anbcn.cra"
module = pytest.mark.asyncio(loop_scope="module")


@pytest_lsp.fixture(scope="module", config=ClientServerConfig(
    server_command=[sys.executable, "-m", "cra_lang.cli", "lsp"],
    server_env={**os.environ, "PYTHONPATH": str(ROOT)}))
async def client(lsp_client: LanguageClient):
    await lsp_client.initialize_session(types.InitializeParams(
        capabilities=client_capabilities("visual-studio-code"), root_uri=ROOT.as_uri()))
    yield
    await lsp_client.shutdown_session()


async def _open(client: LanguageClient, name: str, text: str) -> str:
    """Open a document (under a name no other test uses) and wait for its diagnostics."""
    uri = (ROOT / "tests" / "lsp" / name).as_uri()
    client.text_document_did_open(types.DidOpenTextDocumentParams(
        types.TextDocumentItem(uri, "cra", 1, text)))
    await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    return uri


def _expected(uri_name: str, text: str) -> list[tuple[str, int, int, str]]:
    _spec, diags = check_diagnostics(text, str(ROOT / "tests" / "lsp" / uri_name))
    return [(d.severity, d.location.line - 1, d.location.column - 1, d.message) for d in diags]


def _got(client: LanguageClient, uri: str) -> list[tuple[str, int, int, str]]:
    sev = {1: "error", 2: "warning", 3: "note"}
    return [(sev[d.severity], d.range.start.line, d.range.start.character, d.message)
            for d in client.diagnostics[uri]]


@pytest.mark.slow
@module
async def test_diagnostics_are_those_of_cra_check(client: LanguageClient):
    text = ANBCN.read_text().replace("u1 -> done on n == 0", "u1 -> dnoe on n == 0")
    uri = await _open(client, "diag.cra", text)
    got = _got(client, uri)
    assert got == _expected("diag.cra", text)
    assert any("unknown state 'dnoe'" in g[3] and "did you mean 'done'" in g[3] for g in got)
    assert client.diagnostics[uri][0].source == "cra"


@module
async def test_diagnostics_follow_edits(client: LanguageClient):
    text = ANBCN.read_text()
    uri = await _open(client, "edit.cra", text)
    assert list(client.diagnostics[uri]) == []
    broken = text.replace("u0 -> u1   on B", "u0 -> u1   on ] B")
    client.text_document_did_change(types.DidChangeTextDocumentParams(
        types.VersionedTextDocumentIdentifier(uri=uri, version=2),
        [types.TextDocumentContentChangeWholeDocument(broken)]))
    await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    got = _got(client, uri)
    assert got == _expected("edit.cra", broken) and got[0][3].startswith("syntax error")
    client.text_document_did_change(types.DidChangeTextDocumentParams(
        types.VersionedTextDocumentIdentifier(uri=uri, version=3),
        [types.TextDocumentContentChangeWholeDocument(text)]))
    await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    assert list(client.diagnostics[uri]) == []


def _pos(text: str, needle: str, offset: int = 0) -> types.Position:
    i = text.index(needle) + offset
    return types.Position(text.count("\n", 0, i), i - (text.rfind("\n", 0, i) + 1))


@pytest.mark.slow
@module
async def test_hover(client: LanguageClient):
    text = ANBCN.read_text()
    uri = await _open(client, "hover.cra", text)

    async def hover(needle: str, offset: int = 0) -> str | None:
        h = await client.text_document_hover_async(types.HoverParams(
            types.TextDocumentIdentifier(uri), _pos(text, needle, offset)))
        return None if h is None else h.contents.value

    counter = await hover("do n += 1", 3)
    assert counter.startswith("**counter** `n`: counter, starts at 0")
    assert "updated by 2 rule(s), tested by 6" in counter and "counters n" in counter
    prop = await hover("on B and", 3)
    assert prop.startswith("**proposition** `B`: proposition (exclusive)")
    assert "propositions A, B, C exclusive" in prop
    state = await hover("u1 -> done", 0)
    assert state.startswith("**state** `u1`: state") and "rules (4):" in state
    assert "u1 -> done on n == 0 reward 1" in state
    assert (await hover("accept done", 8)).startswith("**state** `done`: accepting state")
    assert await hover("# The counter", 6) is None  # inside a comment


@module
async def test_definition(client: LanguageClient):
    text = ANBCN.read_text()
    uri = await _open(client, "def.cra", text)
    got = await client.text_document_definition_async(types.DefinitionParams(
        types.TextDocumentIdentifier(uri), _pos(text, "u1 -> fail", 7)))
    assert got.uri == uri
    decl = _pos(text, "reject fail", 7)
    assert got.range.start == decl
    assert got.range.end == types.Position(decl.line, decl.character + 4)
    none = await client.text_document_definition_async(types.DefinitionParams(
        types.TextDocumentIdentifier(uri), _pos(text, "reward 1", 2)))
    assert none is None  # a keyword has no declaration


@module
async def test_completion(client: LanguageClient):
    text = ANBCN.read_text() + "u1 -> \n"
    uri = await _open(client, "complete.cra", text)

    async def labels(line: int, character: int) -> dict[str, int]:
        got = await client.text_document_completion_async(types.CompletionParams(
            types.TextDocumentIdentifier(uri), types.Position(line, character)))
        return {i.label: i.kind for i in got.items}

    last = text.count("\n") - 1
    after_arrow = await labels(last, 6)  # never parsed: the names of the declaration lines
    assert set(after_arrow) == {"u0", "u1", "done", "fail"}
    assert after_arrow["u0"] == types.CompletionItemKind.Class
    client.text_document_did_change(types.DidChangeTextDocumentParams(
        types.VersionedTextDocumentIdentifier(uri=uri, version=2),
        [types.TextDocumentContentChangeWholeDocument(ANBCN.read_text())]))
    await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    client.text_document_did_change(types.DidChangeTextDocumentParams(
        types.VersionedTextDocumentIdentifier(uri=uri, version=3),
        [types.TextDocumentContentChangeWholeDocument(text)]))
    await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    again = await labels(last, 6)  # broken again: the names of the last version that parsed
    assert set(again) == {"u0", "u1", "done", "fail"}
    guard = await labels(*_line_end(text, "u0 -> u1   on B and"))
    assert {"A", "B", "C", "n", "not", "true"} <= set(guard) and "u0" not in set(guard)
    start = await labels(last + 1, 0)
    assert {"machine", "propositions", "u0", "reward"} <= set(start)


def _line_end(text: str, needle: str) -> tuple[int, int]:
    p = _pos(text, needle, len(needle) + 1)
    return p.line, p.character


@module
async def test_formatting_is_cra_fmt(client: LanguageClient):
    text = "machine  m\nstates s0 start s0 accept done\ns0->done on true # go\n"
    uri = await _open(client, "fmt.cra", text)
    edits = await client.text_document_formatting_async(types.DocumentFormattingParams(
        types.TextDocumentIdentifier(uri), types.FormattingOptions(4, True)))
    assert len(edits) == 1 and edits[0].new_text == format_text(text)
    assert edits[0].range.start == types.Position(0, 0)
    uri2 = await _open(client, "fmt2.cra", format_text(text))
    assert list(await client.text_document_formatting_async(types.DocumentFormattingParams(
        types.TextDocumentIdentifier(uri2), types.FormattingOptions(4, True)))) == []
    uri3 = await _open(client, "fmt3.cra", "states ]\n")
    assert await client.text_document_formatting_async(types.DocumentFormattingParams(
        types.TextDocumentIdentifier(uri3), types.FormattingOptions(4, True))) is None
    assert client.messages[-1].message.endswith("fmt3.cra:1:8: error: syntax error: "
                                                "unexpected ']'; expected a name")


@module
async def test_positions_count_utf16_units(client: LanguageClient):
    text = "# 💥 emoji before the error\nstates s0 start s0 accept d\nmachine m💥\n"
    uri = await _open(client, "utf16.cra", text)
    (d,) = client.diagnostics[uri]
    line = text.split("\n")[2]
    col = line.index("💥")
    assert (d.range.start.line, d.range.start.character) == (2, col)
    assert (d.range.end.line, d.range.end.character) == (2, col + 2)  # two UTF-16 units
    assert "unexpected character '💥'" in d.message
