"""Physical shape-function gradients at the quadrature points, element validation, and shared shapes.

For element e and quadrature point q (reference point xi_q, weight w_q)::

    J_eq = sum_a x_a (dN_a/dxi)^T        (3x3, J_ij = dx_i/dxi_j)
    g_eqa = J_eq^{-T} dN_a/dxi           (physical gradient dN_a/dx)
    wdetj_eq = w_q det J_eq              (integration weight [m^3])

Elements of identical shape (a structured box mesh has one) share one gradient table: `elem_shape[e]`
indexes rows of `shape_grad` (n_shapes, n_qp, n_nodes, 3) and `shape_wdetj` (n_shapes, n_qp). This keeps the
memory per element of a structured mesh at the connectivity and makes the force kernel compute-bound.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from femdem.errors import InputError
from femdem.fem.elements import ElementType, shape_values

#: |det J| below this fraction of (element size)^3 per unit reference volume counts as degenerate
DEGENERATE_RTOL = 1e-10


@njit(parallel=True, cache=True)
def qp_gradients(node_x, elem_nodes, ref_grad, qp_weight, elem_grad, elem_wdetj, elem_min_detj, elem_size):
    """Fill `elem_grad` (n_elems, n_qp, n_nodes, 3), `elem_wdetj` (n_elems, n_qp), the smallest det J of each
    element `elem_min_detj` (n_elems,) and its largest edge-type extent `elem_size` (n_elems,) [m]."""
    n_elems, npe = elem_nodes.shape
    n_qp = ref_grad.shape[0]
    for e in prange(n_elems):
        J = np.empty((3, 3))
        Jinv = np.empty((3, 3))
        dmin = np.inf
        for q in range(n_qp):
            for i in range(3):
                for j in range(3):
                    J[i, j] = 0.0
            for a in range(npe):
                na = elem_nodes[e, a]
                for i in range(3):
                    xi = node_x[na, i]
                    for j in range(3):
                        J[i, j] += xi * ref_grad[q, a, j]
            det = (J[0, 0] * (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1])
                   - J[0, 1] * (J[1, 0] * J[2, 2] - J[1, 2] * J[2, 0])
                   + J[0, 2] * (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]))
            dmin = min(dmin, det)
            inv = 1.0 / det if det != 0.0 else 0.0
            Jinv[0, 0] = (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1]) * inv
            Jinv[0, 1] = (J[0, 2] * J[2, 1] - J[0, 1] * J[2, 2]) * inv
            Jinv[0, 2] = (J[0, 1] * J[1, 2] - J[0, 2] * J[1, 1]) * inv
            Jinv[1, 0] = (J[1, 2] * J[2, 0] - J[1, 0] * J[2, 2]) * inv
            Jinv[1, 1] = (J[0, 0] * J[2, 2] - J[0, 2] * J[2, 0]) * inv
            Jinv[1, 2] = (J[0, 2] * J[1, 0] - J[0, 0] * J[1, 2]) * inv
            Jinv[2, 0] = (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]) * inv
            Jinv[2, 1] = (J[0, 1] * J[2, 0] - J[0, 0] * J[2, 1]) * inv
            Jinv[2, 2] = (J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]) * inv
            elem_wdetj[e, q] = qp_weight[q] * det
            for a in range(npe):
                for i in range(3):
                    s = 0.0
                    for j in range(3):
                        s += Jinv[j, i] * ref_grad[q, a, j]      # (J^{-T} dN/dxi)_i
                    elem_grad[e, q, a, i] = s
        elem_min_detj[e] = dmin
        h = 0.0
        for a in range(npe):
            for b in range(a + 1, npe):
                d2 = 0.0
                for i in range(3):
                    d = node_x[elem_nodes[e, a], i] - node_x[elem_nodes[e, b], i]
                    d2 += d * d
                h = max(h, d2)
        elem_size[e] = np.sqrt(h)


def element_gradients(node_x, elem_nodes, elem_type: ElementType, source: str = "mesh", *, points=None,
                      weights=None, elem_ids=None):
    """Per-element quadrature data of a mesh, validated.

    `points`/`weights` default to the stiffness rule of the element type; `elem_ids` (n_elems,) are the
    indices used to name a bad element (default 0..n_elems-1).

    Returns
    -------
    elem_grad : (n_elems, n_qp, n_nodes, 3) float64, dN_a/dx at each quadrature point [1/m]
    elem_wdetj : (n_elems, n_qp) float64, w_q det J [m^3]

    Raises
    ------
    InputError
        naming the first inverted (det J < 0) or degenerate (|det J| ~ 0) element.
    """
    mod = elem_type.module
    points = mod.QP_POINTS if points is None else points
    weights = np.ascontiguousarray(mod.QP_WEIGHTS if weights is None else weights, dtype=np.float64)
    _, ref_grad = shape_values(elem_type, points)
    n_elems, npe = elem_nodes.shape
    n_qp = len(weights)
    elem_grad = np.empty((n_elems, n_qp, npe, 3))
    elem_wdetj = np.empty((n_elems, n_qp))
    min_detj = np.empty(n_elems)
    size = np.empty(n_elems)
    qp_gradients(node_x, elem_nodes, ref_grad, weights, elem_grad, elem_wdetj, min_detj, size)
    ref_volume = float(np.sum(weights))
    # det J per unit reference volume is the element volume density; compare with its size^3
    scale = size ** 3 / ref_volume
    bad = np.flatnonzero(~(min_detj > DEGENERATE_RTOL * scale))
    if len(bad):
        e = int(bad[0])
        name = int(elem_ids[e]) if elem_ids is not None else e
        kind = "inverted" if min_detj[e] < -DEGENERATE_RTOL * scale[e] else "degenerate"
        c = ", ".join(f"{v:.4g}" for v in node_x[elem_nodes[e]].mean(axis=0))
        raise InputError(f"{source}: element {name} (counting the volume cells from 0; centroid ({c})) is {kind} "
                         f"(detJ = {min_detj[e]:.3g} at a quadrature point)")
    return elem_grad, elem_wdetj


def share_shapes(node_x, elem_nodes, *, rtol: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """Group elements of identical shape (equal node offsets from their first node, to `rtol` of the mesh
    extent).

    Returns
    -------
    elem_shape : (n_elems,) int64, the group of each element
    shape_elem : (n_shapes,) int64, one representative element per group
    """
    rel = node_x[elem_nodes] - node_x[elem_nodes[:, :1]]
    extent = float(np.ptp(node_x, axis=0).max()) or 1.0
    key = np.round(rel.reshape(len(elem_nodes), -1) / (rtol * extent)).astype(np.int64)
    _, shape_elem, elem_shape = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return elem_shape.ravel().astype(np.int64), shape_elem.astype(np.int64)


def check_elements(mesh, chunk: int = 16384) -> None:
    """Raise InputError naming the first inverted or degenerate element of `mesh` (memory-bounded)."""
    for e0 in range(0, mesh.n_elems, chunk):
        ids = np.arange(e0, min(e0 + chunk, mesh.n_elems))
        element_gradients(mesh.node_x, np.ascontiguousarray(mesh.elem_nodes[ids]), mesh.elem_type, mesh.source,
                          elem_ids=ids)


def shape_stiffness(shape_grad: np.ndarray, shape_wdetj: np.ndarray, lam: float, mu: float,
                    chunk: int = 4096) -> np.ndarray:
    """Element stiffness of every shape, (n_shapes, 3 npe, 3 npe) [N/m], dof 3 a + i of local node a::

        K_ab,ik = sum_q wdetj_q [lambda g_a,i g_b,k + mu (g_b,i g_a,k + delta_ik g_a . g_b)]

    (isotropic Hooke's law, sigma = lambda tr(eps) I + 2 mu eps, in f_a = int B_a^T sigma dOmega)."""
    n_shapes, n_qp, npe, _ = shape_grad.shape
    out = np.empty((n_shapes, 3 * npe, 3 * npe))
    eye = np.eye(3)
    for s0 in range(0, n_shapes, chunk):
        g = shape_grad[s0:s0 + chunk]
        w = shape_wdetj[s0:s0 + chunk]
        K = (lam * np.einsum("sq,sqai,sqbk->saibk", w, g, g, optimize=True)
             + mu * np.einsum("sq,sqbi,sqak->saibk", w, g, g, optimize=True)
             + mu * np.einsum("sq,sqaj,sqbj,ik->saibk", w, g, g, eye, optimize=True))
        out[s0:s0 + chunk] = K.reshape(len(g), 3 * npe, 3 * npe)
    return out
