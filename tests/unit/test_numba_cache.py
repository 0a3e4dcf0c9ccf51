"""The kernels' cache folder is named by their source (tolerance.numba_cache): a change to any
file a kernel may depend on (one that compiles with numba, one of the kernels' folder, a module
they import) starts a new cache; other files do not. The carried kernels are unpacked into a
new folder where numba loads them from another checkout's path, only when they match."""

import json
import os
import shutil
import subprocess
import sys
import tarfile

from hypothesis import given, settings
from hypothesis import strategies as st

from tolerance import numba_cache
from tolerance.numba_cache import CARRIED, MANIFEST, cache_folder, carry_in, carry_out, source_key, target_now
from tolerance.simd import CANONICAL_AVX2

# A kernel's file, a helper's it inlines (in a subpackage), a module of the kernels' folder
# that does not name numba, a constant it imports, and a file no kernel depends on.
FILES = {
    "kernel.py": "from numba import njit\nfrom pkg.units import G\n@njit(cache=True)\ndef double(x):\n    return 2.0 * x * G\n",
    "sub/helper.py": "from numba import njit\nROW = 8\n",
    "physics/rows.py": "ROW = 8\n",
    "units.py": "G = 1.0\n",
    "cli.py": "X = 1\n",
}
CPU = {"NUMBA_CPU_NAME": CANONICAL_AVX2[0], "NUMBA_CPU_FEATURES": CANONICAL_AVX2[1]}


def _package(root, changed=None, appended=""):
    """The files of FILES in a package named pkg, in `root` unless it is named so."""
    root = root if root.name == "pkg" else root / "pkg"
    for name, text in FILES.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text + (appended if name == changed else ""))
    return root


@settings(max_examples=20, deadline=None)
@given(changed=st.sampled_from(sorted(FILES)), text=st.text(alphabet="0123456789 xyz=", min_size=1, max_size=20))
def test_the_key_follows_the_files_kernels_depend_on_and_only_those(tmp_path_factory, changed, text):
    base = _package(tmp_path_factory.mktemp("a"))
    edited = _package(tmp_path_factory.mktemp("b"), changed, "# " + text + "\n")
    assert (source_key(base) != source_key(edited)) == (changed != "cli.py")


def test_a_moved_file_is_a_new_key(tmp_path):
    package = _package(tmp_path)
    before = source_key(package)
    (package / "sub" / "helper.py").rename(package / "helper.py")
    assert source_key(package) != before


def _cache_dir_seen_by_numba(env):
    code = "import tolerance, numba; print(numba.config.CACHE_DIR)"
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout.strip()


def test_numba_caches_in_the_sources_folder_unless_the_user_chose_one(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    assert _cache_dir_seen_by_numba(env) == str(cache_folder())
    assert _cache_dir_seen_by_numba({**env, "NUMBA_CACHE_DIR": str(tmp_path)}) == str(tmp_path)


def _call_kernel(root, cache):
    """In a fresh interpreter with `root` first on the path: pkg.kernel.double(3.0), and
    the kernels numba compiled and loaded for it."""
    code = ("from pkg.kernel import double\nprint(double(3.0), sum(double.stats.cache_misses.values()), "
            "sum(double.stats.cache_hits.values()))")  # fmt: skip
    env = {**os.environ, **CPU, "PYTHONPATH": str(root), "NUMBA_CACHE_DIR": str(cache)}
    value, compiled, loaded = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                             check=True).stdout.split()  # fmt: skip
    return float(value), int(compiled), int(loaded)


def test_carried_kernels_load_in_another_checkout_and_only_when_they_match(tmp_path, monkeypatch):
    """Compiled in one checkout, packed (carry_out), unpacked into a new folder of a copy at
    another path (carry_in): numba loads the kernel there and compiles nothing. An archive of
    another source, numba or target is left packed."""
    monkeypatch.setenv("NUMBA_CPU_NAME", CPU["NUMBA_CPU_NAME"])
    monkeypatch.setenv("NUMBA_CPU_FEATURES", CPU["NUMBA_CPU_FEATURES"])
    built, copy, carried = _package(tmp_path / "a" / "pkg"), tmp_path / "b" / "pkg", tmp_path / "carried"
    assert _call_kernel(built.parent, tmp_path / "cache-a") == (6.0, 1, 0)
    carried.mkdir()
    archive = carried / f"{CPU['NUMBA_CPU_NAME']}.tar.xz"
    assert carry_out(tmp_path / "cache-a", archive, target_now(built), package=built) == 2  # the index and the kernel
    shutil.copytree(built, copy, ignore=shutil.ignore_patterns("__pycache__"))
    for changed in ({"source_key": "0" * 16}, {"numba": "0.0"}, {"cpu_features": "+avx"}):
        stale = tmp_path / "stale" / archive.name
        stale.parent.mkdir(exist_ok=True)
        carry_out(tmp_path / "cache-a", stale, target_now(built) | changed, package=built)
        assert carry_in(tmp_path / "cache-stale", package=copy, carried=stale.parent) == 0
        assert not (tmp_path / "cache-stale").exists()
    assert carry_in(tmp_path / "cache-b", package=copy, carried=carried) == 2
    assert _call_kernel(copy.parent, tmp_path / "cache-b") == (6.0, 0, 1)
    (copy / "kernel.py").write_text(FILES["kernel.py"].replace("2.0", "3.0"))  # numba's own check still holds
    assert _call_kernel(copy.parent, tmp_path / "cache-b") == (9.0, 1, 0)


def test_the_package_carries_kernels_of_its_current_source():
    """The archive of the canonical AVX2 target was packed from these kernels' source (after a
    change to any of them, a first run compiles again: `python scripts/carry_kernels.py`, then
    commit tolerance/kernels/)."""
    archive = CARRIED / f"{CANONICAL_AVX2[0]}.tar.xz"
    with tarfile.open(archive) as tar:
        manifest = json.load(tar.extractfile(MANIFEST))
        names = tar.getnames()
    assert manifest["source_key"] == source_key(), "stale carried kernels: run python scripts/carry_kernels.py"
    assert (manifest["cpu_name"], manifest["cpu_features"]) == CANONICAL_AVX2
    for kernel in ("physics/trajectory._kernel", "physics/linear._linear_kernel", "physics/sixdof._sixdof_kernel"):
        assert any(name.startswith(kernel) and name.endswith(".nbc") for name in names), kernel
    assert numba_cache.numba_subfolder(numba_cache.PACKAGE / "physics").startswith("physics_")
