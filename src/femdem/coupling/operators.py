r"""Coupling operators k and h (seed §3.1): DE displacements and rotations as functions of the FE field.

For every coupled sphere j with coupling point X_j in element e(j) (nodes i of that element only)::

    d_j     = sum_i k_ij u_i,          k_ij = N_i(X_j)                            (interpolated displacement)
    theta_j = sum_i h_ij u_i,          h_ij = 1/2 [grad N_i(X_j)]_x               (rigid rotation 1/2 curl u)

with [a]_x the skew matrix of a (``[a]_x b = a x b``)::

    [a]_x = [[  0, -a3,  a2],
             [ a3,   0, -a1],
             [-a2,  a1,   0]]

Layout (flat dof vectors): FE dof ``3 i + c`` of node i, component c; coupled-sphere rows ``3 j + c``.
``K`` and ``H`` are CSR matrices of shape (3 n_dr, 3 n_nodes); ``G = [K; H]`` stacks them (6 n_dr rows).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from femdem.coupling.kernels import apply_g, apply_gt
from femdem.fem.locate import shape_at


def skew(a: np.ndarray) -> np.ndarray:
    """(n, 3, 3) skew matrices [a]_x of (n, 3) vectors."""
    s = np.zeros(a.shape[:-1] + (3, 3))
    s[..., 0, 1], s[..., 0, 2] = -a[..., 2], a[..., 1]
    s[..., 1, 0], s[..., 1, 2] = a[..., 2], -a[..., 0]
    s[..., 2, 0], s[..., 2, 1] = -a[..., 1], a[..., 0]
    return s


def coupling_operators(mesh, elem: np.ndarray, xi: np.ndarray) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Sparse k (3 n_dr x 3 n_nodes) and h (3 n_dr x 3 n_nodes) at reference points `xi` of elements `elem`.

    `mesh` is a Mesh or FEModel; `elem`, `xi` come from `femdem.fem.locate_points`.
    """
    N, dNdx = shape_at(mesh, elem, xi)                  # (n, npe), (n, npe, 3)
    n, npe = N.shape
    n_dof = 3 * len(mesh.node_x)
    nodes = mesh.elem_nodes[elem]                       # (n, npe)
    row = 3 * np.arange(n)[:, None, None] + np.arange(3)[None, None, :]           # (n, 1, 3)
    col = 3 * nodes[:, :, None] + np.arange(3)[None, None, :]                     # (n, npe, 3)
    # k: the same N_i on the diagonal of each 3x3 block
    k_rows = np.broadcast_to(row, (n, npe, 3)).ravel()
    K = sp.csr_matrix((np.repeat(N[:, :, None], 3, axis=2).ravel(), (k_rows, col.ravel())), shape=(3 * n, n_dof))
    # h: block (j, i) = 1/2 [dN_i/dx]_x, entry (c, b)
    blocks = 0.5 * skew(dNdx)                                                     # (n, npe, 3, 3)
    h_rows = np.broadcast_to((3 * np.arange(n))[:, None, None, None] + np.arange(3)[None, None, :, None],
                             (n, npe, 3, 3))
    h_cols = np.broadcast_to((3 * nodes)[:, :, None, None] + np.arange(3)[None, None, None, :], (n, npe, 3, 3))
    H = sp.csr_matrix((blocks.ravel(), (h_rows.ravel(), h_cols.ravel())), shape=(3 * n, n_dof))
    K.sum_duplicates()
    H.sum_duplicates()
    H.eliminate_zeros()
    return K, H


class StructuredG:
    """G = [K; H] (or K) kept per coupled sphere as its element's nodes, N and grad N, with fused kernels
    (`femdem.coupling.kernels.apply_g` / `apply_gt`); the same operator as the CSR matrices, faster to apply."""

    def __init__(self, mesh, elem: np.ndarray, xi: np.ndarray, rotations: bool = True):
        N, dNdx = shape_at(mesh, elem, xi)
        self.nodes = np.ascontiguousarray(mesh.elem_nodes[elem])
        self.N = np.ascontiguousarray(N)
        self.dNdx = np.ascontiguousarray(dNdx)
        self.n_nodes = len(mesh.node_x)
        self.rows = (6 if rotations else 3) * len(elem)

    def matvec(self, u_flat: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        out = np.empty(self.rows) if out is None else out
        apply_g(self.nodes, self.N, self.dNdx, u_flat.reshape(-1, 3), out)
        return out

    def rmatvec(self, lam: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """G^T lambda as a flat (3 n_nodes,) array."""
        out = np.empty(3 * self.n_nodes) if out is None else out
        apply_gt(self.nodes, self.N, self.dNdx, lam, out.reshape(-1, 3))
        return out
