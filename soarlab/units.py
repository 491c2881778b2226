"""Unit conversion constants. soarlab is SI inside; feet and knots appear only at the JSBSim boundary."""

from __future__ import annotations

import math

FT_PER_M = 1.0 / 0.3048
M_PER_FT = 0.3048
KT_PER_MPS = 3600.0 / 1852.0
MPS_PER_KT = 1852.0 / 3600.0
LBF_PER_N = 1.0 / 4.4482216152605
N_PER_LBF = 4.4482216152605
LB_PER_KG = 1.0 / 0.45359237
KG_PER_LB = 0.45359237
SLUG_FT2_PER_KG_M2 = 1.0 / 1.3558179483314004
KG_M2_PER_SLUG_FT2 = 1.3558179483314004
FT2_PER_M2 = FT_PER_M**2
DEG_PER_RAD = 180.0 / math.pi
RAD_PER_DEG = math.pi / 180.0

G_MPS2 = 9.81
"""Gravity used by the point-mass model (MODELS.md §3)."""
RHO_SEA_LEVEL_KGPM3 = 1.225
"""ISA sea-level density (MODELS.md §3)."""
KG_PER_SLUG = KG_PER_LB * 9.80665 / M_PER_FT
"""One slug is the mass that one pound-force accelerates at 1 ft/s^2 (standard gravity 9.80665 m/s^2)."""
RHO_KGPM3_PER_SLUG_FT3 = KG_PER_SLUG / M_PER_FT**3
