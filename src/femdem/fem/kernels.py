"""Numba kernels of the linear elastic FE region: internal force, stress, stiffness assembly.

Two ways to compute the internal force f = K u, both deterministic and race-free:

* **element kernel** (`elem_forces` then `gather_node_forces`): ``f_e = K_e u_e`` per element with K_e from a
  table of element stiffnesses shared by elements of identical shape (`femdem.fem.geometry`), then each node
  sums its element contributions in a fixed order through the CSR index node -> slot
  (slot = e * nodes_per_elem + local node)::

      node_elem_ptr[n] .. node_elem_ptr[n+1]  ->  node_elem_slot[...] = e * npe + a   (node n is node a of e)

* **assembled** (`assemble_block_csr` once, then `block_csr_matvec`): K in block-CSR form with 3x3 blocks,
  ``row_ptr`` (n_nodes+1), ``col`` (n_blocks), ``block`` (n_blocks, 3, 3), row n listing the nodes that share an
  element with n in increasing order.

Kernels take arrays and floats, write their outputs (last arguments) in place, allocate nothing per element.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


#: floating-point contraction and reassociation let LLVM vectorise the dot products; the order of operations
#: is fixed at compile time, so results stay bitwise reproducible run to run and for any thread count
FASTMATH = {"reassoc", "contract"}


@njit(parallel=True, fastmath=FASTMATH, cache=True)
def elem_forces(u, elem_nodes, elem_shape, shape_ke, elem_force):
    """`elem_force` (n_elems, npe, 3) = K_e u_e of each element [N], K_e = shape_ke[elem_shape[e]]
    (3 npe x 3 npe, dof 3 a + i of local node a)."""
    n_elems, npe = elem_nodes.shape
    nd = 3 * npe
    flat = elem_force.reshape(n_elems, nd)
    n_chunks = min(n_elems, 1024)
    for c in prange(n_chunks):
        ue = np.empty(nd)                       # scratch per chunk, not per element
        for e in range(c * n_elems // n_chunks, (c + 1) * n_elems // n_chunks):
            for a in range(npe):
                n = elem_nodes[e, a]
                ue[3 * a] = u[n, 0]
                ue[3 * a + 1] = u[n, 1]
                ue[3 * a + 2] = u[n, 2]
            s = elem_shape[e]
            for r in range(nd):
                acc = 0.0
                for k in range(nd):
                    acc += shape_ke[s, r, k] * ue[k]
                flat[e, r] = acc


@njit(parallel=True, cache=True)
def gather_node_forces(node_elem_ptr, node_elem_slot, elem_force, out):
    """`out` (n_nodes, 3) = sum over the (element, local node) slots of each node, in CSR order."""
    flat = elem_force.reshape(-1, 3)
    for n in prange(out.shape[0]):
        fx = fy = fz = 0.0
        for k in range(node_elem_ptr[n], node_elem_ptr[n + 1]):
            slot = node_elem_slot[k]
            fx += flat[slot, 0]
            fy += flat[slot, 1]
            fz += flat[slot, 2]
        out[n, 0] = fx
        out[n, 1] = fy
        out[n, 2] = fz


@njit(parallel=True, cache=True)
def elem_stress(u, elem_nodes, elem_shape, shape_grad, shape_wdetj, lam, mu, out):
    """`out` (n_elems, 6): volume average of the Cauchy stress over each element, Voigt order
    (xx, yy, zz, yz, xz, xy) [Pa]. alpha weights cancel in the average."""
    n_elems, npe = elem_nodes.shape
    n_qp = shape_grad.shape[1]
    for e in prange(n_elems):
        s = elem_shape[e]
        acc0 = acc1 = acc2 = acc3 = acc4 = acc5 = 0.0
        vol = 0.0
        for q in range(n_qp):
            h00 = h01 = h02 = h10 = h11 = h12 = h20 = h21 = h22 = 0.0
            for a in range(npe):
                n = elem_nodes[e, a]
                gx = shape_grad[s, q, a, 0]
                gy = shape_grad[s, q, a, 1]
                gz = shape_grad[s, q, a, 2]
                h00 += u[n, 0] * gx
                h01 += u[n, 0] * gy
                h02 += u[n, 0] * gz
                h10 += u[n, 1] * gx
                h11 += u[n, 1] * gy
                h12 += u[n, 1] * gz
                h20 += u[n, 2] * gx
                h21 += u[n, 2] * gy
                h22 += u[n, 2] * gz
            w = shape_wdetj[s, q]
            lt = lam * (h00 + h11 + h22)
            acc0 += w * (lt + 2.0 * mu * h00)
            acc1 += w * (lt + 2.0 * mu * h11)
            acc2 += w * (lt + 2.0 * mu * h22)
            acc3 += w * mu * (h12 + h21)
            acc4 += w * mu * (h02 + h20)
            acc5 += w * mu * (h01 + h10)
            vol += w
        inv = 1.0 / vol if vol != 0.0 else 0.0
        out[e, 0] = acc0 * inv
        out[e, 1] = acc1 * inv
        out[e, 2] = acc2 * inv
        out[e, 3] = acc3 * inv
        out[e, 4] = acc4 * inv
        out[e, 5] = acc5 * inv


@njit(cache=True)
def node_elem_index(elem_nodes, n_nodes, ptr, slot):
    """Fill the CSR index node -> slots (`ptr` (n_nodes+1), `slot` (n_elems*npe)), slots increasing."""
    n_elems, npe = elem_nodes.shape
    for n in range(n_nodes + 1):
        ptr[n] = 0
    for e in range(n_elems):
        for a in range(npe):
            ptr[elem_nodes[e, a] + 1] += 1
    for n in range(n_nodes):
        ptr[n + 1] += ptr[n]
    fill = ptr[:n_nodes].copy()
    for e in range(n_elems):
        for a in range(npe):
            n = elem_nodes[e, a]
            slot[fill[n]] = e * npe + a
            fill[n] += 1


@njit(cache=True)
def block_csr_pattern(elem_nodes, node_elem_ptr, node_elem_slot, row_ptr, col_out, count_only):
    """Rows of the nodal adjacency (nodes sharing an element, sorted). With `count_only`, write the row
    lengths into row_ptr[1:]; otherwise fill `col_out` at the offsets in `row_ptr`."""
    n_nodes = node_elem_ptr.shape[0] - 1
    npe = elem_nodes.shape[1]
    mark = np.full(n_nodes, -1, dtype=np.int64)
    buf = np.empty(n_nodes, dtype=np.int64)
    for n in range(n_nodes):
        m = 0
        for k in range(node_elem_ptr[n], node_elem_ptr[n + 1]):
            e = node_elem_slot[k] // npe
            for b in range(npe):
                j = elem_nodes[e, b]
                if mark[j] != n:
                    mark[j] = n
                    buf[m] = j
                    m += 1
        if count_only:
            row_ptr[n + 1] = m
        else:
            row = np.sort(buf[:m])
            start = row_ptr[n]
            for i in range(m):
                col_out[start + i] = row[i]


@njit(cache=True)
def assemble_block_csr(elem_nodes, elem_shape, shape_ke, row_ptr, col, block):
    """`block` (n_blocks, 3, 3) = sum of the element stiffnesses shape_ke[elem_shape[e]] on the pattern
    (`row_ptr`, `col`)."""
    n_elems, npe = elem_nodes.shape
    block[:] = 0.0
    for e in range(n_elems):
        s = elem_shape[e]
        for a in range(npe):
            na = elem_nodes[e, a]
            for b in range(npe):
                nb = elem_nodes[e, b]
                lo = row_ptr[na]
                hi = row_ptr[na + 1]
                while lo < hi:                      # binary search of nb in the sorted row
                    mid = (lo + hi) // 2
                    if col[mid] < nb:
                        lo = mid + 1
                    else:
                        hi = mid
                for i in range(3):
                    for k in range(3):
                        block[lo, i, k] += shape_ke[s, 3 * a + i, 3 * b + k]


@njit(parallel=True, fastmath=FASTMATH, cache=True)
def block_csr_matvec(row_ptr, col, block, u, out):
    """`out` (n_nodes, 3) = K u with K in block-CSR form."""
    for n in prange(out.shape[0]):
        fx = fy = fz = 0.0
        for k in range(row_ptr[n], row_ptr[n + 1]):
            j = col[k]
            ux = u[j, 0]
            uy = u[j, 1]
            uz = u[j, 2]
            fx += block[k, 0, 0] * ux + block[k, 0, 1] * uy + block[k, 0, 2] * uz
            fy += block[k, 1, 0] * ux + block[k, 1, 1] * uy + block[k, 1, 2] * uz
            fz += block[k, 2, 0] * ux + block[k, 2, 1] * uy + block[k, 2, 2] * uz
        out[n, 0] = fx
        out[n, 1] = fy
        out[n, 2] = fz
