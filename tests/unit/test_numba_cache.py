"""The kernels' cache folder is named by their source (tolerance.numba_cache): a change to any
file that uses numba, the inlined helpers' files too, starts a new cache; other files do not."""

import os
import subprocess
import sys

from hypothesis import given, settings
from hypothesis import strategies as st

from tolerance.numba_cache import cache_folder, source_key


# A kernel's file, a helper's it inlines (in a subpackage) and a file that does not use numba.
FILES = {"kernel.py": "from numba import njit\nK = 1\n", "sub/helper.py": "import numba\nROW = 8\n", "cli.py": "X = 1\n"}


def _package(root, changed=None, appended=""):
    for name, text in FILES.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text + (appended if name == changed else ""))
    return root


@settings(max_examples=20, deadline=None)
@given(changed=st.sampled_from(sorted(FILES)), text=st.text(alphabet="0123456789 xyz=", min_size=1, max_size=20))
def test_the_key_follows_the_files_that_use_numba_and_only_those(tmp_path_factory, changed, text):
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
