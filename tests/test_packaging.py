"""The grammar ships inside the wheel, and the language tools do not import the heavy stack."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_wheel_contains_the_grammar(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(tmp_path), str(ROOT)],
        check=True, capture_output=True, timeout=300,
    )
    wheel = next(tmp_path.glob("cra_lang-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "cra_lang/grammars/cra.lark" in names
    assert "cra_lang/view/static/view.js" in names  # cra view's page works from a wheel
    assert "cra_lang/view/static/view.css" in names
    assert any(n.endswith("entry_points.txt") for n in names)


def test_grammar_loads_as_package_data():
    from cra_lang.lang.parser import grammar_text

    assert "transition:" in grammar_text()
    assert (ROOT / "grammars" / "cra.lark").read_text() == grammar_text()


def test_check_and_compile_do_not_import_the_heavy_stack():
    code = (
        "import sys\n"
        "from cra_lang.cli.main import main\n"
        "main(['check', 'specs/letterworld/anbcn.cra'])\n"
        "main(['compile', 'specs/letterworld/anbcn.cra', '--emit', 'json'])\n"
        "heavy = [m for m in ('torch', 'gymnasium', 'stable_baselines3', 'matplotlib', 'ray')\n"
        "         if m in sys.modules]\n"
        "print('HEAVY', heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    assert "HEAVY []" in out


def test_check_does_not_import_numpy():
    """`cra check` decides symbolically (BDDs, interval bounds): numpy, about half of its
    start-up, stays unimported (lang/lazy.py); `compile` still uses it."""
    code = (
        "import sys\n"
        "from cra_lang.cli.main import main\n"
        "main(['check', 'specs/letterworld/anbcn.cra'])\n"
        "main(['check', 'specs/officeworld/mail_coffee.cra'])\n"
        "print('NUMPY', 'numpy' in sys.modules)\n"
        "main(['compile', 'specs/letterworld/anbcn.cra', '--emit', 'json'])\n"
        "print('NUMPY', 'numpy' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    assert "NUMPY False" in out and out.rstrip().endswith("NUMPY True")
