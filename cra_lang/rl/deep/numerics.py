"""How torch does its CPU arithmetic in the deep trainers, fixed so results cannot depend on K.

A seed's curve must be the same alone or in a batch of K (Chapter 4's studies batch seeds; a
result must not depend on how runs were batched).  Everything the trainers do per seed is
either elementwise or a `bmm`/`baddbmm` over the seed axis, and two libraries decide how those
are rounded:

* **MKL** (torch's BLAS on x86-64).  With one matrix torch calls SGEMM, with K of them
  SGEMM_BATCH, and on some CPUs (AMD EPYC with AVX-512, issue 26) the two pick kernels that
  round differently, so seed 6 of ten drifted from seed 6 alone in the last bits.  MKL's
  *conditional numerical reproducibility* (CNR) fixes the code path: with the branch `AUTO`
  (this CPU's best) the results no longer depend on K, at no measurable cost; the branch
  `COMPATIBLE` is the one MKL documents to give the same results on every Intel and
  Intel-compatible CPU, at a cost (docs/benchmarks.md, "Numerics").  The per-ISA branches
  (`AVX2`, `AVX512`) fall back to `AUTO` on AMD CPUs, so they cannot pin two vendors together.
* **ATen** (torch's own kernels: reductions, Adam's elementwise steps).  They are compiled
  once per instruction set and chosen at run time; AVX2 and AVX-512 reduce in different
  orders.  Pinning ATen to its AVX2 kernels makes every x86-64 CPU with AVX2 (Intel since
  2013, AMD since 2015) run the same instructions, at no measurable cost.

Both libraries read their setting lazily, at their first kernel call, not at `import torch`
(tests/rl/deep/test_numerics.py checks it), so `ensure()` can set them at the start of a run
as long as nothing ran a torch operation before.  It then reads back what took effect (MKL's
branch through its own `mkl_serv_cbwr_get`, ATen's `get_cpu_capability`) and reports it; a
curve records that report in its facts.  Environment variables the user set are respected.

Modes (`cra train --numerics`, or `CRA_NUMERICS` for library use; `invariant` is the default):

* `invariant`: MKL CNR `AUTO`: a seed's curve is the same bits alone or in any batch, run
  after run, on this CPU; on another CPU model it may differ in the last bits (and so, after
  enough steps, in its trajectory), with the same distribution over seeds;
* `portable`: MKL CNR `COMPATIBLE` and ATen's `avx2` kernels: also the same bits on every
  x86-64 CPU with AVX2, Intel or AMD (the environments' own arithmetic is CPU-independent:
  docs/reliability.md), for the measured cost of MKL's compatible kernels;
* `native`: torch's own choices, nothing set (what the others are measured against).

On CUDA none of this applies: cuBLAS picks kernels by shape, so a seed's numbers may differ
between K = 1 and K = 10 in the last bits (seeds still never mix).  docs/training.md says what
is promised where.
"""

from __future__ import annotations

import ctypes
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

MODES: dict[str, dict[str, str]] = {
    "invariant": {"MKL_CBWR": "AUTO"},
    "portable": {"MKL_CBWR": "COMPATIBLE", "ATEN_CPU_CAPABILITY": "avx2"},
    "native": {},
}
DEFAULT_MODE = "invariant"
MODE_VARIABLE = "CRA_NUMERICS"
# MKL's named constants (mkl_cbwr.h): the branch query and the values it returns
_MKL_CBWR_BRANCH = 1
_MKL_BRANCHES = {0: "OFF", 1: "OFF", 2: "AUTO", 3: "COMPATIBLE", 4: "SSE2", 6: "SSSE3",
                 7: "SSE4_1", 8: "SSE4_2", 9: "AVX", 10: "AVX2", 11: "AVX512_MIC",
                 12: "AVX512", 13: "AVX512_MIC_E1", 14: "AVX512_E1"}
_MKL_STRICT = 0x10000
_KEYS = ("MKL_CBWR", "ATEN_CPU_CAPABILITY")
# what request() put into os.environ, recorded there too so that a child process (a worker,
# a test's subprocess) tells our settings from the user's
_OURS_VARIABLE = "CRA_NUMERICS_SET"
_WARNED: set[str] = set()


class NumericsError(ValueError):
    """An unknown mode name (from `CRA_NUMERICS`)."""


