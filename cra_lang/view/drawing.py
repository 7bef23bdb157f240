"""A machine drawn as SVG: states, the start arrow, and every rule on its edge.

The drawing is static SVG, made here in Python, so that it shows wherever HTML or SVG does
(a notebook rendered without its scripts, a README); the page's script only adds classes to
highlight what a step did.  Rules between the same two states share one edge and one label,
one line per rule (`data-rule`), so the stepper can mark the rule that fired.  Text is set in
a monospace font, whose advance (0.6 em) sizes the boxes without measuring text.  Every piece
of text from the machine is escaped.
"""

from __future__ import annotations

import re
import textwrap
from dataclasses import dataclass
from html import escape

from cra_lang.emit.dot import rule_parts
from cra_lang.machine.machine import KIND_ACCEPT, KIND_REJECT, Machine
from cra_lang.view.layout import Edge, Graph, Layout, Size, layout

NODE_FONT = 14.0
LABEL_FONT = 12.0
ADVANCE = 0.6  # em: the advance of a monospace glyph
LINE = 15.0  # label line height
WRAP = 32  # characters per label line (wider labels make a wide drawing wider)
NODE_H = 40.0
DOUBLE = 4.0  # the gap of the accepting and rejecting states' double outline
MAX_DRAWN_STATES = 200
"""Beyond this a drawing is no longer readable (anbcn's emulating RM at H = 60, 182 states, is
26,000 px wide and takes 4.5 s to lay out; the sweeps grow with the square of the edges)."""

FONT = "ui-monospace, 'DejaVu Sans Mono', Menlo, Consolas, monospace"
COLORS = {"normal": "#ffffff", KIND_ACCEPT: "#c8f7c5", KIND_REJECT: "#f7c5c5"}


class TooLargeToDraw(ValueError):
    """The machine has more states than a drawing can show."""


@dataclass(frozen=True)
class Group:
    """The rules between one ordered pair of states: one edge of the drawing."""

    source: int
    target: int
    rules: tuple[int, ...]

    @property
    def loop(self) -> bool:
        return self.source == self.target


@dataclass(frozen=True)
class Drawing:
    svg: str
    groups: tuple[Group, ...]  # `data-edge` k of the SVG is groups[k]
    width: float
    height: float

    def edge_of_rule(self) -> list[int]:
        """For each rule of the machine, the index of the group (edge) it is drawn on."""
        out: dict[int, int] = {}
        for k, grp in enumerate(self.groups):
            for r in grp.rules:
                out[r] = k
        return [out[r] for r in sorted(out)]


def groups(m: Machine) -> tuple[Group, ...]:
    """Rules grouped by (source, target), in the order their first rule appears."""
    by_pair: dict[tuple[int, int], list[int]] = {}
    for i, r in enumerate(m.rules):
        by_pair.setdefault((r.source, r.target), []).append(i)
    return tuple(Group(s, t, tuple(rs)) for (s, t), rs in by_pair.items())


# ------------------------------------------------------------------------ text
Fragment = tuple[str, str]  # (text, css class: g guard, u updates, r reward, s separator)


NBSP = "\u00a0"  # textwrap does not break there
COMPARISON = re.compile(r" (==|!=|<=|>=|<|>|\+=|-=|=) ")


def _wrap(text: str) -> list[str]:
    """Lines of at most WRAP characters, never breaking a comparison (`coffees == 0`)."""
    glued = COMPARISON.sub(lambda mt: f"{NBSP}{mt.group(1)}{NBSP}", text)
    lines = textwrap.wrap(glued, WRAP, subsequent_indent="  ", break_long_words=False,
                          break_on_hyphens=False) or [glued]
    return [line.replace(NBSP, " ") for line in lines]


def rule_lines(m: Machine, rule: int) -> list[list[Fragment]]:
    """A rule's label as lines of styled fragments: guard / updates / reward, wrapped."""
    guard, updates, reward = rule_parts(m, m.rules[rule])
    lines: list[list[Fragment]] = []
    wrapped = _wrap(guard)
    lines += [[(t, "g")] for t in wrapped]
    for text, cls in ((updates, "u"), (reward, "r")):
        if not text:
            continue
        if sum(len(t) for t, _ in lines[-1]) + 3 + len(text) <= WRAP:
            lines[-1] += [(" / ", "s"), (text, cls)]
        else:
            lines.append([("/ ", "s"), (text, cls)])
    return lines


def label_size(blocks: list[list[list[Fragment]]]) -> Size:
    chars = max(sum(len(t) for t, _ in line) for block in blocks for line in block)
    n = sum(len(block) for block in blocks)
    return Size(chars * LABEL_FONT * ADVANCE + 6, n * LINE + 2)


