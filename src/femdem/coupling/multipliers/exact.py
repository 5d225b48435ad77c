r"""``exact``: the seed's displacement-level multipliers (§3.2), S lambda = g solved exactly.

S = dt^2 (D + G W G^T) with D = M_c^-1 (diagonal, coupled spheres) and W = M_u^-1 (diagonal, FE dofs). Its
sparsity is that of "spheres sharing an FE node": with FE elements several sphere diameters long a sphere
shares nodes with hundreds of others, and a direct factorisation of the 6 n_dr x 6 n_dr matrix fills in badly
(218 s and 0.4 s per solve for n_dr = 2388 spheres in 5 x 5 x 5 hex8 elements, docs/coupling.md §4). The same
solution comes from the Woodbury identity, which only factorises a matrix of the size of the overlap's FE dofs::

    S^-1 = dt^-2 [D^-1 - D^-1 G_r Q^-1 G_r^T D^-1],      Q = M_r + G_r^T D^-1 G_r

(G_r: the columns of G of the nodes of the coupled spheres' elements, all 3 dofs, M_r their masses). Q is the
mass matrix of the constrained overlap (FE masses plus the sphere masses interpolated to the nodes), SPD, with
the node-to-node sparsity of an FE matrix. It is factorised once, Q = L L^T, by `cholesky.Cholesky` in a
fill-reducing order of the overlap nodes (minimum degree; a node's 3 dofs kept together). Each step is one Numba
call: y = D^-1 g scattered through G_r^T straight into the permuted right-hand side, the two triangular solves,
G_r z gathered back, lambda = dt^-2 D^-1 (g - G_r z); no allocation, no Python-level work.
``direct=True`` factorises S itself with SuperLU (small systems, tests).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit
from scipy.sparse.linalg import splu

from femdem.coupling.kernels import CONTRACT, g_at, gt_add
from femdem.coupling.multipliers import ConstraintSystem, Multiplier
from femdem.coupling.multipliers.cholesky import Cholesky, node_ordering, sn_solve
from femdem.dem.prefetch import prefetch_row


def overlap_nodes(system: ConstraintSystem) -> np.ndarray:
    """Sorted FE nodes that a coupled sphere's row of G touches (with `ops`: every node of their elements)."""
    G = system.G.tocsc()
    nodes = np.flatnonzero(np.diff(G.indptr) > 0) // 3
    if system.ops is not None:
        nodes = np.concatenate([nodes, np.asarray(system.ops.nodes).ravel()])
    return np.unique(nodes).astype(np.int64)


def overlap_matrix(system: ConstraintSystem, nodes: np.ndarray) -> sp.csc_matrix:
    """Q = M_r + G_r^T D^-1 G_r on the 3 dofs of each of `nodes` (dof 3 k + c of node nodes[k])."""
    dofs = (3 * nodes[:, None] + np.arange(3)).ravel()
    Gr = system.G.tocsc()[:, dofs]
    Q = sp.diags(1.0 / system.fe_inv_mass[dofs]) + Gr.T @ sp.diags(1.0 / system.de_inv_mass) @ Gr
    return Q.tocsc()


