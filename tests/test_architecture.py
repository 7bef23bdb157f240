"""The folders are the pipeline: imports flow lang -> machine -> analysis/emit -> rl ->
experiments -> bench -> cli, with no cycles between modules and no private names across them.

Every import counts, including those inside functions (a function-level import is how a cycle
hides).  `cra_lang/__init__.py` and `api.py` are the façade over lang and machine: they may
import only those two layers and rank with machine for everyone else.

One exception, named here: the rich display protocol.  Jupyter asks a Spec or a Machine for
`_repr_html_` / `_repr_mimebundle_`, and they draw themselves with `cra_lang.view`.  Those
methods, and only they, may import `cra_lang.view` (at call time, long after both modules are
loaded, so it makes no import cycle at run time); the cycle check leaves those edges out.
"""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx
import pytest

PKG = Path(__file__).resolve().parent.parent / "cra_lang"
RANK = {"extras": 0, "lang": 0, "envs": 0, "grammars": 0, "machine": 1, "analysis": 2, "emit": 2,
        "view": 2, "rl": 3, "experiments": 4, "bench": 5, "cli": 6, "lsp": 6}
FACADE = {"cra_lang", "cra_lang.api"}
FACADE_MAY_IMPORT = {"lang", "machine"}
ONLY = {"lsp": {"lsp", "lang", "machine", "extras", "grammars"}}
"""Front ends narrower than their rank: the editor server sees the language, not the RL stack."""


def _module_name(path: Path) -> str:
    parts = path.relative_to(PKG.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in PKG.rglob("*.py")}


def _literal_import_module(node: ast.AST) -> str | None:
    """The module of `importlib.import_module("cra_lang...")` or `import_module("...")` with a
    literal name: an import by another spelling (how the registry's cycle hid, issue 26)."""
    if not isinstance(node, ast.Call) or not node.args:
        return None
    f = node.func
    called = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
    arg = node.args[0]
    if called == "import_module" and isinstance(arg, ast.Constant) \
            and isinstance(arg.value, str) and arg.value.startswith("cra_lang"):
        return arg.value
    return None


DISPLAY_HOOKS = "_repr_"
"""Methods named so (`_repr_html_`, `_repr_mimebundle_`) may import DISPLAY_LAYER from any layer."""
DISPLAY_LAYER = "cra_lang.view"


def _display_imports(tree: ast.AST) -> set[int]:
    """ids of the import nodes inside a `_repr_*` method that import `cra_lang.view`."""
    out: set[int] = set()
    for fn in ast.walk(tree):
        if isinstance(fn, ast.FunctionDef) and fn.name.startswith(DISPLAY_HOOKS):
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and (
                        node.module == DISPLAY_LAYER
                        or node.module.startswith(DISPLAY_LAYER + ".")):
                    out.add(id(node))
    return out


def _imports(path: Path, modules: dict[str, Path], display: bool = False
             ) -> list[tuple[str, list[str], int]]:
    """(imported module, names taken from it, line) for every cra_lang import in the file,
    `import_module` calls with a literal name included; without `display`, the display
    hooks' imports of cra_lang.view are left out."""
    out = []
    tree = ast.parse(path.read_text(encoding="utf-8"))
    hooks = set() if display else _display_imports(tree)
    for node in ast.walk(tree):
        if id(node) in hooks:
            continue
        literal = _literal_import_module(node)
        if literal is not None:
            out.append((literal, [], node.lineno))
        elif isinstance(node, ast.Import):
            out += [(a.name, [], node.lineno) for a in node.names if a.name.startswith("cra_lang")]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0 \
                and node.module.startswith("cra_lang"):
            names = [a.name for a in node.names]
            subs = [f"{node.module}.{n}" for n in names if f"{node.module}.{n}" in modules]
            if subs:  # `from cra_lang.lang import ir` imports the module cra_lang.lang.ir
                out += [(s, [], node.lineno) for s in subs]
            else:
                out.append((node.module, names, node.lineno))
    return out


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in RANK else None


def test_every_module_is_in_a_layer():
    stray = [m for m in _modules() if m not in FACADE and _layer(m) is None]
    assert not stray, f"modules outside the pipeline folders: {stray}"


@pytest.mark.slow
def test_imports_flow_one_way():
    modules = _modules()
    bad = []
    for name, path in modules.items():
        for target, _names, line in _imports(path, modules):  # display hooks: below
            src, dst = _layer(name), _layer(target)
            if name in FACADE:
                ok = dst in FACADE_MAY_IMPORT or target in FACADE
            elif target in FACADE:
                ok = RANK[src] >= RANK["machine"]
            else:
                ok = dst is not None and RANK[dst] <= RANK[src]
            if not ok:
                bad.append(f"{path.relative_to(PKG.parent)}:{line}: {name} imports {target}")
    assert not bad, "upward imports:\n" + "\n".join(bad)


@pytest.mark.slow
def test_no_import_cycles():
    modules = _modules()
    graph = nx.DiGraph()
    for name, path in modules.items():
        for target, _names, _line in _imports(path, modules):
            if target in modules and target != name and not name.startswith(target + "."):
                graph.add_edge(name, target)
    cycles = list(nx.simple_cycles(graph))
    assert not cycles, f"import cycles: {cycles[:5]}"


def test_literal_import_module_calls_are_followed(tmp_path):
    """The walker sees `importlib.import_module("cra_lang.x")` as an import of cra_lang.x."""
    src = tmp_path / "m.py"
    src.write_text("import importlib\nfrom importlib import import_module\n"
                   "def f():\n    return importlib.import_module('cra_lang.rl.deep.train')\n"
                   "def g():\n    return import_module('cra_lang.lang.ir')\n"
                   "def h(n):\n    return import_module(f'cra_lang.cli.{n}')\n")
    found = sorted(t for t, _n, _l in _imports(src, _modules()))
    assert found == ["cra_lang.lang.ir", "cra_lang.rl.deep.train"]


@pytest.mark.slow
def test_no_private_names_across_modules():
    modules = _modules()
    bad = [f"{path.relative_to(PKG.parent)}:{line}: {n} from {target}"
           for name, path in modules.items()
           for target, names, line in _imports(path, modules, display=True)
           for n in names if n.startswith("_") and target != name]
    assert not bad, "private names imported across modules:\n" + "\n".join(bad)


def test_narrow_front_ends_import_only_their_layers():
    modules = _modules()
    bad = [f"{path.relative_to(PKG.parent)}:{line}: {name} imports {target}"
           for name, path in modules.items() if _layer(name) in ONLY
           for target, _names, line in _imports(path, modules)
           if _layer(target) not in ONLY[_layer(name)]]
    assert not bad, "imports outside the allowed layers:\n" + "\n".join(bad)


@pytest.mark.slow
def test_only_display_hooks_import_the_view_upward():
    """The exception above is as narrow as it says: every import of cra_lang.view from a layer
    ranked below it sits in a `_repr_*` method of a Spec or a Machine."""
    modules = _modules()
    allowed = {"cra_lang.lang.ir", "cra_lang.machine.machine"}
    for name, path in modules.items():
        hooks = _display_imports(ast.parse(path.read_text(encoding="utf-8")))
        if hooks:
            assert name in allowed, f"{name} has a display hook importing {DISPLAY_LAYER}"
        extra = {t for t, _, _ in _imports(path, modules, display=True)} - \
            {t for t, _, _ in _imports(path, modules)}
        assert all(t.startswith(DISPLAY_LAYER) for t in extra)
    for name in allowed:
        assert _display_imports(ast.parse(modules[name].read_text(encoding="utf-8"))), \
            f"{name} lost its display hook"