def node_size(name: str, kind: str = "normal") -> Size:
    """The outer outline's box: a circle for a short name, else an ellipse around it; the
    terminals' double outline adds DOUBLE all round (edges end on the outer outline)."""
    w = len(name) * NODE_FONT * ADVANCE
    pad = 2 * DOUBLE if kind in (KIND_ACCEPT, KIND_REJECT) else 0.0
    if w <= NODE_H - 14:
        return Size(NODE_H + pad, NODE_H + pad)
    return Size(w + 26 + pad, NODE_H + pad)


def _f(x: float) -> str:
    return f"{x:.1f}".rstrip("0").rstrip(".")


# ------------------------------------------------------------------------ drawing
@dataclass(frozen=True)
class MachineGraph:
    """The graph the layout places: one edge per group of rules, self-loops per state."""

    graph: Graph
    groups: tuple[Group, ...]
    blocks: dict[int, list[list[list[Fragment]]]]  # group -> its rules' label lines
    edge_groups: tuple[int, ...]  # graph edge i is group edge_groups[i]
    loop_groups: dict[int, int]  # state -> its self-loop's group


def machine_graph(m: Machine) -> MachineGraph:
    grps = groups(m)
    blocks = {k: [rule_lines(m, r) for r in g.rules] for k, g in enumerate(grps)}
    edge_groups = tuple(k for k, g in enumerate(grps) if not g.loop)
    loops: list[Size | None] = [None] * m.num_states
    loop_groups: dict[int, int] = {}
    for k, g in enumerate(grps):
        if g.loop:
            loops[g.source] = label_size(blocks[k])
            loop_groups[g.source] = k
    graph = Graph(tuple(node_size(s, k) for s, k in zip(m.states, m.kinds, strict=True)),
                  tuple(Edge(grps[k].source, grps[k].target, label_size(blocks[k]))
                        for k in edge_groups), tuple(loops), m.start)
    return MachineGraph(graph, grps, blocks, edge_groups, loop_groups)


def check_drawable(m: Machine) -> None:
    """TooLargeToDraw, in words, for a machine with more than MAX_DRAWN_STATES states."""
    if m.num_states > MAX_DRAWN_STATES:
        raise TooLargeToDraw(f"'{m.name}' has {m.num_states:,} states; a drawing shows at "
                             f"most {MAX_DRAWN_STATES} (cra compile --emit dot | dot -Tsvg "
                             f"draws larger ones)")


def draw(m: Machine, current: int | None = None, taken: int | None = None) -> Drawing:
    """The SVG drawing of `m` (TooLargeToDraw past MAX_DRAWN_STATES states), with state
    `current` and rule `taken` marked as the stepper marks them."""
    check_drawable(m)
    mg = machine_graph(m)
    lay = layout(mg.graph)
    labels: dict[int, tuple[float, float]] = {}
    paths: dict[int, str] = {}
    for k, route in zip(mg.edge_groups, lay.edges, strict=True):
        paths[k], labels[k] = route.d, route.label
    for v, k in mg.loop_groups.items():
        route = lay.loops[v]
        assert route is not None
        paths[k], labels[k] = route.d, route.label
    svg = _svg(m, mg.groups, mg.blocks, lay, paths, labels, current, taken)
    return Drawing(svg, mg.groups, lay.width, lay.height)


