"""A layered (Sugiyama) layout of a small labelled digraph, drawn left to right.

An automaton reads best as a flow from its start state to its terminals, with each edge's label
beside it.  The steps are the classic ones, as in Graphviz's `dot`:

1. cycles are broken by a depth-first search from the root (its back edges are reversed);
2. ranks are longest paths from the sources;
3. ranks are doubled and each edge's label becomes a node of the layer between its ends
   (Graphviz's trick: labels then take part in ordering and spacing like nodes); an edge that
   spans more layers gets a thin dummy node in each;
4. each layer is ordered by barycentre sweeps, keeping the order with the fewest crossings;
5. vertical positions: each node moves toward its neighbours' mean, then the layer is projected
   back onto its order and spacing constraints (a weighted isotonic regression, exact), repeated;
6. routes run horizontally through every layer (an edge's label sits on its line) and as
   horizontal-tangent cubics through the gaps, so lines meet only in the gaps.

Nodes are ellipses of the given size (rx = w/2, ry = h/2); a self-loop sits on top of its node
with its label above it.  Pure Python, no Graphviz: the graphs are automata of a few to a few
hundred states.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from dataclasses import dataclass, field

Point = tuple[float, float]

GAP_X = 34.0  # between the extents of neighbouring layers
GAP_NODES = 22.0  # vertical gap between two states of a layer
GAP_THIN = 10.0  # vertical gap where a label or an edge lane is involved
LANE = 4.0  # half-height of an edge lane (a dummy node)
LABEL_LIFT = 4.0  # gap between a label's text and the line it sits on
LOOP_RISE = 30.0  # height of a self-loop above its node
PORT_STEP = 9.0  # vertical distance between edge ends on one side of a node
MARGIN = 14.0
START_ARROW = 28.0  # length of the arrow into the root
SWEEPS = 24
POSITION_ROUNDS = 40


@dataclass(frozen=True)
class Size:
    w: float
    h: float


@dataclass(frozen=True)
class Edge:
    source: int
    target: int  # != source; self-loops are `Graph.loops`
    label: Size


@dataclass(frozen=True)
class Graph:
    nodes: tuple[Size, ...]
    edges: tuple[Edge, ...]
    loops: tuple[Size | None, ...]  # per node: its self-loop's label, or None
    root: int = 0


@dataclass(frozen=True)
class Route:
    """An edge drawn: its SVG path (ending at the target's boundary) and its label's top-left."""

    d: str
    label: Point


@dataclass(frozen=True)
class Layout:
    width: float
    height: float
    nodes: tuple[Point, ...]  # centres
    edges: tuple[Route, ...]  # in `Graph.edges` order
    loops: tuple[Route | None, ...]  # per node
    start: str  # the path of the arrow into the root


@dataclass
class _Item:
    """A node of the layered graph: a real node, an edge's label, or a lane of a long edge."""

    layer: int
    top: float  # extent above the anchor (the node's centre, the line an edge runs on)
    bottom: float
    width: float
    weight: float
    node: int = -1  # the real node, or -1
    y: float = 0.0


@dataclass
class _Chain:
    """One edge through the layers: its items in layer order (from the lower rank)."""

    edge: int
    items: list[int]
    reversed: bool
    label_item: int
    ports: dict[int, float] = field(default_factory=dict)  # item index -> port y offset


def layout(g: Graph) -> Layout:
    """Positions and routes for `g` (deterministic: the same graph gives the same drawing)."""
    reversed_edges = _back_edges(g)
    rank = _ranks(g, reversed_edges)
    items, chains = _layers(g, rank, reversed_edges)
    layers = _order(items, chains, g, rank)
    _place_y(items, chains, layers)
    xs = _place_x(items, layers)
    return _routes(g, items, chains, layers, xs)


# ------------------------------------------------------------------------ ranks
def _back_edges(g: Graph) -> set[int]:
    """Edges that close a cycle in a depth-first search from the root, then from the others."""
    out: list[list[int]] = [[] for _ in g.nodes]
    for i, e in enumerate(g.edges):
        out[e.source].append(i)
    state = [0] * len(g.nodes)  # 0 new, 1 on the stack, 2 done
    back: set[int] = set()
    roots = [g.root] + [v for v in range(len(g.nodes)) if v != g.root]
    for r in roots:
        if state[r]:
            continue
        state[r] = 1
        stack = [(r, iter(out[r]))]
        while stack:
            v, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[v] = 2
                stack.pop()
                continue
            w = g.edges[nxt].target
            if state[w] == 1:
                back.add(nxt)
            elif state[w] == 0:
                state[w] = 1
                stack.append((w, iter(out[w])))
    return back


def _ranks(g: Graph, back: set[int]) -> list[int]:
    """Longest-path ranks of the acyclic graph (back edges reversed); the root at rank 0."""
    n = len(g.nodes)
    succ: list[list[int]] = [[] for _ in range(n)]
    indeg = [0] * n
    for i, e in enumerate(g.edges):
        a, b = (e.target, e.source) if i in back else (e.source, e.target)
        succ[a].append(b)
        indeg[b] += 1
    rank = [0] * n
    queue = deque(v for v in range(n) if indeg[v] == 0)
    while queue:
        v = queue.popleft()
        for w in succ[v]:
            rank[w] = max(rank[w], rank[v] + 1)
            indeg[w] -= 1
            if indeg[w] == 0:
                queue.append(w)
    return rank


# ------------------------------------------------------------------------ layered graph
def _node_extents(g: Graph, v: int) -> tuple[float, float, float]:
    """(top, bottom, width) of node v with its self-loop and the loop's label."""
    s, loop = g.nodes[v], g.loops[v]
    top = s.h / 2
    width = s.w
    if loop is not None:
        top += 0.75 * LOOP_RISE + LABEL_LIFT + loop.h
        width = max(width, loop.w)
    return top, s.h / 2, width


def _layers(g: Graph, rank: list[int], back: set[int]) -> tuple[list[_Item], list[_Chain]]:
    items = []
    for v in range(len(g.nodes)):
        top, bottom, width = _node_extents(g, v)
        items.append(_Item(2 * rank[v], top, bottom, width, 1.0, node=v))
    chains = []
    for i, e in enumerate(g.edges):
        rev = i in back
        a, b = (e.target, e.source) if rev else (e.source, e.target)
        lo, hi = 2 * rank[a], 2 * rank[b]
        # the label sits in the odd layer next to the edge's drawn source
        label_layer = hi - 1 if rev else lo + 1
        path = [a]
        label_item = -1
        for layer in range(lo + 1, hi):
            if layer == label_layer:
                items.append(_Item(layer, e.label.h + LABEL_LIFT, LANE, e.label.w, 2.0))
                label_item = len(items) - 1
            else:
                items.append(_Item(layer, LANE, LANE, 0.0, 4.0))
            path.append(len(items) - 1)
        path.append(b)
        chains.append(_Chain(i, path, rev, label_item))
    return items, chains


def _neighbours(items: list[_Item], chains: list[_Chain]) -> list[list[int]]:
    adj: list[list[int]] = [[] for _ in items]
    for c in chains:
        for a, b in zip(c.items, c.items[1:], strict=False):
            adj[a].append(b)
            adj[b].append(a)
    return adj


def _order(items: list[_Item], chains: list[_Chain], g: Graph, rank: list[int]
           ) -> list[list[int]]:
    """Items per layer, ordered by barycentre sweeps (the order with fewest crossings)."""
    n_layers = max(it.layer for it in items) + 1
    adj = _neighbours(items, chains)
    # initial order: breadth-first from the root through the layered graph
    seen, order = set(), []
    starts = [g.root] + [v for v in range(len(g.nodes)) if v != g.root]
    for s in starts:
        if s in seen:
            continue
        seen.add(s)
        queue = deque([s])
        while queue:
            v = queue.popleft()
            order.append(v)
            for w in adj[v]:
                if w not in seen:
                    seen.add(w)
                    queue.append(w)
    layers: list[list[int]] = [[] for _ in range(n_layers)]
    for v in order:
        layers[items[v].layer].append(v)
    segments = [(a, b) for c in chains for a, b in zip(c.items, c.items[1:], strict=False)]
    best, best_cross = [list(layer) for layer in layers], _crossings(layers, items, segments)
    for sweep in range(SWEEPS):
        down = sweep % 2 == 0
        span = range(1, n_layers) if down else range(n_layers - 2, -1, -1)
        for li in span:
            ref = li - 1 if down else li + 1
            pos = {v: k for k, v in enumerate(layers[ref])}
            here = {v: k for k, v in enumerate(layers[li])}

            def key(v: int, pos: dict[int, int] = pos, here: dict[int, int] = here
                    ) -> tuple[float, int]:
                ps = [pos[w] for w in adj[v] if w in pos]
                return (sum(ps) / len(ps) if ps else here[v], here[v])

            layers[li].sort(key=key)
        cross = _crossings(layers, items, segments)
        if cross < best_cross:
            best, best_cross = [list(layer) for layer in layers], cross
        if best_cross == 0:
            break
    return best


def _crossings(layers: list[list[int]], items: list[_Item], segments: list[tuple[int, int]]
               ) -> int:
    pos = {v: k for layer in layers for k, v in enumerate(layer)}
    by_gap: dict[int, list[tuple[int, int]]] = {}
    for a, b in segments:
        if items[a].layer > items[b].layer:
            a, b = b, a
        by_gap.setdefault(items[a].layer, []).append((pos[a], pos[b]))
    total = 0
    for segs in by_gap.values():
        for i, (a1, b1) in enumerate(segs):
            for a2, b2 in segs[i + 1:]:
                if (a1 - a2) * (b1 - b2) < 0:
                    total += 1
    return total


# ------------------------------------------------------------------------ coordinates
def _gap(a: _Item, b: _Item) -> float:
    return GAP_NODES if a.node >= 0 and b.node >= 0 else GAP_THIN


def _project(layer: list[int], items: list[_Item], want: list[float]) -> list[float]:
    """The positions closest to `want` (weighted least squares) that keep the layer's order
    and spacing: y[i+1] - y[i] >= bottom[i] + gap + top[i+1].  Pool adjacent violators on
    z = y - (the cumulative spacing), whose constraint is z non-decreasing."""
    offs = [0.0]
    for a, b in itertools.pairwise(layer):
        offs.append(offs[-1] + items[a].bottom + _gap(items[a], items[b]) + items[b].top)
    blocks: list[list[float]] = []  # [weighted sum, weight, count]
    for k, v in enumerate(layer):
        w = items[v].weight
        blocks.append([w * (want[k] - offs[k]), w, 1])
        while len(blocks) > 1 and blocks[-2][0] / blocks[-2][1] > blocks[-1][0] / blocks[-1][1]:
            s, w2, c = blocks.pop()
            blocks[-1][0] += s
            blocks[-1][1] += w2
            blocks[-1][2] += c
    z: list[float] = []
    for s, w, c in blocks:
        z += [s / w] * int(c)
    return [zk + ok for zk, ok in zip(z, offs, strict=True)]


def _place_y(items: list[_Item], chains: list[_Chain], layers: list[list[int]]) -> None:
    adj = _neighbours(items, chains)
    for layer in layers:  # stacked, centred on 0
        ys = _project(layer, items, [0.0] * len(layer))
        mid = (ys[0] + ys[-1]) / 2 if ys else 0.0
        for v, y in zip(layer, ys, strict=True):
            items[v].y = y - mid
    order = list(range(len(layers)))
    for rnd in range(POSITION_ROUNDS):
        for li in order if rnd % 2 == 0 else reversed(order):
            layer = layers[li]
            want = []
            for v in layer:
                ns = adj[v]
                want.append(sum(items[w].y for w in ns) / len(ns) if ns else items[v].y)
            for v, y in zip(layer, _project(layer, items, want), strict=True):
                items[v].y = y


def _place_x(items: list[_Item], layers: list[list[int]]) -> list[float]:
    """The centre x of each layer: layers as wide as their widest item, GAP_X apart."""
    widths = [max((items[v].width for v in layer), default=0.0) for layer in layers]
    xs, x = [], 0.0
    for i, w in enumerate(widths):
        if i:
            x += widths[i - 1] / 2 + GAP_X + w / 2
        xs.append(x)
    return xs


# ------------------------------------------------------------------------ routes
def _ellipse_x(s: Size, dy: float) -> float:
    """Half-width of the ellipse of size `s` at height dy from its centre."""
    rx, ry = s.w / 2, s.h / 2
    t = min(abs(dy) / ry, 0.95) if ry > 0 else 0.0
    return rx * math.sqrt(1 - t * t)


def _assign_ports(g: Graph, items: list[_Item], chains: list[_Chain]) -> float:
    """Spread the ends of the edges on each side of a node by the height they come from;
    returns the offset of the start arrow, which is one of the root's western ends."""
    sides: dict[tuple[int, str], list[tuple[float, int, int]]] = {}
    for ci, c in enumerate(chains):
        first, last = c.items[0], c.items[-1]
        sides.setdefault((first, "e"), []).append((items[c.items[1]].y, ci, first))
        sides.setdefault((last, "w"), []).append((items[c.items[-2]].y, ci, last))
    sides.setdefault((g.root, "w"), []).append((items[g.root].y, -1, g.root))
    root_dy = 0.0
    for (v, _), ends in sides.items():
        ends.sort()
        ry = g.nodes[items[v].node].h / 2
        step = min(PORT_STEP, 1.5 * ry / max(len(ends), 1))
        for k, (_, ci, item) in enumerate(ends):
            dy = (k - (len(ends) - 1) / 2) * step
            if ci >= 0:
                chains[ci].ports[item] = dy
            else:
                root_dy = dy
    return root_dy


def _fmt(x: float) -> str:
    return f"{x:.1f}".rstrip("0").rstrip(".") if x != int(x) else str(int(x))


def _path(points: list[Point]) -> str:
    """Straight where a segment is level (within a layer), a horizontal-tangent cubic else."""
    (x0, y0), rest = points[0], points[1:]
    out = [f"M{_fmt(x0)},{_fmt(y0)}"]
    for x1, y1 in rest:
        if abs(y1 - y0) < 0.5:
            out.append(f"L{_fmt(x1)},{_fmt(y1)}")
        else:
            mx = (x0 + x1) / 2
            out.append(f"C{_fmt(mx)},{_fmt(y0)} {_fmt(mx)},{_fmt(y1)} {_fmt(x1)},{_fmt(y1)}")
        x0, y0 = x1, y1
    return " ".join(out)


def _chain_points(g: Graph, items: list[_Item], c: _Chain, xs: list[float],
                  widths: list[float]) -> tuple[list[Point], Point]:
    """The waypoints of one edge (in drawing order) and its label's top-left: out of the
    source's side, level through every layer it crosses, into the target's side."""
    pts: list[Point] = []
    label: Point = (0.0, 0.0)
    first, last = items[c.items[0]], items[c.items[-1]]
    dy = c.ports.get(c.items[0], 0.0)
    x = xs[first.layer]
    pts += [(x + _ellipse_x(g.nodes[first.node], dy), first.y + dy),
            (x + widths[first.layer] / 2, first.y + dy)]
    for v in c.items[1:-1]:
        it = items[v]
        x = xs[it.layer]
        pts += [(x - widths[it.layer] / 2, it.y), (x + widths[it.layer] / 2, it.y)]
        if v == c.label_item:
            lbl = g.edges[c.edge].label
            label = (x - lbl.w / 2, it.y - LABEL_LIFT - lbl.h)
    dy = c.ports.get(c.items[-1], 0.0)
    x = xs[last.layer]
    pts += [(x - widths[last.layer] / 2, last.y + dy),
            (x - _ellipse_x(g.nodes[last.node], dy), last.y + dy)]
    return (pts[::-1] if c.reversed else pts), label


def _loop_points(s: Size, loop: Size, x: float, y: float) -> tuple[list[Point], Point]:
    """A self-loop's cubic (start, two controls, end) on top of its node, and its label's
    top-left above it."""
    rx, ry = s.w / 2, s.h / 2
    a = max(min(rx * 0.45, 14.0), 6.0)
    y0 = y - ry * math.sqrt(max(1 - (a / rx) ** 2, 0.0))
    top = y - ry - LOOP_RISE
    apex = y - ry - 0.75 * LOOP_RISE
    return ([(x - a, y0), (x - a - 16, top), (x + a + 16, top), (x + a, y0)],
            (x - loop.w / 2, apex - LABEL_LIFT - loop.h))


def _routes(g: Graph, items: list[_Item], chains: list[_Chain], layers: list[list[int]],
            xs: list[float]) -> Layout:
    widths = [max((items[v].width for v in layer), default=0.0) for layer in layers]
    rdy = _assign_ports(g, items, chains)
    edges = [_chain_points(g, items, c, xs, widths) for c in chains]
    loops = [None if loop is None else
             _loop_points(g.nodes[v], loop, xs[items[v].layer], items[v].y)
             for v, loop in enumerate(g.loops)]
    root = items[g.root]
    start = [(xs[root.layer] - widths[root.layer] / 2 - START_ARROW, root.y + rdy),
             (xs[root.layer] - _ellipse_x(g.nodes[g.root], rdy), root.y + rdy)]
    # the bounds of everything drawn, then everything shifted into the margin
    boxes = [(xs[it.layer] - it.width / 2, it.y - it.top, xs[it.layer] + it.width / 2,
              it.y + it.bottom) for it in items if it.node >= 0]
    boxes += [(p[0], p[1], p[0], p[1]) for pts, _ in edges for p in pts]
    boxes += [(lx, ly, lx + e.label.w, ly + e.label.h)
              for e, (_, (lx, ly)) in zip(g.edges, edges, strict=True)]
    boxes += [(lx, ly, lx + size.w, ly + size.h) for size, lp in zip(g.loops, loops, strict=True)
              if lp is not None and size is not None for lx, ly in [lp[1]]]
    boxes.append((*start[0], *start[0]))
    x0, y0 = min(b[0] for b in boxes), min(b[1] for b in boxes)
    x1, y1 = max(b[2] for b in boxes), max(b[3] for b in boxes)
    dx, dy = MARGIN - x0, MARGIN - y0

    def sh(p: Point) -> Point:
        return p[0] + dx, p[1] + dy

    nodes = tuple(sh((xs[items[v].layer], items[v].y)) for v in range(len(g.nodes)))
    routes = tuple(Route(_path([sh(p) for p in pts]), sh(lbl)) for pts, lbl in edges)
    loop_routes = []
    for lp in loops:
        if lp is None:
            loop_routes.append(None)
            continue
        (p0, c1, c2, p1), lbl = [sh(p) for p in lp[0]], lp[1]
        d = (f"M{_fmt(p0[0])},{_fmt(p0[1])} C{_fmt(c1[0])},{_fmt(c1[1])} "
             f"{_fmt(c2[0])},{_fmt(c2[1])} {_fmt(p1[0])},{_fmt(p1[1])}")
        loop_routes.append(Route(d, sh(lbl)))
    return Layout(x1 - x0 + 2 * MARGIN, y1 - y0 + 2 * MARGIN, nodes, routes,
                  tuple(loop_routes), _path([sh(p) for p in start]))
