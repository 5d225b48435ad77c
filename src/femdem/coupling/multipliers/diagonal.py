"""``diagonal``: Xiao & Belytschko's row-sum lumping of S (seed §3.2, end): lambda_j = g_j / sum_l S_jl.

Row sums are taken within each physical block: a row of [A B] adds A_jl [1/kg] to B_jl [1/(kg m)], which is
not a sum of like quantities, and on the first test case (2388 spheres, 6 mm hex8) the full row sums of a third
of the rows were negative, dominated by B, and the run blew up. So::

    A~_jj = dt^2 (1/m_j + (K W K^T 1)_j),      D~_jj = dt^2 (1/J_j + (H W H^T 1)_j),      B, C dropped

computed by mat-vecs, without assembling S. The h blocks hold shape-function gradients of both signs, so a row
sum of D can still be small or negative: every lumped diagonal is checked, and a row whose sum is not positive
falls back to the diagonal entry S_jj (> 0: S is positive definite) with a warning.
"""

from __future__ import annotations

import warnings

import numpy as np

from femdem.coupling.multipliers import ConstraintSystem, Multiplier


def lumped_compliance(system: ConstraintSystem, what: str = "diagonal") -> np.ndarray:
    """Row sums of S / dt^2, with the diagonal entry where a row sum is not positive."""
    G = system.G
    nt = system.n_translation if system.n_translation >= 0 else G.shape[0]
    rows = system.de_inv_mass.copy()
    for part in (slice(0, nt), slice(nt, G.shape[0])):
        B = G[part]
        if B.shape[0]:
            rows[part] += B @ (system.fe_inv_mass * (B.T @ np.ones(B.shape[0])))
    bad = ~(rows > 0.0)
    if bad.any():
        warnings.warn(f"coupling.multiplier = {what}: {int(bad.sum())} of {len(rows)} row sums are not positive; "
                      "using the diagonal entry there", RuntimeWarning, stacklevel=3)
        diag = system.de_inv_mass + np.asarray(G.multiply(G) @ system.fe_inv_mass).ravel()
        rows = np.where(bad, diag, rows)
    return rows


class Diagonal(Multiplier):
    name = "diagonal"

    def __init__(self, system: ConstraintSystem):
        self.positive = True
        self._inv = 1.0 / (system.dt**2 * lumped_compliance(system))
        self._out = np.empty_like(self._inv)

    def solve(self, g: np.ndarray) -> np.ndarray:
        np.multiply(g, self._inv, out=self._out)
        return self._out
