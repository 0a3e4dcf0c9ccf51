"""Print the README's table: every number of the 1969 paper beside ours.

    python scripts/paper_table.py [configs/reference-1969.yaml]
"""

import sys

from tolerance.reproduction import analytical_rows, markdown
from tolerance.specs import VehicleConfig, load

path = sys.argv[1] if len(sys.argv) > 1 else "configs/reference-1969.yaml"
config = load(VehicleConfig, path, ["asymmetry.cn0=0", "asymmetry.cm0=0"])
print(markdown(analytical_rows(config)))
