"""In a notebook, a Spec and a Machine show as their drawing; a Stepper shows a trace.

A small notebook is executed by nbclient in a real IPython kernel and its outputs are read
back, as Jupyter would store them.
"""

from __future__ import annotations

import json

import pytest

import cra_lang
from cra_lang.view import Stepper
from tests.view.helpers import ANBCN, COMPOSED, PUCK, ROOT

nbformat = pytest.importorskip("nbformat", reason="nbformat is not installed "
                               "(pip install 'cra-lang[test]')")
nbclient = pytest.importorskip("nbclient", reason="nbclient is not installed "
                               "(pip install 'cra-lang[test]')")
pytest.importorskip("ipykernel", reason="ipykernel is not installed (pip install "
                    "'cra-lang[test]')")

CELLS = [
    f"import cra_lang\nm = cra_lang.load_machine({str(ANBCN)!r})\nm",
    f"spec = cra_lang.load({str(COMPOSED)!r})\nspec",
    "from cra_lang.view import Stepper\ns = Stepper(m, 'A A B C C -')\ns",
    "import json\nprint(json.dumps(s.to_json()))",
]


@pytest.fixture(scope="module")
def outputs():
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(c) for c in CELLS]
    client = nbclient.NotebookClient(nb, timeout=120, kernel_name="python3",
                                     resources={"metadata": {"path": str(ROOT)}})
    client.execute()
    return [cell.outputs for cell in nb.cells]


def _data(outs: list) -> dict:
    (out,) = [o for o in outs if o.output_type == "execute_result"]
    return out["data"]


def test_a_machine_displays_as_its_drawing(outputs):
    data = _data(outputs[0])
    html, svg = data["text/html"], data["image/svg+xml"]
    assert '<div class="cra-view" data-cra-view="1">' in html and "<script>" in html
    for i in range(4):
        assert f'data-state="{i}"' in html and f'data-state="{i}"' in svg
    assert "n += 1" in svg and data["text/plain"].startswith("<Machine 'anbcn': 4 states")


def test_a_spec_displays_as_its_compiled_drawing(outputs):
    data = _data(outputs[1])
    assert "coffee__u0__mail__u0" in data["image/svg+xml"]
    assert "cra-drawing" in data["text/html"]


def test_a_stepper_displays_the_end_of_its_trace(outputs, capsys):
    data = _data(outputs[2])
    html = data["text/html"]
    assert '<span class="cra-cur-state">done</span>' in html
    assert '<span class="cra-total">1</span>' in html
    assert 'class="cra-state cra-accept cra-current"' in data["image/svg+xml"]
    assert "6 steps, state done" in data["text/plain"]
    from cra_lang.cli.main import main

    (printed,) = [o for o in outputs[3] if o.output_type == "stream"]
    assert main(["simulate", str(ANBCN), "--trace", "A A B C C -", "--json"]) == 0
    assert json.loads(printed["text"]) == json.loads(capsys.readouterr().out)


def test_stepper_in_python():
    s = Stepper(cra_lang.load_machine(PUCK), "T1 T1")
    assert s.state == "u0" and s.counters == {"n1": 8, "n2": 10, "n3": 10}
    assert s.reward == 0.0 and s.terms == [("-dist(agent, t1)", 2)] and not s.done
    assert s.step("E").done and s.state == "fail" and s.reward == -10.0
    bad = cra_lang.load("machine m\nstates u\nstart u\nu -> fial on p\n", strict=False)
    assert bad._repr_html_() is None  # a spec with errors shows its plain repr


def test_a_machine_too_large_to_draw_says_so():
    from cra_lang.analysis.emulating_rm import emulate

    rm = emulate(cra_lang.load_machine(ANBCN), 100).machine(rules=True)  # 302 states
    bundle = rm._repr_mimebundle_()
    assert set(bundle) == {"text/plain"} and "a drawing shows at most 200" in bundle["text/plain"]
    assert rm._repr_html_() is None
