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
        self._inv_sphere = None

    @property
    def fused(self) -> bool:
        """Whether `step` is available: over `Exact` with an element-structured G (its two-pass step)."""
        return getattr(self.inner, "fused", False)

    def step(self, u, x, theta, v, omega, coupled, x0c, v0c, w0c, g, f_c):
        """`Exact.step` with lambda / r (see there); r per dof is one number per coupled sphere, which all its
        dofs share (`femdem.coupling.solver.relaxation_per_sphere`)."""
        if self._inv_sphere is None:
            inv = self._inv
            self._inv_sphere = inv if np.ndim(inv) == 0 else np.ascontiguousarray(inv[0:3 * len(coupled):3])
        return self.inner.step(u, x, theta, v, omega, coupled, x0c, v0c, w0c, g, f_c, inv_r=self._inv_sphere)

    def solve(self, g: np.ndarray) -> np.ndarray:
        out = self.inner.solve(g)
        out *= self._inv
        return out
