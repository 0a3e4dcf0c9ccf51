from pathlib import Path

import pytest

from tolerance.campaign.runner import numba_threads  # noqa: F401 - the tests' way to set numba's threads
from tolerance.specs import VehicleConfig, load

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
REFERENCE = CONFIGS / "reference-1969.yaml"


@pytest.fixture(scope="session")
def reference() -> VehicleConfig:
    """The paper's reference vehicle with no aerodynamic asymmetry (the YAML's C_n0 removed)."""
    return load(VehicleConfig, REFERENCE, ["asymmetry.cn0=0", "asymmetry.cm0=0"])


