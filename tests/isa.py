"""Instruction sets this CPU can force, so one machine runs a check as other CPUs would.

Issue 26: a CI host with another CPU (AMD EPYC with AVX-512) failed tests that passed where
they were written, because the libraries under torch and numpy choose kernels by CPU.  Each
*persona* below is a set of environment variables that makes those libraries take the code
paths of a different CPU, as far as this one supports them:

* ATen (`ATEN_CPU_CAPABILITY`: default, avx2, avx512): torch's own kernels, fully forceable;
* OpenBLAS (`OPENBLAS_CORETYPE`: Nehalem, Haswell, SkylakeX): numpy's BLAS, fully forceable;
* numpy (`NPY_DISABLE_CPU_FEATURES`): its SIMD loops (exp, log, tanh, ...) without AVX-512
  or without AVX2;
* MKL (`MKL_ENABLE_INSTRUCTIONS`): caps MKL's instruction set.  MKL picks its Intel kernels by
  vendor, not by flag, so on an AMD host this reaches none of them (measured: the same bits
  under every cap); on an Intel host it does.

A persona is only offered when this CPU has what it asks for (forcing AVX-512 kernels on a
CPU without them would crash).
"""

from __future__ import annotations

import functools
from pathlib import Path

AVX2 = {"avx2", "fma"}
AVX512 = {"avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl"}


@functools.cache
def cpu_flags() -> frozenset[str]:
    """The CPU's feature flags as Linux reports them (empty elsewhere)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return frozenset()
    for line in text.splitlines():
        if line.startswith("flags"):
            return frozenset(line.split(":", 1)[1].split())
    return frozenset()


@functools.cache
def _numpy_dispatch() -> tuple[str, ...]:
    """numpy's dispatched (non-baseline) features that this CPU has, in numpy's order."""
    import numpy._core._multiarray_umath as umath

    return tuple(f for f in umath.__cpu_dispatch__ if umath.__cpu_features__.get(f))


def _numpy_without(*prefixes: str) -> str:
    """NPY_DISABLE_CPU_FEATURES naming every present dispatched feature from a prefix on."""
    feats = _numpy_dispatch()
    drop = [f for f in feats if any(f.startswith(p) for p in prefixes)]
    return " ".join(drop)


def personas() -> dict[str, dict[str, str]]:
    """Name -> environment, for every persona this CPU can play (always `native`)."""
    flags = cpu_flags()
    out: dict[str, dict[str, str]] = {"native": {}}
    out["baseline"] = {"ATEN_CPU_CAPABILITY": "default", "MKL_ENABLE_INSTRUCTIONS": "SSE4_2",
                       "OPENBLAS_CORETYPE": "Nehalem",
                       "NPY_DISABLE_CPU_FEATURES": _numpy_without("X86_V3", "X86_V4",
                                                                  "AVX512")}
    if flags >= AVX2:
        out["avx2"] = {"ATEN_CPU_CAPABILITY": "avx2", "MKL_ENABLE_INSTRUCTIONS": "AVX2",
                       "OPENBLAS_CORETYPE": "Haswell",
                       "NPY_DISABLE_CPU_FEATURES": _numpy_without("X86_V4", "AVX512")}
    if flags >= AVX512:
        out["avx512"] = {"ATEN_CPU_CAPABILITY": "avx512", "MKL_ENABLE_INSTRUCTIONS": "AVX512",
                         "OPENBLAS_CORETYPE": "SkylakeX"}
    return {name: {k: v for k, v in env.items() if v} for name, env in out.items()}


def describe() -> str:
    """The CPU's model name (for messages)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown CPU"
