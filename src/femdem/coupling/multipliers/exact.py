r"""``exact``: the seed's displacement-level multipliers (§3.2), S lambda = g solved exactly.

S = dt^2 (D + G W G^T) with D = M_c^-1 (diagonal, coupled spheres) and W = M_u^-1 (diagonal, FE dofs). Its
sparsity is that of "spheres sharing an FE node": with FE elements several sphere diameters long a sphere
shares nodes with hundreds of others, and a direct factorisation of the 6 n_dr x 6 n_dr matrix fills in badly
(218 s and 0.4 s per solve for n_dr = 2388 spheres in 5 x 5 x 5 hex8 elements, docs/coupling.md §5). The same
solution comes from the Woodbury identity, which only factorises a matrix of the size of the overlap's FE dofs::

    S^-1 = dt^-2 [D^-1 - D^-1 G_r Q^-1 G_r^T D^-1],      Q = M_r + G_r^T D^-1 G_r

(G_r: the columns of G of the FE dofs that touch a coupled sphere, M_r their masses). Q is the mass matrix of
the constrained overlap (FE masses plus the sphere masses interpolated to the nodes), with the node-to-node
sparsity of an FE matrix; it is factorised once by sparse LU and every step costs two mat-vecs with G and one
pair of triangular solves. ``direct=True`` factorises S itself (small systems, tests).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from femdem.coupling.multipliers import ConstraintSystem, Multiplier


class Exact(Multiplier):
    name = "exact"

    def __init__(self, system: ConstraintSystem, *, direct: bool = False):
        self.direct = direct
        if direct:
            self._lu = splu(system.matrix())
            return
        G = system.G.tocsc()
        cols = np.flatnonzero(np.diff(G.indptr) > 0)
        self._Gr = G[:, cols].tocsr()
        self._GrT = self._Gr.T.tocsr()
        self._mc = 1.0 / system.de_inv_mass
        Q = sp.diags(1.0 / system.fe_inv_mass[cols]) + self._GrT @ sp.diags(self._mc) @ self._Gr
        self._lu = splu(Q.tocsc())
        self._inv_dt2 = 1.0 / system.dt**2

    def solve(self, g: np.ndarray) -> np.ndarray:
        if self.direct:
            return self._lu.solve(g)
        y = self._mc * g
        z = self._lu.solve(self._GrT @ y)
        return (y - self._mc * (self._Gr @ z)) * self._inv_dt2
