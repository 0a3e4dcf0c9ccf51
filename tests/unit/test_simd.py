"""numba's target: the canonical AVX2 CPU on a host with its features and no AVX-512, else the
host's features without the preference for 256-bit vectors, unless the user chose the target
(tolerance.simd)."""

import json
import os
import subprocess
import sys

import llvmlite.binding as llvm
import pytest

from tolerance import simd

USER_CHOICES = ("NUMBA_CPU_FEATURES", "NUMBA_CPU_NAME", "NUMBA_ENABLE_AVX")


def _clean_environment():
    return {k: v for k, v in os.environ.items() if k not in USER_CHOICES}


def _expected_target(features: str) -> tuple[str, str]:
    """(CPU name, features) tolerance chooses for a host of `features` (LLVM's flattened list)."""
    enabled = {f[1:] for f in features.split(",") if f.startswith("+")}
    cpu, canonical = simd.CANONICAL_AVX2
    if "avx512f" not in enabled and enabled >= {f[1:] for f in canonical.split(",")}:
        return cpu, canonical
    return llvm.get_host_cpu_name(), f"{features},{simd.FULL_WIDTH}"


def test_numba_compiles_for_the_chosen_target_once_tolerance_is_imported():
    """In a fresh interpreter, importing tolerance before numba gives numba's code generator
    (whose CPU name and features are also its cache key) the target of _expected_target."""
    code = ("import tolerance, numba\nfrom numba.core.registry import cpu_target\n"
            "print(*cpu_target.target_context.codegen().magic_tuple()[1:])")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], env=_clean_environment(), capture_output=True, text=True, check=True)
    assert tuple(out.stdout.split()) == _expected_target(llvm.get_host_cpu_features().flatten())


@pytest.mark.parametrize("host, canonical", [
    ("+avx,+avx2,+bmi,+bmi2,+cx16,+f16c,+fma,+lzcnt,+movbe,+popcnt,+sahf,+sse3,+sse4.1,+sse4.2,+ssse3,+xsave,+adx", True),
    ("+avx,+avx2,+bmi,+bmi2,+cx16,+f16c,+fma,+lzcnt,+movbe,+popcnt,+sahf,+sse3,+sse4.1,+sse4.2,+ssse3,+xsave,+avx512f", False),
    ("+avx,-avx2,+bmi,+bmi2,+cx16,+f16c,+fma,+lzcnt,+movbe,+popcnt,+sahf,+sse3,+sse4.1,+sse4.2,+ssse3,+xsave", False),
    ("+avx,+avx2,+bmi,+cx16,+f16c,+fma,+lzcnt,+movbe,+popcnt,+sahf,+sse3,+sse4.1,+sse4.2,+ssse3,+xsave", False),
])  # fmt: skip
def test_an_avx2_host_without_avx512_compiles_for_the_canonical_cpu(monkeypatch, host, canonical):
    """Every x86-64-v3 feature and no AVX-512: the canonical CPU and features (one cache key for
    all such hosts); AVX-512, or a feature missing: the host's own, less the 256-bit preference."""
    for name in USER_CHOICES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.delitem(sys.modules, "numba", raising=False)  # as when tolerance is imported first
    monkeypatch.setattr(llvm, "get_host_cpu_features", lambda: type("F", (), {"flatten": lambda self: host})())
    simd.choose_target()
    chosen = (os.environ.get("NUMBA_CPU_NAME"), os.environ["NUMBA_CPU_FEATURES"])
    assert chosen == (simd.CANONICAL_AVX2 if canonical else (None, f"{host},{simd.FULL_WIDTH}"))


def test_after_numba_the_width_is_numbas_and_the_workers_compile_the_same():
    """numba imported before tolerance keeps its code generator's features; the setting its
    workers inherit names the same ones (else each worker compiles kernels of its own)."""
    code = ("import numba, tolerance, os\nfrom numba.core.registry import cpu_target\n"
            "print(cpu_target.target_context.codegen().magic_tuple()[2])\nprint(os.environ['NUMBA_CPU_FEATURES'])")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], env=_clean_environment(), capture_output=True, text=True, check=True)
    codegen, inherited = out.stdout.split()
    assert codegen == inherited == llvm.get_host_cpu_features().flatten()


@pytest.mark.parametrize("choice", USER_CHOICES)
def test_a_target_the_user_chose_is_left_alone(monkeypatch, choice):
    for name in USER_CHOICES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv(choice, "generic" if choice == "NUMBA_CPU_NAME" else "0")
    simd.choose_target()
    assert os.environ[choice] == ("generic" if choice == "NUMBA_CPU_NAME" else "0")
    assert choice == "NUMBA_CPU_FEATURES" or "NUMBA_CPU_FEATURES" not in os.environ


def test_without_a_choice_the_target_is_the_hosts_rule(monkeypatch):
    for name in USER_CHOICES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.delitem(sys.modules, "numba", raising=False)  # as when tolerance is imported first
    simd.choose_target()
    cpu, features = _expected_target(llvm.get_host_cpu_features().flatten())
    assert os.environ["NUMBA_CPU_FEATURES"] == features
    assert os.environ.get("NUMBA_CPU_NAME", llvm.get_host_cpu_name()) == cpu


@pytest.mark.parametrize("cpu, instruction_set, width", [("haswell", "AVX2", 4), ("sandybridge", "AVX", 4), ("generic", "SSE2", 2)])
def test_the_target_names_the_instruction_set_and_width_numba_compiles_for(cpu, instruction_set, width):
    """simd.target, in a process told to compile for another CPU (NUMBA_CPU_NAME, its own features):
    the CPU name, the instruction set it enables and the width of a vectorised loop's registers
    (tolerance bench reports them)."""
    env = {**_clean_environment(), "NUMBA_CPU_NAME": cpu, "NUMBA_CPU_FEATURES": ""}
    code = "import json, tolerance.simd as s; print(json.dumps(s.target()))"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    found = json.loads(out.stdout)
    assert (found["numba_cpu_name"], found["instruction_set"], found["vector_width_doubles"]) == (cpu, instruction_set, width)
    assert found["cpu"] == simd.cpu_model()


def test_the_hosts_target_is_read_from_its_features():
    """In this process (the host's features, or the user's): the instruction set is the widest
    feature enabled, and AVX2 or wider vectorises 4 doubles or more."""
    found = simd.target()
    features = set(cpu_target_features().split(","))
    expected = next((label for feature, label in simd.INSTRUCTION_SETS if f"+{feature}" in features), "unknown")
    assert found["instruction_set"] == expected
    assert found["vector_width_doubles"] >= (4 if expected in ("AVX2", "AVX-512") else 2)


def cpu_target_features() -> str:
    from numba.core.registry import cpu_target

    return cpu_target.target_context.codegen().magic_tuple()[2]