class Exact(Multiplier):
    name = "exact"

    def __init__(self, system: ConstraintSystem, *, direct: bool = False):
        self.direct = direct
        if direct:
            self._lu = splu(system.matrix())
            return
        nodes = overlap_nodes(system)
        Q = overlap_matrix(system, nodes)
        nr = len(nodes)
        coo = Q.tocoo()
        node_pattern = sp.csr_matrix((np.ones(coo.nnz), (coo.row // 3, coo.col // 3)), shape=(nr, nr))
        node_order = node_ordering(node_pattern)                      # node_order[q]: local node at slot q
        order = (3 * node_order[:, None] + np.arange(3)).ravel()
        self.factor = Cholesky(Q, order)
        self.n_overlap_nodes = nr
        slot = np.empty(nr, np.int64)
        slot[node_order] = 3 * np.arange(nr)                          # first permuted dof of each local node
        self._mc = 1.0 / system.de_inv_mass
        self._de_inv = np.ascontiguousarray(system.de_inv_mass, dtype=float)
        self._inv_dt2 = 1.0 / system.dt**2
        self._b = np.empty(3 * nr)
        self._out = np.empty(system.G.shape[0])
        self._ops = system.ops
        if self._ops is not None:                                     # element-structured G
            local = np.searchsorted(nodes, np.asarray(self._ops.nodes))
            self._slot = np.ascontiguousarray(slot[local] // 3)       # (n_dr, npe) node slots in the factor's order
            self._nodes, self._node_slot = nodes, slot                # for `step`
            self._node_mass = 1.0 / system.fe_inv_mass[3 * nodes]
            self._dt = float(system.dt)
            self._node_inv_mass = system.fe_inv_mass[3 * nodes].copy()
            self._us = np.empty((nr, 3))                              # u of the overlap nodes, by slot
            self._acc = np.empty((nr, 3))                             # G^T lambda by slot (relaxation profile)
            self._inv_r = np.ones(1)
            n_c = self._ops.N.shape[0]
            rows = [3 * np.arange(n_c)]                               # a sphere's 3 translation dofs share m and 1/m
            if system.G.shape[0] > 3 * n_c:                           # ... its 3 rotation dofs I and 1/I
                rows.append(3 * n_c + 3 * np.arange(n_c))
            # per sphere (m, I, 1/m, 1/I): the values of mc and de_inv, read once per sphere instead of per dof
            sm = np.zeros((n_c, 4))
            for k, r in enumerate(rows):
                sm[:, k], sm[:, 2 + k] = self._mc[r], self._de_inv[r]
            self._sphere_mass = sm
        else:                                                         # CSR G with columns in the factor's order
            perm_dof = np.empty(3 * nr, np.int64)
            perm_dof[order] = np.arange(3 * nr)
            dofs = (3 * nodes[:, None] + np.arange(3)).ravel()
            Gp = system.G.tocsc()[:, dofs].tocoo()
            Gp = sp.csr_matrix((Gp.data, (Gp.row, perm_dof[Gp.col])), shape=Gp.shape)
            Gp.sort_indices()
            GpT = Gp.T.tocsr()
            GpT.sort_indices()
            self._csr = (Gp.indptr.astype(np.int64), Gp.indices.astype(np.int64), Gp.data,
                         GpT.indptr.astype(np.int64), GpT.indices.astype(np.int64), GpT.data)
            self._y = np.empty(system.G.shape[0])

    @property
    def fused(self) -> bool:
        """Whether `step` is available (element-structured G, not ``direct``)."""
        return not self.direct and self._ops is not None

    def step(self, u, x, theta, v, omega, coupled, x0c, v0c, w0c, g, f_c, inv_r=None):
        """Steps (3)-(5) of `femdem.coupling.solver` in two passes over the coupled spheres instead of four.

        The same results as ``residual_structured -> solve -> correct_fe_structured -> correct_spheres`` to
        round-off, using G^T lambda = dt^-2 M_r z (Woodbury: G_r^T D^-1 (g - G_r z) = b - (Q - M_r) z = M_r z):
        the FE correction is u_r += z and needs no pass over the spheres. Pass 1 computes the residual g and
        scatters b = G_r^T D^-1 g, pass 2 gathers G_r z, sets lambda and corrects the spheres.

        u : (n_nodes, 3) trial displacements, corrected in place; x, theta, v, omega : sphere arrays (trial),
        corrected in place; coupled, x0c : the coupled spheres and their reference positions; v0c, w0c : their
        v(t - dt/2), omega(t - dt/2); g : (n_c,) out, the residuals; f_c : (n_nodes, 3) out, G^T lambda (written
        at the overlap nodes only: zero elsewhere on entry, as left by earlier calls).
        inv_r : the ``relaxed`` variant's 1 / r, one number (the multipliers lambda / r; the FE correction is then
        u_r += z / r, still no pass) or one per coupled sphere (a relaxation profile: G^T (lambda / r) is then
        scattered in pass 2). None: exact.
        Returns (lambda, work of the multipliers on the spheres [J]).
        """
        f, sn, o = self.factor, self.factor.sn, self._ops
        if inv_r is None or np.ndim(inv_r) == 0:
            self._inv_r[:1] = 1.0 if inv_r is None else inv_r
            inv_r, uniform = self._inv_r[:1], True
        else:
            uniform = False
        work = _exact_step(self._slot, o.N, o.dNdx, u, x, theta, v, omega, coupled, x0c, v0c, w0c,
                           self._sphere_mass, self._dt, self._node_slot, self._nodes, self._node_mass,
                           self._node_inv_mass, sn[0], sn[1], sn[2], sn[3], sn[4], f.inv_diag, f.tmp, f.acc,
                           self._b, self._us, inv_r, uniform, self._acc, g, self._out, f_c)
        return self._out, work

    def solve(self, g: np.ndarray) -> np.ndarray:
        if self.direct:
            return self._lu.solve(g)
        f = self.factor
        sn = f.sn
        if self._ops is not None:
            o = self._ops
            _solve_structured(self._slot, o.N, o.dNdx, g, self._mc, self._inv_dt2,
                              sn[0], sn[1], sn[2], sn[3], sn[4], f.inv_diag, f.tmp, f.acc, self._b, self._out)
        else:
            c = self._csr
            _solve_csr(c[0], c[1], c[2], c[3], c[4], c[5], g, self._mc, self._inv_dt2,
                       sn[0], sn[1], sn[2], sn[3], sn[4], f.inv_diag, f.tmp, f.acc, self._y, self._b, self._out)
        return self._out


@njit(cache=True, fastmath=CONTRACT)
def _solve_structured(slot, N, dNdx, g, mc, inv_dt2, first, rptr, rows, off, blocks, inv_diag, tmp, acc, b, out):
    """out = S^-1 g by Woodbury; G per sphere (its element's N, grad N), slot[j, a] = the factor's slot of node a
    of sphere j's element (its permuted dofs are 3 slot .. 3 slot + 2)."""
    n = N.shape[0]
    rot = g.shape[0] > 3 * n
    b[:] = 0.0
    b3 = b.reshape((b.shape[0] // 3, 3))     # the same memory, one row per node slot
    for j in range(n):                       # b = G_r^T D^-1 g, in the factor's order
        l0, l1, l2 = mc[3 * j] * g[3 * j], mc[3 * j + 1] * g[3 * j + 1], mc[3 * j + 2] * g[3 * j + 2]
        m0 = m1 = m2 = 0.0
        if rot:
            r = 3 * n + 3 * j
            m0, m1, m2 = 0.5 * mc[r] * g[r], 0.5 * mc[r + 1] * g[r + 1], 0.5 * mc[r + 2] * g[r + 2]
        gt_add(slot, N, dNdx, j, l0, l1, l2, m0, m1, m2, b3)
    sn_solve(first, rptr, rows, off, blocks, inv_diag, b, tmp, acc)      # z = Q^-1 b
    for j in range(n):                       # out = dt^-2 D^-1 (g - G_r z)
        d0, d1, d2, w0, w1, w2 = g_at(slot, N, dNdx, b3, j, rot)
        r = 3 * j
        out[r] = inv_dt2 * mc[r] * (g[r] - d0)
        out[r + 1] = inv_dt2 * mc[r + 1] * (g[r + 1] - d1)
        out[r + 2] = inv_dt2 * mc[r + 2] * (g[r + 2] - d2)
        if rot:
            r = 3 * n + 3 * j
            out[r] = inv_dt2 * mc[r] * (g[r] - 0.5 * w0)
            out[r + 1] = inv_dt2 * mc[r + 1] * (g[r + 1] - 0.5 * w1)
            out[r + 2] = inv_dt2 * mc[r + 2] * (g[r + 2] - 0.5 * w2)


@njit(cache=True)
def _solve_csr(g_ptr, g_idx, g_val, gt_ptr, gt_idx, gt_val, g, mc, inv_dt2, first, rptr, rows, off, blocks, inv_diag,
               tmp, acc, y, b, out):
    """out = S^-1 g by Woodbury with G_r as CSR (columns in the factor's order) and its transpose."""
    for r in range(g.shape[0]):
        y[r] = mc[r] * g[r]
    for q in range(b.shape[0]):
        s = 0.0
        for k in range(gt_ptr[q], gt_ptr[q + 1]):
            s += gt_val[k] * y[gt_idx[k]]
        b[q] = s
    sn_solve(first, rptr, rows, off, blocks, inv_diag, b, tmp, acc)
    for r in range(g.shape[0]):
        s = 0.0
        for k in range(g_ptr[r], g_ptr[r + 1]):
            s += g_val[k] * b[g_idx[k]]
        out[r] = inv_dt2 * mc[r] * (g[r] - s)


@njit(cache=True, fastmath=CONTRACT)
def _exact_step(slot, N, dNdx, u, x, theta, v, omega, coupled, x0c, v0c, w0c, sm, dt, node_slot, rnodes, node_mass,
                node_inv_mass, first, rptr, rows, off, blocks, inv_diag, tmp, acc, b, us, inv_r, uniform, acc3, g,
                lam, f_c):
    """`Exact.step`: residual + scatter, Cholesky solve, gather + sphere corrections, u_r += z.

    Both passes index the overlap nodes by their slot in the factor's order (u copied to `us` first), and read
    a sphere's masses once (sm[j] = m, I, 1/m, 1/I): the arithmetic of the four kernels it replaces, on less
    memory traffic; pass 1 also prefetches the Cholesky factor for the solve that follows it.
    `inv_r`: 1 / r, uniform (inv_r[0]: lambda / r, u_r += z / r) or per sphere (lambda_j / r_j, their G^T
    scattered into `acc3` in pass 2, then u_r += dt^2 M_r^-1 G^T lambda as `correct_fe_structured`)."""
    n = N.shape[0]
    rot = g.shape[0] > 3 * n
    inv_dt2 = 1.0 / (dt * dt)
    for k in range(rnodes.shape[0]):         # u~ of the overlap nodes, in slot order
        i = rnodes[k]
        q = node_slot[k] // 3
        us[q, 0], us[q, 1], us[q, 2] = u[i, 0], u[i, 1], u[i, 2]
    b[:] = 0.0
    b3 = b.reshape((b.shape[0] // 3, 3))     # the same memory, one row per node slot
    # the factor (2 MB on the slab), evicted by the DEM step, is fetched while pass 1 computes: `per` cache
    # lines of it per sphere, in the order the forward solve reads them (a hint: no result depends on it)
    nb = blocks.shape[0]
    per = (nb + 8 * n - 1) // (8 * n)
    for j in range(n):                       # pass 1: g = [d~ - x0 - K u~; theta~ - H u~], b = G_r^T D^-1 g
        for t in range(per):
            prefetch_row(blocks, min(nb - 1, (j * per + t) * 8))
        d0, d1, d2, w0, w1, w2 = g_at(slot, N, dNdx, us, j, rot)
        p = coupled[j]
        r = 3 * j
        mt = sm[j, 0]
        g[r] = x[p, 0] - x0c[j, 0] - d0
        g[r + 1] = x[p, 1] - x0c[j, 1] - d1
        g[r + 2] = x[p, 2] - x0c[j, 2] - d2
        l0, l1, l2 = mt * g[r], mt * g[r + 1], mt * g[r + 2]
        m0 = m1 = m2 = 0.0
        if rot:
            r = 3 * n + 3 * j
            mr = sm[j, 1]
            g[r] = theta[p, 0] - 0.5 * w0
            g[r + 1] = theta[p, 1] - 0.5 * w1
            g[r + 2] = theta[p, 2] - 0.5 * w2
            m0, m1, m2 = 0.5 * mr * g[r], 0.5 * mr * g[r + 1], 0.5 * mr * g[r + 2]
        gt_add(slot, N, dNdx, j, l0, l1, l2, m0, m1, m2, b3)
    sn_solve(first, rptr, rows, off, blocks, inv_diag, b, tmp, acc)      # z = Q^-1 b
    work = 0.0
    half_dt = 0.5 * dt
    s = inv_r[0]
    if not uniform:
        acc3[:] = 0.0
    for j in range(n):                       # pass 2: lambda = dt^-2 D^-1 (g - G_r z); spheres: d -= g - G_r z
        d0, d1, d2, w0, w1, w2 = g_at(slot, N, dNdx, b3, j, rot)
        p = coupled[j]
        mt, mr, it, ir = sm[j, 0], sm[j, 1], sm[j, 2], sm[j, 3]
        if not uniform:
            s = inv_r[j]
        for c in range(3):
            r = 3 * j + c
            dc = d0 if c == 0 else (d1 if c == 1 else d2)
            lr = inv_dt2 * mt * (g[r] - dc) * s
            lam[r] = lr
            dv = dt * it * lr
            x[p, c] -= dt * dv
            v[p, c] -= dv
            work -= half_dt * lr * (v[p, c] + v0c[j, c])
            if rot:
                r2 = 3 * n + r
                wc = w0 if c == 0 else (w1 if c == 1 else w2)
                lr2 = inv_dt2 * mr * (g[r2] - 0.5 * wc) * s
                lam[r2] = lr2
                dw = dt * ir * lr2
                theta[p, c] -= dt * dw
                omega[p, c] -= dw
                work -= half_dt * lr2 * (omega[p, c] + w0c[j, c])
        if not uniform:
            r = 3 * j
            m0 = m1 = m2 = 0.0
            if rot:
                r2 = 3 * n + r
                m0, m1, m2 = 0.5 * lam[r2], 0.5 * lam[r2 + 1], 0.5 * lam[r2 + 2]
            gt_add(slot, N, dNdx, j, lam[r], lam[r + 1], lam[r + 2], m0, m1, m2, acc3)
    for k in range(rnodes.shape[0]):
        i = rnodes[k]
        q = node_slot[k]
        if uniform:                          # FE: G^T lambda = dt^-2 M_r z / r, u_r += z / r
            for c in range(3):
                z = b[q + c] * s
                f_c[i, c] = inv_dt2 * node_mass[k] * z
                u[i, c] += z
        else:                                # G^T lambda as scattered, u_r += dt^2 M_r^-1 G^T lambda
            h = dt * dt * node_inv_mass[k]
            for c in range(3):
                fk = acc3[q // 3, c]
                f_c[i, c] = fk
                u[i, c] += h * fk
    return work
