from contextlib import contextmanager
from pathlib import Path

import pytest

from tolerance.specs import VehicleConfig, load

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
REFERENCE = CONFIGS / "reference-1969.yaml"


@pytest.fixture(scope="session")
def reference() -> VehicleConfig:
    """The paper's reference vehicle with no aerodynamic asymmetry (the YAML's C_n0 removed)."""
    return load(VehicleConfig, REFERENCE, ["asymmetry.cn0=0", "asymmetry.cm0=0"])


@contextmanager
def numba_threads(n: int):
    """numba's kernels on n threads inside the block, on as many as before after it."""
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(n)
    try:
        yield
    finally:
        numba.set_num_threads(before)
