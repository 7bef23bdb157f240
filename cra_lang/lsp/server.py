"""`cra lsp`: the Language Server Protocol server (pygls) over standard input and output.

Features: diagnostics on open and change (those of `cra check`), hover, go to definition,
completion and document formatting (the function behind `cra fmt`).  This module translates
between the protocol and `cra_lang.lsp.language`: positions (the protocol counts in the
negotiated code units, UTF-16 by default; the language core counts code points), ranges, kinds
and severities.  Checks and formats run in child processes (`worker`), checks only for a
document's newest version (`checks`), so the request loop only ever does quick work; replies
are bounded (`language.MAX_LINE`, `MAX_RULES_SHOWN`, `MAX_COMPLETIONS`, `MAX_DIAGNOSTICS`).

While a document does not parse (mid-edit), hover, definition and completion use the last
version that did, as long as the declaration they point at is still where it was.
"""

from __future__ import annotations

import logging
import os
import sys
import urllib.parse
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from typing import BinaryIO

from lsprotocol import types
from pygls.exceptions import JsonRpcContentModified
from pygls.lsp.server import LanguageServer

from cra_lang.lang.diagnostics import Diagnostic, Location
from cra_lang.lsp import language, worker
from cra_lang.lsp.checks import Checks
from cra_lang.lsp.protocol import CraProtocol

NAME = "cra-lsp"
VERSION = "0.2.0"
MAX_DIAGNOSTICS = 1000
"""Diagnostics published per document; past it, one more says how many were left out."""

log = logging.getLogger(__name__)

_SEVERITY = {"error": types.DiagnosticSeverity.Error,
             "warning": types.DiagnosticSeverity.Warning,
             "note": types.DiagnosticSeverity.Information}
_KIND = {"proposition": types.CompletionItemKind.Constant,
         "counter": types.CompletionItemKind.Variable,
         "feature": types.CompletionItemKind.Field,
         "state": types.CompletionItemKind.Class,
         "keyword": types.CompletionItemKind.Keyword,
         "function": types.CompletionItemKind.Function}


def uri_to_file(uri: str) -> str:
    """The file system path of a `file:` URI (the name diagnostics carry), else the URI."""
    parsed = urllib.parse.urlparse(uri)
    return urllib.parse.unquote(parsed.path) if parsed.scheme == "file" else uri


def file_to_uri(path: str) -> str:
    return "file://" + urllib.parse.quote(path) if path.startswith("/") else path


# ---------------------------------------------------------------------------- positions


def _units(text: str, encoding: str) -> int:
    """Length of `text` in the protocol's code units, counted from the code points (encoding
    the text would fail on a lone surrogate, which JSON can carry: one UTF-16 unit, and the
    three bytes of its code point in UTF-8)."""
    if encoding == types.PositionEncodingKind.Utf32:
        return len(text)
    if encoding == types.PositionEncodingKind.Utf8:
        return sum(1 if c < "\x80" else 2 if c < "\u0800" else 3 if c < "\U00010000" else 4
                   for c in text)
    return len(text) + sum(1 for c in text if c > "\uffff")


class Positions:
    """Converts between `Location` (1-based, code points) and protocol positions of one text."""

    def __init__(self, text: str, encoding: str):
        self.lines = text.split("\n")
        self.encoding = encoding

    def to_client(self, line: int, column: int) -> types.Position:
        if not 1 <= line <= len(self.lines):
            return types.Position(max(line - 1, 0), 0)
        src = self.lines[line - 1]
        return types.Position(line - 1, _units(src[:max(column - 1, 0)], self.encoding))

    def from_client(self, pos: types.Position) -> tuple[int, int]:
        if pos.line >= len(self.lines):
            return pos.line + 1, 1
        src, units = self.lines[pos.line], 0
        for i, ch in enumerate(src):
            if units >= pos.character:
                return pos.line + 1, i + 1
            units += _units(ch, self.encoding)
        return pos.line + 1, len(src) + 1

    def range(self, loc: Location) -> types.Range:
        start = self.to_client(loc.line, loc.column)
        if loc.end_line is None or loc.end_column is None:
            src = self.lines[loc.line - 1] if 1 <= loc.line <= len(self.lines) else ""
            word = language.word_on_line(src, loc.line, loc.column)
            end_col = word[1].end_column if word and word[1].column == loc.column else None
            end = self.to_client(loc.line, (end_col or loc.column + 1))
        else:
            end = self.to_client(loc.end_line, loc.end_column)
        return types.Range(start, end)


