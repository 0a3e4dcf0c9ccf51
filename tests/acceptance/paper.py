"""The 1969 paper's published figures for its reference vehicle, which the acceptance tests hold
the analytical program to (and docs/reference-vehicle.md quotes): no imports, so the docs check
reads them without loading the models."""

T_MAX_Q_S = 35.0  # time of max dynamic pressure, s
P_CR_MAX_Q_RAD_S = 41.0  # critical (resonant) roll rate at max q, rad/s
DELTA_P_MAX_Q_RAD_S = 33.0  # roll-rate change by max q of a vehicle just locked in, rad/s
CN0_CRITICAL = 0.000260  # in-plane critical trim asymmetry (c.g. offset along y)
CM0_CRITICAL = -0.000520  # out-of-plane critical trim asymmetry
OUT_OVER_IN = 2.0  # |C_m0 critical| / C_n0 critical
CN0_CRITICAL_SIXDOF = 0.000290  # the paper's 6-DOF critical C_n0 (its Fig. 5 case): quoted, not held (docs/reference-vehicle.md)
CM0_CRITICAL_SIXDOF = -0.000580  # the paper's 6-DOF critical C_m0: quoted, not held (as above)
DELTA0_CRITICAL_DEG = 0.715  # the paper's critical in-plane trim angle delta'_0 (Eq. 23), deg (scripts/paper_table.py)
