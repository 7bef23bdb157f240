"""The layered layout: nothing overlaps, every edge is routed, the same graph draws the same."""

from __future__ import annotations

import re

import pytest

import cra_lang
from cra_lang.view.drawing import draw, machine_graph
from cra_lang.view.layout import Edge, Graph, Size, layout
from tests.view.helpers import SHOWCASE, SPECS

NUM = re.compile(r"-?\d+(?:\.\d+)?")


def _overlap(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _boxes(g: Graph, lay) -> list[tuple[float, float, float, float]]:
    """Node boxes and edge-label boxes (self-loop labels included)."""
    out = [(x - s.w / 2, y - s.h / 2, x + s.w / 2, y + s.h / 2)
           for (x, y), s in zip(lay.nodes, g.nodes, strict=True)]
    out += [(r.label[0], r.label[1], r.label[0] + e.label.w, r.label[1] + e.label.h)
            for r, e in zip(lay.edges, g.edges, strict=True)]
    out += [(r.label[0], r.label[1], r.label[0] + s.w, r.label[1] + s.h)
            for r, s in zip(lay.loops, g.loops, strict=True) if r is not None and s is not None]
    return out


def _graph_of(path) -> Graph:
    return machine_graph(cra_lang.load_machine(path)).graph


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_no_node_or_label_overlaps_another(path):
    g = _graph_of(path)
    lay = layout(g)
    boxes = _boxes(g, lay)
    bad = [(i, j) for i in range(len(boxes)) for j in range(i + 1, len(boxes))
           if _overlap(boxes[i], boxes[j])]
    assert not bad, f"{path.name}: overlapping boxes {bad}"
    for b in boxes:  # inside the canvas
        assert b[0] >= 0 and b[1] >= 0 and b[2] <= lay.width and b[3] <= lay.height


@pytest.mark.parametrize("path", SHOWCASE, ids=lambda p: p.stem)
def test_edges_end_at_their_states(path):
    g = _graph_of(path)
    lay = layout(g)
    for e, r in zip(g.edges, lay.edges, strict=True):
        nums = [float(x) for x in NUM.findall(r.d)]
        (sx, sy), (tx, ty) = (nums[0], nums[1]), (nums[-2], nums[-1])
        (ax, ay), (bx, by) = lay.nodes[e.source], lay.nodes[e.target]
        src, dst = g.nodes[e.source], g.nodes[e.target]
        assert abs(sx - ax) <= src.w / 2 + 0.5 and abs(sy - ay) <= src.h / 2
        assert abs(tx - bx) <= dst.w / 2 + 0.5 and abs(ty - by) <= dst.h / 2


def test_cycles_and_deterministic():
    s = Size(40, 40)
    g = Graph((s, s, s), (Edge(0, 1, Size(30, 15)), Edge(1, 2, Size(30, 15)),
                          Edge(2, 0, Size(30, 15)), Edge(1, 0, Size(50, 15))),
              (None, Size(60, 15), None), 0)
    a, b = layout(g), layout(g)
    assert a == b
    xs = [x for x, _ in a.nodes]
    assert xs[0] < xs[1] < xs[2]  # the back edges 2->0 and 1->0 do not reorder the ranks


def test_drawing_of_the_showcase_is_stable():
    """Same machine, same SVG: a page can be diffed and cached."""
    m = cra_lang.load_machine(SHOWCASE[0])
    assert draw(m).svg == draw(cra_lang.load_machine(SHOWCASE[0])).svg