# ---------------------------------------------------------------------------- the server


@dataclass
class Document:
    """What the server keeps per open document: the index of its last version that parsed
    (None before one did) and the names completion offers."""

    index: language.Index | None = None
    index_version: int | None = None
    symbols: dict[str, language.Symbol] = field(default_factory=dict)


class CraServer(LanguageServer):
    def __init__(self) -> None:
        super().__init__(NAME, VERSION, protocol_cls=CraProtocol)
        self.documents: dict[str, Document] = {}
        self.checks = Checks(self._check, self.publish)

    @staticmethod
    def _check(text: str, file: str) -> AsyncIterator[language.Diagnosed | language.Index]:
        return worker.parts("analyse", text, file)

    def positions(self, text: str) -> Positions:
        encoding = self.server_capabilities.position_encoding or types.PositionEncodingKind.Utf16
        return Positions(text, str(encoding))

    def text(self, uri: str) -> str | None:
        """The text of an open document; None for one the client has not opened (requests are
        answered with nothing rather than by reading the disk)."""
        doc = self.workspace.text_documents.get(urllib.parse.unquote(uri))
        return None if doc is None else doc.source

    def changed(self, uri: str, at_once: bool = False) -> None:
        """Schedule a check of the document's current version."""
        doc = self.workspace.get_text_document(uri)
        self.checks.changed(uri, doc.version, doc.source, uri_to_file(uri), at_once)

    def to_lsp(self, d: Diagnostic, uri: str, pos: Positions) -> types.Diagnostic:
        """One diagnostic; one located in another file is shown at the top of this one."""
        here = d.location.file == uri_to_file(uri)
        rng = pos.range(d.location) if here else types.Range(types.Position(0, 0),
                                                             types.Position(0, 0))
        message = d.message if here else f"{d.location}: {d.message}"
        related = [types.DiagnosticRelatedInformation(
            types.Location(file_to_uri(loc.file), pos.range(loc) if loc.file == d.location.file
                           and here else types.Range(types.Position(loc.line - 1, 0),
                                                     types.Position(loc.line - 1, 0))), msg)
                   for msg, loc in d.notes if loc is not None]
        return types.Diagnostic(rng, message, severity=_SEVERITY[d.severity], code=d.code or None,
                                source="cra", related_information=related or None)

    def publish(self, uri: str, version: int | None, text: str,
                part: language.Diagnosed | language.Index) -> None:
        """Keep what a check found: publish its diagnostics (positions in `text`, the version
        that was checked), then take its index."""
        doc = self.documents.setdefault(uri, Document())
        if isinstance(part, language.Index):  # an older check's may come after a newer one's
            if doc.index_version is None or version is None or version >= doc.index_version:
                doc.index, doc.index_version, doc.symbols = part, version, part.symbols
            return
        if not part.parsed and doc.index is None:  # never parsed: its declaration lines' names
            doc.symbols = part.scanned
        pos = self.positions(text)
        diags = [self.to_lsp(d, uri, pos) for d in part.diagnostics[:MAX_DIAGNOSTICS]]
        if len(part.diagnostics) > MAX_DIAGNOSTICS:
            diags.append(types.Diagnostic(
                types.Range(types.Position(0, 0), types.Position(0, 0)),
                f"... and {len(part.diagnostics) - MAX_DIAGNOSTICS} more diagnostics "
                f"(`cra check` lists them all)", severity=types.DiagnosticSeverity.Information,
                source="cra"))
        self.text_document_publish_diagnostics(types.PublishDiagnosticsParams(
            uri, diags, version=version))

    def symbol_at(self, uri: str, position: types.Position
                  ) -> tuple[language.Symbol | None, str | None]:
        """The declared name under the cursor (from the last spec that parsed), and the word."""
        text = self.text(uri)
        if text is None:
            return None, None
        line, col = self.positions(text).from_client(position)
        found = language.word_at(text, line, col)
        if found is None:
            return None, None
        doc = self.documents.get(uri)
        sym = doc.symbols.get(found[0]) if doc else None
        if sym is not None and not language.still_declared(text, sym):
            sym = None
        return sym, found[0]


