"""`cra lsp` on big documents, over a raw JSON-RPC connection: a burst of keystrokes is checked
once (its last version) and holds no request on another document; a cancelled format answers at
once; hovers, completions and diagnostics are bounded.  Order, not wall-clock time, is asserted
where it can be (a shared CI host is slow by unknown amounts)."""

from __future__ import annotations

import pytest

pytest.importorskip("pygls")

from cra_lang.lsp.language import MAX_COMPLETIONS, MAX_LINE, MAX_RULES_SHOWN
from cra_lang.lsp.server import MAX_DIAGNOSTICS
from tests.lsp.rpc import ROOT, Server, position, uri

REQUEST_CANCELLED = -32800
CONTENT_MODIFIED = -32801
SMALL = (ROOT / "specs/letterworld/anbcn.cra").read_text()


def chain(n: int) -> str:
    """n states in a chain (two rules each), and a last line naming an unknown state `x`."""
    lines = ["propositions a, b exclusive", "counters k",
             "states " + ", ".join(f"u{i}" for i in range(n)), "start u0", "accept done"]
    for i in range(n):
        lines += [f"u{i} -> {f'u{i + 1}' if i + 1 < n else 'done'} on a do k += 1",
                  f"u{i} -> u{i} otherwise"]
    return "\n".join([*lines, "u0 -> x on b"]) + "\n"


def _hover(server: Server, doc: str, pos: dict[str, int]) -> int:
    return server.start_request("textDocument/hover", {"textDocument": {"uri": doc},
                                                       "position": pos})


@pytest.mark.slow
def test_a_burst_is_checked_once_and_holds_no_other_request(server: Server):
    small, big = uri("burst_small.cra"), uri("burst_big.cra")
    server.open(small, SMALL)
    text = chain(5000)
    server.open(big, text)
    last = text.count("\n") - 1
    for v in range(2, 12):  # ten keystrokes at once: x -> x2345678901
        at = {"line": last, "character": len("u0 -> x") + v - 2}
        server.notify("textDocument/didChange", {
            "textDocument": {"uri": big, "version": v},
            "contentChanges": [{"range": {"start": at, "end": at}, "text": str(v % 10)}]})
    hover = _hover(server, small, position(SMALL, "u1 -> done"))
    t_hover, answer = server.answer(hover)
    assert answer["result"]["contents"]["value"].startswith("**state** `u1`")
    t_diag, diag = server.diagnostics(big, timeout=60)
    assert t_hover < t_diag  # the hover did not wait for the big document's check
    assert diag["params"]["version"] == 11  # only the last version was checked
    assert any("'x2345678901'" in d["message"] for d in diag["params"]["diagnostics"])
    with pytest.raises(TimeoutError):
        server.diagnostics(big, timeout=1.0)


@pytest.mark.slow
def test_a_cancelled_format_answers_at_once(server: Server):
    big, small = uri("cancel_big.cra"), uri("cancel_small.cra")
    server.open(big, chain(5000))  # formatting it takes seconds
    fmt = server.start_request("textDocument/formatting", {
        "textDocument": {"uri": big}, "options": {"tabSize": 4, "insertSpaces": True}})
    hover = _hover(server, big, {"line": 6, "character": 0})
    t_hover, _ = server.answer(hover)  # format does not hold the loop either
    server.notify("$/cancelRequest", {"id": fmt})
    t_fmt, answer = server.answer(fmt, timeout=60)
    assert answer["error"]["code"] == REQUEST_CANCELLED
    assert t_fmt - t_hover < 2.0  # formatting 5,000 states takes several seconds
    server.open(small, "machine  m\nstates s0 start s0 accept done\ns0->done on true\n")
    again = server.request("textDocument/formatting", {
        "textDocument": {"uri": small}, "options": {"tabSize": 4, "insertSpaces": True}})
    assert again["result"][0]["newText"].startswith("machine m\n")


@pytest.mark.slow
def test_a_format_outrun_by_an_edit_says_so(server: Server):
    big = uri("modified_big.cra")
    text = chain(3000)
    server.open(big, text)
    fmt = server.start_request("textDocument/formatting", {
        "textDocument": {"uri": big}, "options": {"tabSize": 4, "insertSpaces": True}})
    server.notify("textDocument/didChange", {"textDocument": {"uri": big, "version": 2},
                                             "contentChanges": [{"text": text + "# more\n"}]})
    answer = server.answer(fmt, timeout=60)[1]
    assert answer["error"]["code"] == CONTENT_MODIFIED  # its edit would undo the change


def test_hover_is_bounded(server: Server):
    text = chain(2000).replace("u1007 -> u1007 otherwise\n", "".join(
        "u1007 -> u1007 on b and k == 0\n" for _ in range(100)) + "u1007 -> u1007 otherwise\n")
    doc = uri("hover_big.cra")
    server.open(doc, text)
    got = server.request("textDocument/hover", {
        "textDocument": {"uri": doc}, "position": position(text, "u1007 -> u1008")})
    value = got["result"]["contents"]["value"]
    assert len(value) < (MAX_RULES_SHOWN + 10) * (MAX_LINE + 5)
    assert f"rules ({102}):" in value and f"# ... and {102 - MAX_RULES_SHOWN} more" in value
    decl = value.split("```cra\n")[1].split("\n")[0]
    assert decl.startswith("...") and decl.endswith("...") and ", u1007, " in decl


def test_completion_is_bounded(server: Server):
    text = chain(2000) + "u5 -> \n"
    doc = uri("complete_big.cra")
    server.open(doc, text)
    line = text.count("\n") - 1

    def complete(typed: str) -> dict:
        server.notify("textDocument/didChange", {
            "textDocument": {"uri": doc, "version": 2 + len(typed)},
            "contentChanges": [{"text": text.replace("u5 -> \n", f"u5 -> {typed}\n")}]})
        return server.request("textDocument/completion", {
            "textDocument": {"uri": doc},
            "position": {"line": line, "character": len("u5 -> ") + len(typed)}})["result"]

    everything = complete("")
    assert everything["isIncomplete"] and len(everything["items"]) == MAX_COMPLETIONS
    narrowed = complete("u199")
    assert {i["label"] for i in narrowed["items"]} == {"u199"} | {f"u199{d}" for d in range(10)}
    assert not narrowed["isIncomplete"]


def test_diagnostics_are_bounded(server: Server):
    n = MAX_DIAGNOSTICS + 200  # every state incomplete (and unreachable): 2n + 1 diagnostics
    text = "propositions a\nstates s0, " + ", ".join(f"u{i}" for i in range(n)) + \
           "\nstart s0\naccept done\ns0 -> done on true\n"
    got = server.open(uri("many_diagnostics.cra"), text)["params"]["diagnostics"]
    assert len(got) == MAX_DIAGNOSTICS + 1
    assert got[-1]["message"] == (f"... and {2 * n + 1 - MAX_DIAGNOSTICS} more diagnostics "
                                  "(`cra check` lists them all)")
