"""Unit conversions at the boundaries. The physics works in the paper's units: ft, slug, lb, s, rad."""

import math

M_PER_FT = 0.3048
FT_PER_M = 1.0 / M_PER_FT
KG_PER_SLUG = 14.5939029372
SLUG_FT3_PER_KG_M3 = M_PER_FT**3 / KG_PER_SLUG
RAD_PER_DEG = math.pi / 180.0
STANDARD_GRAVITY_FT_S2 = 9.80665 * FT_PER_M  # 32.174 ft/s^2
