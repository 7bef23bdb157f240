"""The CLI contract other tools rely on: dispatch, usage errors, every shipped spec."""

from __future__ import annotations

from pathlib import Path

import pytest

from cra_lang.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
ANBCN = str(ROOT / "specs/letterworld/anbcn.cra")


def test_usage_errors_exit_2():
    with pytest.raises(SystemExit) as e:
        main(["compile"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["frobnicate"])
    assert e.value.code == 2


def test_every_shipped_spec_checks_and_compiles(capsys):
    specs = sorted(str(p) for p in (ROOT / "specs").rglob("*.cra"))
    assert specs
    assert main(["check", *specs]) == 0
    for s in specs:
        assert main(["compile", s, "--emit", "json"]) == 0


@pytest.mark.parametrize("err", [
    MemoryError("Unable to allocate 1.46 TiB for an array with shape (200000000000,)"),
    RuntimeError("[enforce fail at alloc_cpu.cpp:127] err == 0. DefaultCPUAllocator: can't "
                 "allocate memory: you tried to allocate 35600000000 bytes."),
    type("OutOfMemoryError", (RuntimeError,), {})("CUDA out of memory. Tried to allocate 2 GiB"),
])
def test_out_of_memory_is_one_line_exit_1(monkeypatch, capsys, err):
    """A flag that asks for more memory than there is (a huge net_arch, batch or buffer) gets
    a one-line error, not "internal error"."""
    import cra_lang.cli.check as check

    def explode(_args):
        raise err

    monkeypatch.delenv("CRA_DEBUG", raising=False)
    monkeypatch.setattr(check, "run", explode)
    assert main(["check", ANBCN]) == 1
    out = capsys.readouterr().err.strip()
    assert len(out.splitlines()) == 1 and out.startswith("error: out of memory (")
    assert "internal error" not in out and str(err).splitlines()[0] in out


def test_other_exceptions_stay_internal_errors(monkeypatch, capsys):
    import cra_lang.cli.check as check

    def explode(_args):
        raise RuntimeError("something else")

    monkeypatch.delenv("CRA_DEBUG", raising=False)
    monkeypatch.setattr(check, "run", explode)
    assert main(["check", ANBCN]) == 3
    assert "internal error: RuntimeError: something else" in capsys.readouterr().err
