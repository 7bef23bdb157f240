"""The view as HTML: the widget (drawing, stepper, sizes) and the self-contained page around it.

Everything the page needs is inside it: the SVG drawing, the machine's tables as JSON, the
stylesheet and the script (package data, `static/`), so it works offline and from `file://`.
The same widget is what a notebook shows.  What the widget shows before its script runs (the
state, counters and reward after the initial trace, the marked state and rule) is written
here in the script's own words and number format, so the page reads the same with or without
it.  Text from the machine (names, guards, reward terms, the file name) is escaped for HTML,
and the JSON is made safe inside a <script> element (no '<', '>' or '&' survive), so a name
such as `</script><script>alert(1)` is shown, never run.  The page also carries a Content
Security Policy that lets only its own script and stylesheet run (by hash) and fetch nothing.
"""

from __future__ import annotations

import base64
import hashlib
import json
from collections.abc import Sequence
from decimal import Decimal
from html import escape
from importlib import resources
from typing import Any

from cra_lang.machine.machine import KIND_ACCEPT, KIND_REJECT, Machine
from cra_lang.machine.trace import Step, run_trace
from cra_lang.view.drawing import draw
from cra_lang.view.sizes import Sizes, plot_svg, table_html
from cra_lang.view.tables import tables

VERSION = "0.1.0"


def static(name: str) -> str:
    """A file of `cra_lang/view/static/` (package data)."""
    return resources.files("cra_lang.view").joinpath("static", name).read_text(encoding="utf-8")


def script_json(data: Any) -> str:
    """JSON that can sit inside <script type="application/json">: '<', '>' and '&' are written
    as \\u escapes (valid inside JSON strings, the only place they can occur), so no
    `</script>` or `<!--` can end or change the element; non-ASCII is escaped too."""
    text = json.dumps(data, ensure_ascii=True, allow_nan=False, separators=(",", ":"))
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def js_number(x: float) -> str:
    """`String(x)` of JavaScript for a double (the same shortest digits as Python's repr, laid
    out by ECMAScript's Number::toString rules), so Python and the page print alike."""
    if x != x:
        return "NaN"
    if x in (float("inf"), float("-inf")):
        return "Infinity" if x > 0 else "-Infinity"
    if x == 0:
        return "0"
    if x < 0:
        return "-" + js_number(-x)
    _sign, digits, exp = Decimal(repr(x)).normalize().as_tuple()
    assert isinstance(exp, int)
    ds = "".join(map(str, digits))
    k, n = len(ds), exp + len(ds)
    if k <= n <= 21:
        return ds + "0" * (n - k)
    if 0 < n <= 21:
        return ds[:n] + "." + ds[n:]
    if -6 < n <= 0:
        return "0." + "0" * (-n) + ds
    e = n - 1
    mant = ds[0] + ("." + ds[1:] if k > 1 else "")
    return f"{mant}e{'+' if e >= 0 else '-'}{abs(e)}"


# ------------------------------------------------------------------------ the stepper's words
def counters_text(m: Machine, counters: Sequence[int]) -> str:
    if not m.num_counters:
        return "none"
    return ", ".join(f"{n}={c}" for n, c in zip(m.counters, counters, strict=True))


def kind_text(kind: str) -> str:
    return {KIND_ACCEPT: " (accepting)", KIND_REJECT: " (rejecting)"}.get(kind, "")


def totals(m: Machine, steps: Sequence[Step]) -> tuple[float, list[tuple[str, int]]]:
    """The constant rewards summed in step order, and each feature term with its count."""
    total, terms = 0.0, {}
    for s in steps:
        if s.reward is not None:
            total += s.reward
        else:
            text = m.rewards[s.reward_id].text
            terms[text] = terms.get(text, 0) + 1
    return total, list(terms.items())


def total_text(total: float, terms: list[tuple[str, int]]) -> str:
    return js_number(total) + "".join(f" + {n} × [{t}]" for t, n in terms)


def verdict(m: Machine, state: int, total: float, terms: list[tuple[str, int]]) -> str:
    kind = m.kinds[state]
    if kind == KIND_ACCEPT:
        return "done: accepting terminal (success)"
    if kind == KIND_REJECT:
        return "done: rejecting terminal (fail)"
    if not m.continuing:
        return "running"
    if terms:
        return "running (continuing task: success depends on the feature terms)"
    bar = "> 0" if m.success_return is None else f">= {js_number(m.success_return)}"
    ok = bool(m.succeeded(None, total))
    return (f"running (continuing task, success when the return {bar}: "
            f"{'success' if ok else 'no success yet'})")