@dataclass(frozen=True)
class Numerics:
    """What took effect in this process: the mode asked for and the libraries' settings."""

    mode: str
    mkl: str  # MKL's CNR branch ("OFF", "AUTO", "COMPATIBLE", ...), "absent" or "unknown"
    aten: str  # ATen's kernel set ("AVX2", "AVX512", "DEFAULT", ...)

    @property
    def batch_invariant(self) -> bool:
        """True when a seed's result cannot depend on K on this CPU (MKL's CNR is on, or
        this torch has no MKL, whose BLAS is then not the one known to vary)."""
        return self.mkl not in ("OFF", "unknown")

    @property
    def portable(self) -> bool:
        """True when the bits are those of every x86-64 CPU with AVX2 (the portable mode's
        settings, in effect)."""
        return self.mkl.split(",")[0] == "COMPATIBLE" and self.aten == "AVX2"

    def shortfall(self) -> str | None:
        """What of the mode's promise this process does not keep, in words (None: kept)."""
        if self.mode == "native":
            return None
        if not self.batch_invariant:
            return ("MKL's reproducible mode is off in this process (torch ran an operation "
                    "before cra_lang could set it), so a seed's result may depend on its batch "
                    "on some CPUs; set MKL_CBWR=AUTO in the environment, or train before other "
                    "torch work")
        if self.mode == "portable" and not self.portable:
            return (f"the portable numerics need MKL CNR COMPATIBLE and ATen AVX2, but this "
                    f"process has MKL CNR {self.mkl} and ATen {self.aten} (torch ran an "
                    f"operation first, an environment variable says otherwise, or the CPU "
                    f"lacks AVX2), so its bits may differ from another CPU's")
        return None

    def describe(self) -> str:
        return f"{self.mode}: MKL CNR {self.mkl}, ATen {self.aten}"


def mode_from_environment() -> str:
    """The mode `CRA_NUMERICS` names, or the default; an unknown name is refused."""
    mode = os.environ.get(MODE_VARIABLE, DEFAULT_MODE).strip().lower() or DEFAULT_MODE
    if mode not in MODES:
        raise NumericsError(f"{MODE_VARIABLE}={mode!r} is not a numerics mode "
                            f"(one of: {', '.join(MODES)})")
    return mode


def request(mode: str | None = None) -> str:
    """Put the mode's settings into the environment; a variable the user set stays.

    Takes effect until torch's first operation in this process, and in every process started
    from it (workers inherit the environment).  A later request for another mode replaces
    what an earlier one put there.
    """
    mode = mode_from_environment() if mode is None else mode
    if mode not in MODES:
        raise NumericsError(f"unknown numerics mode {mode!r} (one of: {', '.join(MODES)})")
    ours = _ours()
    for key in _KEYS:
        if key in os.environ and ours.get(key) != os.environ[key]:
            continue  # the user's own setting
        value = MODES[mode].get(key)
        if value is None:
            os.environ.pop(key, None)
            ours.pop(key, None)
        else:
            os.environ[key] = ours[key] = value
    os.environ[_OURS_VARIABLE] = ",".join(f"{k}={v}" for k, v in sorted(ours.items()))
    return mode


def _ours() -> dict[str, str]:
    text = os.environ.get(_OURS_VARIABLE, "")
    return dict(item.split("=", 1) for item in text.split(",") if "=" in item)


def _mkl() -> ctypes.CDLL | None:
    """torch's own copy of MKL (linked into libtorch_cpu), or None where it has none."""
    import torch

    lib = Path(torch.__file__).parent / "lib" / "libtorch_cpu.so"
    if not lib.exists():
        return None
    try:
        handle = ctypes.CDLL(str(lib))
        handle.mkl_serv_cbwr_get.argtypes = [ctypes.c_int]
        handle.mkl_serv_cbwr_get.restype = ctypes.c_int
    except (OSError, AttributeError):
        return None
    return handle


def mkl_branch() -> str:
    """MKL's CNR branch as MKL reports it (reading it fixes it for the process)."""
    import torch

    if not torch.backends.mkl.is_available():
        return "absent"
    handle = _mkl()
    if handle is None:
        return "unknown"
    code = handle.mkl_serv_cbwr_get(_MKL_CBWR_BRANCH)
    name = _MKL_BRANCHES.get(code & ~_MKL_STRICT, f"branch {code}")
    return name + (",STRICT" if code & _MKL_STRICT and name != "OFF" else "")


def ensure(mode: str | None = None) -> Numerics:
    """Apply the mode (before torch's first operation) and report what took effect.

    Warns (once per message and process) when the process cannot keep the mode's promise,
    typically because torch ran an operation before (a library user's own code).
    """
    mode = request(mode)
    import torch

    got = Numerics(mode, mkl_branch(), torch.backends.cpu.get_cpu_capability())
    short = got.shortfall()
    if short is not None and short not in _WARNED:
        _WARNED.add(short)
        warnings.warn(short, RuntimeWarning, stacklevel=2)
    return got


__all__ = ["DEFAULT_MODE", "MODES", "MODE_VARIABLE", "Numerics", "NumericsError", "ensure",
           "mkl_branch", "mode_from_environment", "request"]
