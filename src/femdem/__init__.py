"""femdem: combined finite/discrete element simulation of concrete under severe impact.

SI units everywhere (m, kg, s, N, Pa, J).
"""

import os as _os

__version__ = "0.1.0"

# OpenMP threads that spin while they wait (libgomp's default) lose several times over when the cores are shared
# with other jobs (measured here: 5-10x slower packing and DEM steps). Passive waiting costs nothing measurable.
# Set before numba starts its threading layer; a user's own setting is kept.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
