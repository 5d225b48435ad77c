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
pair of triangular solves (SuperLU's factors applied by a Numba kernel: the wrapper's own overhead was most of the
step). ``direct=True`` factorises S itself (small systems, tests).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from numba import njit

from femdem.coupling.kernels import csr_matvec, lu_solve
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
        self._y = np.empty(G.shape[0])
        self._b = np.empty(len(cols))
        self._out = np.empty(G.shape[0])
        self._ops = system.ops
        self._cols = cols
        self._full = np.zeros(G.shape[1])
        L, U = self._lu.L.tocsc(), self._lu.U.tocsc()
        self._factors = (L.indptr, L.indices, L.data, U.indptr, U.indices, U.data,
                         self._lu.perm_r.astype(np.int64), self._lu.perm_c.astype(np.int64))
        self._z = np.empty(len(cols))
        self._work = np.empty(len(cols))

    def solve(self, g: np.ndarray) -> np.ndarray:
        if self.direct:
            return self._lu.solve(g)
        y, out = self._y, self._out
        np.multiply(self._mc, g, out=y)
        if self._ops is not None:         # element-structured G: scatter, solve on the overlap dofs, gather
            self._ops.rmatvec(y, self._full)
            f = self._factors
            _solve_overlap(f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], self._cols, self._full, self._b, self._z,
                           self._work)
            self._ops.matvec(self._full, out)
        else:
            Gr, GrT = self._Gr, self._GrT
            csr_matvec(GrT.indptr, GrT.indices, GrT.data, y, self._b)
            z = self._lu.solve(self._b)
            csr_matvec(Gr.indptr, Gr.indices, Gr.data, z, out)
        out *= self._mc
        np.subtract(y, out, out=out)
        out *= self._inv_dt2
        return out


@njit(cache=True)
def _solve_overlap(l_ptr, l_idx, l_val, u_ptr, u_idx, u_val, perm_r, perm_c, cols, full, b, z, work):
    """full <- Q^-1 full restricted to the overlap dofs `cols` (zero elsewhere)."""
    for k in range(cols.shape[0]):
        b[k] = full[cols[k]]
    lu_solve(l_ptr, l_idx, l_val, u_ptr, u_idx, u_val, perm_r, perm_c, b, work, z)
    full[:] = 0.0
    for k in range(cols.shape[0]):
        full[cols[k]] = z[k]