def build_server() -> CraServer:
    """The server with every feature registered (each a thin wrapper over `language`)."""
    server = CraServer()

    @server.feature(types.TEXT_DOCUMENT_DID_OPEN)
    def did_open(params: types.DidOpenTextDocumentParams) -> None:
        server.changed(params.text_document.uri, at_once=True)

    @server.feature(types.TEXT_DOCUMENT_DID_CHANGE)
    def did_change(params: types.DidChangeTextDocumentParams) -> None:
        server.changed(params.text_document.uri)

    @server.feature(types.TEXT_DOCUMENT_DID_CLOSE)
    def did_close(params: types.DidCloseTextDocumentParams) -> None:
        server.checks.closed(params.text_document.uri)
        server.documents.pop(params.text_document.uri, None)
        server.text_document_publish_diagnostics(
            types.PublishDiagnosticsParams(params.text_document.uri, []))

    @server.feature(types.TEXT_DOCUMENT_HOVER)
    async def hover(params: types.HoverParams) -> types.Hover | None:
        await server.checks.indexed(params.text_document.uri)
        return _hover(server, params)

    @server.feature(types.TEXT_DOCUMENT_DEFINITION)
    async def definition(params: types.DefinitionParams) -> types.Location | None:
        await server.checks.indexed(params.text_document.uri)
        sym, _word = server.symbol_at(params.text_document.uri, params.position)
        text = server.text(params.text_document.uri)
        if sym is None or text is None:
            return None
        return types.Location(params.text_document.uri, server.positions(text).range(sym.loc))

    @server.feature(types.TEXT_DOCUMENT_COMPLETION)
    async def completion(params: types.CompletionParams) -> types.CompletionList:
        await server.checks.indexed(params.text_document.uri)
        return _completion(server, params)

    @server.feature(types.TEXT_DOCUMENT_FORMATTING)
    async def formatting(params: types.DocumentFormattingParams) -> list[types.TextEdit] | None:
        return await _formatting(server, params.text_document.uri)

    return server


def _hover(server: CraServer, params: types.HoverParams) -> types.Hover | None:
    uri = params.text_document.uri
    sym, word = server.symbol_at(uri, params.position)
    doc = server.documents.get(uri)
    text = server.text(uri)
    if word is None or doc is None or doc.index is None or text is None:
        return None
    if sym is None and word in doc.symbols:  # declared, but the declaration has moved
        return None
    value = language.hover(doc.index, text if sym is not None else "", word)
    if value is None:
        return None
    return types.Hover(types.MarkupContent(types.MarkupKind.Markdown, value))


def _completion(server: CraServer, params: types.CompletionParams) -> types.CompletionList:
    uri = params.text_document.uri
    text = server.text(uri)
    if text is None:
        return types.CompletionList(is_incomplete=False, items=[])
    line, col = server.positions(text).from_client(params.position)
    doc = server.documents.get(uri)
    items, more = language.bounded(language.completions(text, line, col,
                                                        doc.symbols if doc else {}),
                                   text, line, col)
    return types.CompletionList(is_incomplete=more, items=[
        types.CompletionItem(c.label, kind=_KIND[c.kind], detail=c.detail) for c in items])


async def _formatting(server: CraServer, uri: str) -> list[types.TextEdit] | None:
    """One edit replacing the whole document by `cra fmt`'s output; none when it is already
    formatted; a warning (and no edit) when it cannot be formatted.  The formatter runs in a
    child process: a cancelled request kills it."""
    text = server.text(uri)
    if text is None:
        return None
    version = server.workspace.get_text_document(uri).version
    new, problem = await worker.run("format", text, uri_to_file(uri))
    if server.text(uri) is None or server.workspace.get_text_document(uri).version != version:
        raise JsonRpcContentModified("the document changed while it was being formatted")
    if new is None:
        assert problem is not None
        server.window_show_message(types.ShowMessageParams(
            types.MessageType.Warning,
            f"cra fmt: {problem.location}: {problem.severity}: {problem.message}"))
        return None
    if new == text:
        return []
    end = types.Position(text.count("\n") + 1, 0)
    return [types.TextEdit(types.Range(types.Position(0, 0), end), new)]


def _private_stdio() -> tuple[BinaryIO, BinaryIO]:
    """The editor's channel on descriptors of its own, standard input and output pointed at
    /dev/null and standard error: children (and any stray print) cannot touch the channel."""
    stdin, stdout = os.fdopen(os.dup(0), "rb"), os.fdopen(os.dup(1), "wb")
    devnull = os.open(os.devnull, os.O_RDONLY)
    os.dup2(devnull, 0)
    os.close(devnull)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    return stdin, stdout


def serve() -> None:
    """Run the server on standard input and output until the client says exit."""
    stdin, stdout = _private_stdio()
    build_server().start_io(stdin, stdout)