def _svg(m: Machine, grps: tuple[Group, ...], blocks: dict[int, list[list[list[Fragment]]]],
         lay: Layout, paths: dict[int, str], labels: dict[int, tuple[float, float]],
         current: int | None, taken: int | None) -> str:
    hot = -1 if taken is None or taken < 0 else next(k for k, g in enumerate(grps)
                                                     if taken in g.rules)
    w, h = _f(lay.width), _f(lay.height)
    title = escape(f"{m.name}: {m.num_states} states, {len(m.rules)} rules")
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" class="cra-drawing" viewBox="0 0 {w} {h}" '
           f'width="{w}" height="{h}" role="img" font-family="{escape(FONT)}">',
           f"<title>{title}</title>",
           "<defs>",
           '<marker id="cra-arrow" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="10" '
           'markerHeight="10" markerUnits="userSpaceOnUse" orient="auto-start-reverse">'
           '<path d="M0,0 L10,5 L0,10 z" fill="#444"/></marker>',
           '<marker id="cra-arrow-hi" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="12" '
           'markerHeight="12" markerUnits="userSpaceOnUse" orient="auto-start-reverse">'
           '<path d="M0,0 L10,5 L0,10 z" fill="#e8590c"/></marker>',
           "</defs>",
           f'<path class="cra-start" d="{lay.start}" fill="none" stroke="#444" '
           f'stroke-width="1.4" marker-end="url(#cra-arrow)"/>',
           '<g class="cra-edges">']
    for k, g in enumerate(grps):
        tip = escape(f"{m.states[g.source]} -> {m.states[g.target]}")
        cls = "cra-edge" + (" cra-loop" if g.loop else "") + (" cra-taken" if k == hot else "")
        out.append(f'<path class="{cls}" data-edge="{k}" '
                   f'd="{paths[k]}" fill="none" stroke="#444" stroke-width="1.4" '
                   f'marker-end="url(#cra-arrow)"><title>{tip}</title></path>')
    out.append("</g>")
    out.append(f'<g class="cra-labels" font-size="{_f(LABEL_FONT)}">')
    for k, g in enumerate(grps):
        x, y = labels[k]
        cls = "cra-label" + (" cra-taken" if k == hot else "")
        out.append(f'<g class="{cls}" data-edge="{k}" transform="translate({_f(x)},{_f(y)})">')
        row = 0
        for r, lines in zip(g.rules, blocks[k], strict=True):
            width = max(sum(len(t) for t, _ in line) for line in lines)
            bw = width * LABEL_FONT * ADVANCE + 6
            cls = "cra-rule" + (" cra-taken" if r == taken else "")
            out.append(f'<g class="{cls}" data-rule="{r}"><rect x="0" y="{_f(row * LINE)}" '
                       f'width="{_f(bw)}" height="{_f(len(lines) * LINE + 1)}" rx="3" '
                       f'fill="none"/>')
            line_text = [f"line {m.rules[r].line}"] if m.rules[r].line else []
            out.append(f"<title>{escape(', '.join(['rule ' + str(r), *line_text]))}</title>")
            for line in lines:
                row += 1
                spans = "".join(f'<tspan class="cra-{cls}"{_tspan_color(cls)}>{escape(t)}'
                                f"</tspan>" for t, cls in line)
                out.append(f'<text x="3" y="{_f(row * LINE - 3.5)}" xml:space="preserve">'
                           f"{spans}</text>")
            out.append("</g>")
        out.append("</g>")
    out.append("</g>")
    out.append(f'<g class="cra-states" font-size="{_f(NODE_FONT)}">')
    for i, (name, kind) in enumerate(zip(m.states, m.kinds, strict=True)):
        x, y = lay.nodes[i]
        size = node_size(name, kind)
        out.append(_state(i, name, kind, x, y, size, i == m.start, i == current))
    out.append("</g>")
    out.append("</svg>")
    return "\n".join(out)


def _tspan_color(cls: str) -> str:
    return {"u": ' fill="#1864ab"', "r": ' fill="#2b8a3e" font-weight="bold"',
            "s": ' fill="#868e96"'}.get(cls, ' fill="#212529"')


def _state(i: int, name: str, kind: str, x: float, y: float, size: Size, start: bool,
           current: bool) -> str:
    double = kind in (KIND_ACCEPT, KIND_REJECT)
    rx, ry = size.w / 2 - (DOUBLE if double else 0), size.h / 2 - (DOUBLE if double else 0)
    fill = COLORS.get(kind, "#ffffff")
    role = {KIND_ACCEPT: "accepting", KIND_REJECT: "rejecting"}.get(kind, "")
    tip = ", ".join(t for t in (name, "start" if start else "", role) if t)
    cls = (f"cra-state cra-{kind}" + (" cra-initial" if start else "")
           + (" cra-current" if current else ""))
    parts = [f'<g class="{cls}" data-state="{i}"><title>{escape(tip)}</title>']
    stroke = 'stroke="#343a40" stroke-width="1.5"'
    if kind == KIND_REJECT:
        for d, f in ((DOUBLE, "none"), (0.0, fill)):
            parts.append(f'<polygon class="cra-shape" points="{_octagon(x, y, rx + d, ry + d)}" '
                         f'fill="{f}" {stroke}/>')
    else:
        if kind == KIND_ACCEPT:
            parts.append(f'<ellipse cx="{_f(x)}" cy="{_f(y)}" rx="{_f(rx + DOUBLE)}" '
                         f'ry="{_f(ry + DOUBLE)}" fill="none" {stroke}/>')
        parts.append(f'<ellipse class="cra-shape" cx="{_f(x)}" cy="{_f(y)}" rx="{_f(rx)}" '
                     f'ry="{_f(ry)}" fill="{fill}" {stroke}/>')
    parts.append(f'<text x="{_f(x)}" y="{_f(y)}" text-anchor="middle" dy="0.35em" '
                 f'fill="#212529">{escape(name)}</text></g>')
    return "".join(parts)


def _octagon(x: float, y: float, rx: float, ry: float) -> str:
    c = min(rx, ry) * 0.42
    pts = [(x - rx + c, y - ry), (x + rx - c, y - ry), (x + rx, y - ry + c), (x + rx, y + ry - c),
           (x + rx - c, y + ry), (x - rx + c, y + ry), (x - rx, y + ry - c), (x - rx, y - ry + c)]
    return " ".join(f"{_f(a)},{_f(b)}" for a, b in pts)
