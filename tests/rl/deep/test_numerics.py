"""Torch's CPU numerics (cra_lang/rl/deep/numerics.py): set lazily, read back, reported.

The forced-instruction-set checks of the promises live in tests/test_cpu_independence.py.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")

from cra_lang.rl.deep import numerics  # noqa: E402
from cra_lang.rl.deep.stacked import Layout, StackedQ, UpdateConfig, init_params  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
CLEAN = ("MKL_CBWR", "ATEN_CPU_CAPABILITY", "CRA_NUMERICS", "CRA_NUMERICS_SET")


def _clean_env() -> dict[str, str]:
    """This process's environment without any numerics setting, so a subprocess starts as a
    user's would (a persona of scripts/test_as_other_cpus.py sets ATEN_CPU_CAPABILITY, which
    request() would rightly keep as the user's own)."""
    import os

    return {k: v for k, v in os.environ.items() if k not in CLEAN}


def _fresh(code: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=_clean_env() | env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.slow
def test_the_settings_take_effect_after_import_torch_until_the_first_operation() -> None:
    """MKL and ATen read their settings at their first kernel call, not at `import torch`:
    what lets `cra train` and library users set them at the start of a run."""
    code = ("import torch, json\n"
            "from cra_lang.rl.deep.numerics import ensure\n"
            "torch.set_num_threads(1)\n"
            "got = ensure('portable')\n"
            "print(json.dumps([got.mkl, got.aten, got.batch_invariant]))")
    out = _fresh(code)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == ["COMPATIBLE", "AVX2", True]


@pytest.mark.slow
def test_too_late_is_reported_and_warned() -> None:
    """After a torch operation MKL's mode is fixed: `ensure` says so instead of promising."""
    code = ("import torch, json, warnings\n"
            "a = torch.ones(64, 64); a @ a\n"
            "from cra_lang.rl.deep.numerics import ensure\n"
            "with warnings.catch_warnings(record=True) as w:\n"
            "    warnings.simplefilter('always')\n"
            "    got = ensure('invariant')\n"
            "print(json.dumps([got.mkl, got.batch_invariant, [str(x.message) for x in w]]))")
    out = _fresh(code)
    assert out.returncode == 0, out.stderr
    mkl, invariant, warned = json.loads(out.stdout)
    assert mkl == "OFF" and not invariant
    assert len(warned) == 1 and "may depend on its batch" in warned[0]


@pytest.mark.slow
def test_the_users_own_settings_win_and_the_mode_comes_from_the_environment() -> None:
    code = ("import json\nfrom cra_lang.rl.deep.numerics import ensure\n"
            "g = ensure(); print(json.dumps([g.mode, g.mkl, g.aten]))")
    out = _fresh(code, CRA_NUMERICS="portable", ATEN_CPU_CAPABILITY="default")
    assert json.loads(out.stdout) == ["portable", "COMPATIBLE", "DEFAULT"]
    out = _fresh(code, MKL_CBWR="COMPATIBLE")  # the default mode would ask for AUTO
    assert json.loads(out.stdout)[:2] == ["invariant", "COMPATIBLE"]


def test_an_unknown_mode_is_refused_in_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CRA_NUMERICS", "fast")
    with pytest.raises(numerics.NumericsError, match=r"CRA_NUMERICS=.fast. is not a numerics "
                                                     r"mode .one of: invariant, portable"):
        numerics.mode_from_environment()
    with pytest.raises(numerics.NumericsError, match="unknown numerics mode 'x'"):
        numerics.request("x")


def test_this_test_process_runs_the_default_mode() -> None:
    """tests/conftest.py asks for the mode before any test touches torch."""
    got = numerics.ensure()
    assert got.mode == numerics.mode_from_environment(), got
    assert got.batch_invariant or got.mode == "native", got


def _stacked(seeds: list[int], device: str) -> StackedQ:
    lay = Layout((7, 32, 32, 3))
    return StackedQ(lay, init_params(lay, seeds), UpdateConfig(), device)


def _batch(k: int, device: str, poison: int | None = None) -> list:
    g = torch.Generator().manual_seed(3)
    b = [torch.rand(k, 40, 7, generator=g), torch.randint(0, 3, (k, 40), generator=g),
         torch.randn(k, 40, generator=g), torch.rand(k, 40, 7, generator=g),
         torch.zeros(k, 40)]
    if poison is not None:  # another seed's data, changed
        b[0][poison] += 1.0
        b[2][poison] *= -3.0
    return [t.to(device) for t in b]


DEVICES = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])


@pytest.mark.parametrize("device", DEVICES)
def test_seeds_never_mix_and_what_k_changes_on_each_device(device: str) -> None:
    """On every device a seed's update does not read another seed's data (bit for bit, K
    fixed).  Between K = 1 and K = 3: the same bits on the CPU; on CUDA (cuBLAS picks
    kernels by shape) within float32 rounding after 30 steps: the promise docs/training.md
    states."""
    three, poisoned = _stacked([10, 11, 12], device), _stacked([10, 11, 12], device)
    alone = _stacked([11], device)
    data, bad = _batch(3, device), _batch(3, device, poison=0)
    for _ in range(30):
        three.update(*data)
        poisoned.update(*bad)
        alone.update(*[t[1:2] for t in data])
    assert torch.equal(three.params[1:], poisoned.params[1:])
    assert not torch.equal(three.params[0], poisoned.params[0])
    if device == "cpu":
        assert torch.equal(three.params[1], alone.params[0])
    else:
        torch.testing.assert_close(three.params[1], alone.params[0], rtol=1e-4, atol=1e-5)


@pytest.mark.slow
def test_cra_train_records_the_numerics_in_the_config_and_every_curve(tmp_path) -> None:
    """`--numerics portable` in a fresh `cra train`: config.json says what was asked (not
    part of the identity: a resume may change it), each curve what took effect."""
    from tests.rl.deep import toy

    spec = tmp_path / "press3.cra"
    spec.write_text(toy.SPEC)
    out = tmp_path / "run"
    args = ["-m", "cra_lang.cli", "train", str(spec), "--env", f"tests.rl.deep.toy:{toy.ENV_ID}",
            "--algo", "cdqn", "--preset", "smoke",
            "--steps", "200", "--seeds", "1", "--eval-every", "100", "--eval-episodes", "1",
            "--workers", "1", "--quiet", "--out", str(out)]
    done = subprocess.run([sys.executable, *args, "--numerics", "portable"], cwd=ROOT,
                          env=_clean_env(), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads((out / "config.json").read_text())["numerics"] == "portable"
    curve = json.loads((out / "cdqn" / "seed_0.json").read_text())
    assert curve["agent"]["numerics"] == "portable: MKL CNR COMPATIBLE, ATen AVX2"
    again = subprocess.run([sys.executable, *args, "--seeds", "2", "--resume"], cwd=ROOT,
                           env=_clean_env(), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr[-2000:]
    assert json.loads((out / "cdqn" / "seed_1.json").read_text())["agent"]["numerics"] \
        .startswith("invariant: MKL CNR AUTO")
    bad = subprocess.run([sys.executable, *args, "--numerics", "fast"], cwd=ROOT,
                         env=_clean_env(), capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "invalid choice: 'fast'" in bad.stderr
    assert "Traceback" not in bad.stderr
