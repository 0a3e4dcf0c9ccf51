"""The target numba's kernels are compiled for: one canonical CPU per instruction set where
the host allows it, else the widest vectors the host has.

An AVX2 host without AVX-512 (AMD Zen, Intel Haswell to Alder Lake) compiles for LLVM's
x86-64-v3, with that level's features named explicitly (CANONICAL_AVX2), rather than for its
own CPU name and feature list: the target is part of numba's cache key, so kernels compiled on
one AVX2 machine load on every other, and an install can carry them compiled
(tolerance.numba_cache). The same loops, 4 doubles wide, to the bit; the speed is the host
tuning's within the noise (docs/batched-kernels.md, "A cold first run").

On an AVX-512 host, LLVM's tuning for the Intel CPUs (Skylake-X onwards) prefers 256-bit vectors
(`prefer-256-bit`), so the loops over vehicles ran 4 doubles wide where the registers hold 8;
without that preference the fused analytical kernel costs 16 us a vehicle instead of 20-21 us
(docs/batched-kernels.md): such a host keeps its own CPU and features, less that preference. A
lane's arithmetic is the same at either width, so results do not change.

numba takes its target from NUMBA_CPU_NAME and NUMBA_CPU_FEATURES when it makes its code
generator, at the first function decorated for it (tolerance's modules decorate theirs when
imported); `tolerance` has `choose_target` called before then (just before numba is imported:
configure_numba_when_it_loads) unless the user has chosen the target (NUMBA_CPU_FEATURES,
NUMBA_CPU_NAME or NUMBA_ENABLE_AVX). A process that imported numba before tolerance may have
its code generator already (numba reads its settings when imported) and keeps numba's target:
NUMBA_CPU_FEATURES is then set to the host's features as numba takes them. Either way the
workers it starts inherit the setting and compile the same kernels as it does: the target is
part of numba's cache key, so kernels cached for another are compiled again, not reused.
"""

from __future__ import annotations

import importlib.abc
import os
import sys

from tolerance.numba_cache import key_cache_by_source

FULL_WIDTH = "-prefer-256-bit"
# LLVM's x86-64-v3 (AVX2, FMA, BMI1/2 and what they build on): the CPU an AVX2 host without
# AVX-512 compiles for, with these features (the target, and so the cache key, of all of them).
CANONICAL_AVX2 = ("x86-64-v3", "+avx,+avx2,+bmi,+bmi2,+cx16,+f16c,+fma,+lzcnt,+movbe,+popcnt,+sahf,+sse3,+sse4.1,"
                  "+sse4.2,+ssse3,+xsave")  # fmt: skip


class _BeforeNumba(importlib.abc.MetaPathFinder):
    """Calls configure_numba just before numba's first import, then leaves sys.meta_path: a
    command that never imports numba (`--help`, `validate`) does not pay for starting LLVM."""

    def find_spec(self, name, path=None, target=None):
        if name == "numba":
            sys.meta_path.remove(self)
            configure_numba()
        return None  # the import itself is the other finders'


def configure_numba() -> None:
    """numba's settings from tolerance: the target (choose_target) and the cache's folder
    (tolerance.numba_cache)."""
    choose_target()
    key_cache_by_source()


def configure_numba_when_it_loads() -> None:
    """configure_numba now if numba is imported already, else just before it is."""
    if "numba" in sys.modules:
        configure_numba()
    elif not any(isinstance(finder, _BeforeNumba) for finder in sys.meta_path):
        sys.meta_path.insert(0, _BeforeNumba())


def choose_target() -> None:
    """NUMBA_CPU_NAME and NUMBA_CPU_FEATURES for this host, unless the user has chosen numba's
    target: CANONICAL_AVX2 on a host with its features and no AVX-512, else the host's features
    with FULL_WIDTH (when numba was imported first: its features as they are)."""
    if any(name in os.environ for name in ("NUMBA_CPU_FEATURES", "NUMBA_CPU_NAME", "NUMBA_ENABLE_AVX")):
        return
    import llvmlite.binding as llvm

    try:
        features = llvm.get_host_cpu_features().flatten()
    except RuntimeError:  # LLVM cannot tell the host's features: numba's default then
        return
    if not features:
        return
    if "numba" in sys.modules:  # numba's code generator may have its target: the workers take the same
        os.environ["NUMBA_CPU_FEATURES"] = features
        return
    enabled = {f[1:] for f in features.split(",") if f.startswith("+")}
    cpu, canonical = CANONICAL_AVX2
    if "avx512f" not in enabled and enabled >= {f[1:] for f in canonical.split(",")}:
        os.environ["NUMBA_CPU_NAME"], os.environ["NUMBA_CPU_FEATURES"] = cpu, canonical
    else:
        os.environ["NUMBA_CPU_FEATURES"] = f"{features},{FULL_WIDTH}"


# Instruction sets by the LLVM feature that marks them, widest first; and the vector registers
# by the doubles each holds.
INSTRUCTION_SETS = (("avx512f", "AVX-512"), ("avx2", "AVX2"), ("avx", "AVX"), ("sse4.2", "SSE4.2"), ("sse2", "SSE2"))
REGISTER_DOUBLES = (("zmm", 8), ("ymm", 4), ("xmm", 2))


def cpu_model() -> str:
    """The CPU's model name as the operating system gives it (Linux: /proc/cpuinfo), else the platform's."""
    import platform

    try:
        with open("/proc/cpuinfo") as info:
            for line in info:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _add_float(a, b):
    for i in range(a.size):
        a[i] = a[i] * 0.5 + b[i]


def _add_int(a, b):
    for i in range(a.size):
        a[i] += b[i]


def _widest_register(loop, dtype) -> tuple[str, str]:
    """(the widest vector register, its instructions) of `loop` compiled for this process's target."""
    import numba
    import numpy as np

    compiled = numba.njit(loop)
    x = np.zeros(8, dtype=dtype)
    compiled(x, x)
    asm = "".join(compiled.inspect_asm().values())
    return next((r for r, _ in REGISTER_DOUBLES if f"%{r}" in asm), ""), asm


def target() -> dict:
    """What numba compiles the kernels for in this process: the CPU's model, the CPU name numba's
    code generator takes (with its features, its cache key), the widest instruction set they
    enable and the doubles a vectorised loop holds, from the registers of a small loop compiled
    for them (LLVM's tuning may keep an AVX-512 CPU to 256 bits). Features given as none
    (NUMBA_CPU_FEATURES empty: the CPU name's own) are read off an integer loop too: 256-bit
    integer vectors need AVX2, 512-bit ones AVX-512."""
    from numba.core.registry import cpu_target

    _, cpu_name, features = cpu_target.target_context.codegen().magic_tuple()
    enabled = {f[1:] for f in features.split(",") if f.startswith("+")}
    register, _ = _widest_register(_add_float, float)
    if enabled:
        name = next((label for feature, label in INSTRUCTION_SETS if feature in enabled), "unknown")
    else:
        integer, asm = _widest_register(_add_int, "int64")
        name = {"zmm": "AVX-512", "ymm": "AVX2"}.get(integer, "AVX" if register == "ymm" else "SSE2")
    return {"cpu": cpu_model(), "numba_cpu_name": cpu_name, "instruction_set": name,
            "vector_width_doubles": dict(REGISTER_DOUBLES).get(register, 1)}  # fmt: skip