# ------------------------------------------------------------------------ the widget
def widget(m: Machine, trace: Sequence[int] = (), sizes: Sizes | None = None,
           sizes_note: str | None = None) -> str:
    """The view's root element: drawing, stepper (after `trace`, label indices) and, given,
    the sizes plot; its script and stylesheet are not included (see `page`, `fragment`)."""
    steps, left = run_trace(m, list(trace), feature_terms=True)
    trace = [s.label for s in steps]
    state = steps[-1].state if steps else m.start
    counters = steps[-1].counters if steps else m.initial()[1]
    last_rule = steps[-1].rule if steps else None
    drawing = draw(m, current=state, taken=last_rule)
    data = tables(m, drawing.edge_of_rule())
    data["trace"] = trace
    total, terms = totals(m, steps)
    tokens = " ".join(m.alphabet.format(s.label) for s in steps)
    note = (f"a terminal state was reached at step {len(steps)}; {left} remaining token(s) "
            f"ignored" if left else "")
    out = ['<div class="cra-view" data-cra-view="1">',
           f'<script type="application/json" class="cra-data">{script_json(data)}</script>',
           f'<div class="cra-drawing-wrap">{drawing.svg}</div>',
           '<div class="cra-stepper">',
           '<div class="cra-props" role="group" aria-label="step with a label"></div>',
           '<form class="cra-trace-form" autocomplete="off">',
           f'<input class="cra-trace" type="text" aria-label="trace" spellcheck="false" '
           f'placeholder="a trace, as cra simulate --trace reads it: - or propositions joined '
           f'by +" value="{escape(tokens)}">',
           '<button type="submit" class="cra-run">run trace</button>',
           '<button type="button" class="cra-back">back</button>',
           '<button type="button" class="cra-reset">reset</button></form>',
           f'<div class="cra-status" aria-live="polite"><b>step</b> <span class="cra-step-n">'
           f'{len(steps)}</span> · <b>state</b> <span class="cra-cur-state">'
           f'{escape(m.states[state])}</span><span class="cra-cur-kind">'
           f'{kind_text(m.kinds[state])}</span> · <b>counters</b> <span class="cra-cur-counters">'
           f'{escape(counters_text(m, counters))}</span> · <b>reward so far</b> '
           f'<span class="cra-total">{escape(total_text(total, terms))}</span> · '
           f'<span class="cra-verdict" data-kind="{escape(m.kinds[state])}">'
           f'{escape(verdict(m, state, total, terms))}</span></div>',
           f'<div class="cra-message">{escape(note)}</div>',
           '<div class="cra-history-wrap"><table class="cra-history"><thead><tr><th>step</th>'
           '<th>label</th><th>state</th><th>counters</th><th>reward</th></tr></thead><tbody>',
           _history(m, steps), "</tbody></table></div></div>"]
    if sizes is not None or sizes_note:
        out.append(_sizes_section(sizes, sizes_note))
    out.append("</div>")
    return "\n".join(out)


def _history(m: Machine, steps: Sequence[Step]) -> str:
    u0, c0 = m.initial()
    rows = [("0", "", m.states[u0], counters_text(m, c0), "")]
    for i, s in enumerate(steps, 1):
        rew = m.rewards[s.reward_id].text if s.reward is None else js_number(s.reward)
        rows.append((str(i), m.alphabet.format(s.label), m.states[s.state],
                     counters_text(m, s.counters), rew))
    return "".join("<tr>" + "".join(f"<td>{escape(c)}</td>" for c in row) + "</tr>"
                   for row in rows)


def _sizes_section(sizes: Sizes | None, note: str | None) -> str:
    parts = ['<div class="cra-sizes-wrap"><h2>Sizes per horizon (cra analyze)</h2>']
    if sizes is not None:
        parts.append(f'<div class="cra-sizes">{plot_svg(sizes)}{table_html(sizes)}</div>')
        if sizes.note:
            parts.append(f'<p class="cra-note">{escape(sizes.note)}</p>')
    if note:
        parts.append(f'<p class="cra-note">{escape(note)}</p>')
    parts.append("</div>")
    return "".join(parts)


def fragment(m: Machine, trace: Sequence[int] = ()) -> str:
    """The widget with its stylesheet and script, for a notebook's HTML output (the script
    initialises every widget not yet initialised, so several outputs coexist)."""
    return (f"<style>{static('view.css')}</style>\n{widget(m, trace)}\n"
            f"<script>{static('view.js')}</script>")


def _sha256(text: str) -> str:
    return base64.b64encode(hashlib.sha256(text.encode("utf-8")).digest()).decode("ascii")


def page(m: Machine, source: str, trace: Sequence[int] = (), sizes: Sizes | None = None,
         sizes_note: str | None = None) -> str:
    """The self-contained HTML document of `cra view` for machine `m` read from `source`."""
    css, js = static("view.css"), static("view.js")
    csp = (f"default-src 'none'; style-src 'sha256-{_sha256(css)}'; "
           f"script-src 'sha256-{_sha256(js)}'; img-src data:; base-uri 'none'; "
           f"form-action 'none'")
    facts = [f"{len(m.states)} states", f"{len(m.rules)} rules",
             "propositions " + (", ".join(m.propositions) or "none")
             + (" (exclusive)" if m.alphabet.exclusive else ""),
             "counters " + (", ".join(f"{c} = {int(v)}" for c, v in
                                      zip(m.counters, m.initial_counters, strict=True))
                            or "none")]
    if m.horizon is not None:
        facts.append(f"horizon {m.horizon}")
    if m.params:
        facts.append("params " + ", ".join(f"{k} = {v}" for k, v in m.params.items()))
    if m.continuing:
        facts.append("continuing task")
    return "\n".join([
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f'<meta http-equiv="Content-Security-Policy" content="{csp}">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(m.name)} · cra view</title>",
        f"<style>{css}</style></head>",
        '<body class="cra-page">',
        f'<header><h1 class="cra-name">{escape(m.name)}</h1>',
        f'<p class="cra-facts">{escape(" · ".join(facts))}</p>',
        f'<p class="cra-note">from <code class="cra-source">{escape(source)}</code>; click a '
        f"label or type a trace to step the compiled machine (what <code>cra simulate</code> "
        f"does); the state reached is yellow, the transition just taken orange.</p></header>",
        f"<main>{widget(m, trace, sizes, sizes_note)}</main>",
        f'<footer class="cra-note">made by cra view (cra-lang {VERSION})</footer>',
        f"<script>{js}</script>",
        "</body></html>",
        "",
    ])
