"""`cra diff`: a proposition mismatch names the `cra import-rm --propositions` that fixes it."""

from __future__ import annotations

from pathlib import Path

import pytest

from cra_lang.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
OFFICE = ROOT / "specs" / "officeworld"


def test_import_rm_spec_vs_shipped_suggests_propositions(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "t1.cra"
    assert main(["import-rm", str(OFFICE / "rm" / "t1.txt"), "-o", str(out),
                 "--horizon", "1000"]) == 0
    shipped = str(OFFICE / "rm_t1_coffee.cra")
    capsys.readouterr()
    assert main(["diff", str(out), shipped]) == 2
    err = capsys.readouterr().err
    assert "different propositions (only in rm_t1_coffee: a, b, c, d, e)" in err
    assert (f"hint: {out} lacks a, b, c, d, e; if it was made by `cra import-rm`, import it "
            "again with `cra import-rm --propositions a,b,c,d,e,f,g,n --exclusive ...`") in err
    # and the suggested command makes the two comparable, and equal
    fixed = tmp_path / "t1_fixed.cra"
    assert main(["import-rm", str(OFFICE / "rm" / "t1.txt"), "-o", str(fixed), "--horizon",
                 "1000", "--propositions", "a,b,c,d,e,f,g,n", "--exclusive"]) == 0
    assert main(["diff", str(fixed), shipped]) == 0
