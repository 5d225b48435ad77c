r"""``penalty`` / ``penalty_min``: the seed's equivalent penalty method (§3.3).

Penalty forces on the trial mismatch g = d~ - K u~ (the displacements of the penalty terms are those of the
trial step, as the seed says): the sphere gets -kappa g, the FE nodes G^T kappa g, i.e. lambda = kappa g with

    kappa_j = 1 / (r dt^2 c_j)  [N/m, N m/rad],      c_j = 1/m_j + (K M_u^-1 K^T 1)_j  (rotations: 1/J_j + (H M_u^-1 H^T 1)_j)

per dof (``penalty``; r_j per dof with a relaxation profile), or the constant coefficient min_j kappa_j (``penalty_min``; one for the translations, one for the rotations). ``penalty`` equals ``relaxed_diagonal`` to round-off (tested), which is the
seed's statement that the two are the same method (the equivalence is algebraic: lambda = g / (r dt^2 c)).
"""

from __future__ import annotations

import numpy as np

from femdem.coupling.multipliers import ConstraintSystem, Multiplier
from femdem.coupling.multipliers.diagonal import lumped_compliance


class Penalty(Multiplier):
    def __init__(self, system: ConstraintSystem, *, constant: bool = False):
        # compliance of the spring between sphere dof j and the FE field: its own plus that of the FE nodes,
        # which share their mass with every sphere in their support
        c = lumped_compliance(system, "penalty")
        self.kappa = 1.0 / (system.relaxation * system.dt**2 * c)
        if constant:   # one coefficient for the translations [N/m], one for the rotations [N m/rad]
            nt = system.n_translation if system.n_translation >= 0 else len(c)
            for part in (slice(0, nt), slice(nt, None)):
                if len(self.kappa[part]):
                    self.kappa[part] = self.kappa[part].min()
        self.name = "penalty_min" if constant else "penalty"
        self._out = np.empty_like(self.kappa)

    def solve(self, g: np.ndarray) -> np.ndarray:
        np.multiply(self.kappa, g, out=self._out)
        return self._out
