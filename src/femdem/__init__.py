"""femdem: combined finite/discrete element simulation of concrete under severe impact.

SI units everywhere (m, kg, s, N, Pa, J).
"""

import os as _os

__version__ = "0.1.0"

# OpenMP threads that spin while they wait (libgomp's default) lose several times over when the cores are shared
# with other jobs (measured here: 5-10x slower packing and DEM steps). Passive waiting costs nothing measurable.
# Set before numba starts its threading layer; a user's own setting is kept.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
# The parallel work is numba's; OpenBLAS threads of a vector dot product (the multiplier work, energies) competing
# with numba's workers stalled a 20 us product to 13 ms per step in the coupled solver. One BLAS thread, unless the
# user sets it (only effective when femdem is imported before numpy, as the CLI does).
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

# Numba's cache keys a kernel on its own file only; femdem's kernels inline helpers from other files, so a cache
# could outlive a change to them. Stamp every femdem kernel's cache with a digest of the whole package
# (`femdem.jit_cache`); before any femdem module defines a kernel.
from femdem.jit_cache import guard as _guard  # noqa: E402

_guard(_os.path.dirname(__file__))
