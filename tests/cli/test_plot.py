"""`cra plot`: the bands are labelled as 95% bootstrap CIs; a missing extra is a clear error."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from cra_lang.cli.main import main


def _curves(rng: np.random.Generator, n: int) -> list[dict]:
    steps = [100, 200, 300, 400]
    return [{"steps": steps, "success": rng.random(len(steps)).tolist()} for _ in range(n)]


@pytest.mark.slow
def test_the_bands_are_labelled_as_95_percent_bootstrap_cis():
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cra_lang.experiments.plots import curve_figure

    rng = np.random.default_rng(0)
    config = {"spec_path": "specs/letterworld/anbcn.cra", "env_id": "LetterWorld-v0",
              "preset": "smoke"}
    fig = curve_figure(config, {"ql": _curves(rng, 3), "cql": _curves(rng, 2)})
    (ax,) = fig.axes
    legend = ax.get_legend()
    assert "95% bootstrap CI" in legend.get_title().get_text()
    assert [t.get_text() for t in legend.get_texts()] == ["QL (3 seeds)", "CQL (2 seeds)"]
    assert len(ax.collections) == 2  # one band per algorithm
    plt.close(fig)


def test_missing_matplotlib_names_the_rl_extra(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    assert main(["plot", str(tmp_path), "--out", str(tmp_path / "f.png")]) == 2
    err = capsys.readouterr().err
    assert "pip install 'cra-lang[rl]'" in err and "internal error" not in err


def test_bad_suffix_is_a_usage_error(tmp_path, capsys):
    assert main(["plot", str(tmp_path), "--out", str(tmp_path / "f.pdf")]) == 2
    assert ".png or .svg" in capsys.readouterr().err
