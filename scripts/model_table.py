"""Print the README's 6-DOF tables: both models on the check cases, and the critical
asymmetries of the 6-DOF with its step halved and its initial rates varied.

    python scripts/model_table.py [configs/reference-1969.yaml]
"""

import sys

from tolerance.reproduction import model_comparison
from tolerance.specs import VehicleConfig, load

path = sys.argv[1] if len(sys.argv) > 1 else "configs/reference-1969.yaml"
print(model_comparison(load(VehicleConfig, path, ["asymmetry.cn0=0", "asymmetry.cm0=0"])))
