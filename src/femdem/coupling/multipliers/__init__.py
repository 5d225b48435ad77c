r"""Lagrange-multiplier solvers of the displacement-level constraint system (docs/coupling.md §3).

Every variant answers one question: given the residuals g = [g^d; g^theta] of the trial displacements
(6 n_dr values, 3 n_dr with translations only), which multipliers lambda [N, N m] to apply? The system that an
exact solution satisfies is (`ConstraintSystem.matrix`)::

    S lambda = g,      S = dt^2 (M_c^-1 + G M_u^-1 G^T),      G = [K; H]

with M_c the (1 - alpha)-weighted masses and inertias of the coupled spheres (per dof) and M_u the
alpha-weighted FE nodal masses (per dof).

========================  ======================================================================
name                      multipliers
========================  ======================================================================
``exact``                 S lambda = g exactly (Woodbury, overlap Cholesky; `exact.Exact`)
``diagonal``              lambda = g / rowsum(S) (`diagonal.Diagonal`)
``relaxed``               exact / r (`relaxed.Relaxed`)
``relaxed_diagonal``      diagonal / r
``penalty``               lambda = kappa g, kappa_j = 1 / (r dt^2 rowsum_j) per dof (`penalty.Penalty`)
``penalty_min``           the same with the constant coefficient min_j kappa_j
========================  ======================================================================
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from femdem.errors import InputError


@dataclass(frozen=True, eq=False)
class ConstraintSystem:
    """What every multiplier variant is built from.

    Attributes
    ----------
    G : (n_c, 3 n_nodes) CSR, stacked [K; H] (or K alone with translations only)
    fe_inv_mass : (3 n_nodes,) 1 / M_u per FE dof [1/kg]
    de_inv_mass : (n_c,) 1 / m_j (translations) and 1 / J_j (rotations) per constrained dof
    dt : time step [s]
    relaxation : r, the divisor of the relaxed variants: one number, or one per row (a relaxation profile)
    n_translation : the first n_translation rows are translations (3 n_dr), the rest rotations
    """

    G: sp.csr_matrix
    fe_inv_mass: np.ndarray
    de_inv_mass: np.ndarray
    dt: float
    relaxation: float | np.ndarray = 1.0
    n_translation: int = -1
    ops: object = None       #: optional fast G (matvec / rmatvec, `coupling.operators.StructuredG`)

    def matrix(self) -> sp.csc_matrix:
        """S = dt^2 (diag(de_inv_mass) + G diag(fe_inv_mass) G^T), sparse symmetric positive definite."""
        G = self.G
        S = sp.diags(self.de_inv_mass) + (G @ sp.diags(self.fe_inv_mass) @ G.T)
        return (self.dt**2 * S).tocsc()


class Multiplier(abc.ABC):
    """Interface: ``name`` and ``solve(g) -> lambda`` (flat arrays of the constrained dofs)."""

    name = "multiplier"

    @abc.abstractmethod
    def solve(self, g: np.ndarray) -> np.ndarray:
        """Multipliers for the constraint residuals `g`."""


def make_multiplier(name: str, system: ConstraintSystem) -> Multiplier:
    """The variant called `name` (see the module docstring) for `system`."""
    from femdem.coupling.multipliers.diagonal import Diagonal
    from femdem.coupling.multipliers.exact import Exact
    from femdem.coupling.multipliers.penalty import Penalty
    from femdem.coupling.multipliers.relaxed import Relaxed

    builders = {
        "exact": lambda: Exact(system),
        "diagonal": lambda: Diagonal(system),
        "relaxed": lambda: Relaxed(Exact(system), system.relaxation),
        "relaxed_diagonal": lambda: Relaxed(Diagonal(system), system.relaxation),
        "penalty": lambda: Penalty(system, constant=False),
        "penalty_min": lambda: Penalty(system, constant=True),
    }
    if name not in builders:
        raise InputError(f"coupling.multiplier = {name!r}: must be one of {', '.join(builders)}")
    r = np.asarray(system.relaxation, dtype=float)
    if r.ndim > 1 or (r.ndim == 1 and r.shape[0] != system.G.shape[0]):
        raise ValueError(f"relaxation: one number or one per row of G ({system.G.shape[0]}), not shape {r.shape}")
    if not np.all(r >= 1.0):
        raise InputError(f"coupling.relaxation = {r.min():g}: must be >= 1")
    return builders[name]()


NAMES = ("exact", "diagonal", "relaxed", "relaxed_diagonal", "penalty", "penalty_min")
