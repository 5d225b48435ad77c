"""``relaxed`` (seed §3.3): the multipliers of another variant divided by r before the correction.

Each step then removes only 1/r of the displacement mismatch; the rest stays in the constraint and is met later
(a displacement-level constraint cannot drift). The seed's best r is the number of DE layers across the overlap
(`Bridging.de_layers`, the default). r may also be one number per constrained dof (a relaxation profile across
the overlap, `femdem.coupling.solver.relaxation_per_sphere`).
"""

from __future__ import annotations

import numpy as np

from femdem.coupling.multipliers import Multiplier


class Relaxed(Multiplier):
    def __init__(self, inner: Multiplier, relaxation: float):
        self.inner = inner
        self.relaxation = relaxation if np.ndim(relaxation) else float(relaxation)
        self._inv = 1.0 / np.asarray(relaxation, dtype=float) if np.ndim(relaxation) else 1.0 / self.relaxation
        self.name = "relaxed" if inner.name == "exact" else f"relaxed_{inner.name}"

    def solve(self, g: np.ndarray) -> np.ndarray:
        out = self.inner.solve(g)
        out *= self._inv
        return out
