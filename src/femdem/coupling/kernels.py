"""Numba kernels of the multiplier step (steps (3) and (5) of `femdem.coupling.solver`).

Flat dof layout: FE dof ``3 i + c``; constraint rows ``3 j + c`` (translations of coupled sphere j) then
``3 n_dr + 3 j + c`` (rotations). Matrices are CSR arrays (indptr, indices, data). Fusing the sparse products with
the gathers and scatters of the coupled spheres keeps the multiplier step free of Python-level temporaries
(scipy's mat-vec and NumPy fancy indexing cost ~5-10 us per call, more than the arithmetic here).
Inner loops that should vectorise index from 0 into slices: with an offset (``a[o + i]``) Numba's
negative-index wrap-around check keeps LLVM from vectorising (4x slower on a plain axpy here).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# the per-sphere kernels are bound by floating-point throughput (~18 flops per element node, scalar code): the
# DEM link kernel's `CONTRACT` flag (fuse a * b + c into one FMA, nothing else) makes them ~20 % faster; results
# change at round-off level only and stay deterministic.
from femdem.dem.forces import CONTRACT  # re-exported for the multiplier kernels


@njit(cache=True)
def csr_matvec(indptr, indices, data, x, out):
    """out = A x."""
    for row in range(out.shape[0]):
        s = 0.0
        for k in range(indptr[row], indptr[row + 1]):
            s += data[k] * x[indices[k]]
        out[row] = s


@njit(cache=True)
def constraint_residual(indptr, indices, data, u, x, x0c, theta, coupled, out):
    """out = [d~_c - K u~ ; theta~_c - H u~] (rotation rows only when out has 6 n_dr rows)."""
    n = coupled.shape[0]
    for row in range(out.shape[0]):
        s = 0.0
        for k in range(indptr[row], indptr[row + 1]):
            s += data[k] * u[indices[k]]
        j = row // 3
        c = row - 3 * j
        if j < n:
            out[row] = x[coupled[j], c] - x0c[j, c] - s
        else:
            out[row] = theta[coupled[j - n], c] - s


@njit(cache=True)
def correct_fe(gt_indptr, gt_indices, gt_data, lam, fe_inv, dt2, u, f_out):
    """f_out = G^T lambda (the coupling force on the FE dofs); u += dt^2 M_u^-1 f_out."""
    for row in range(f_out.shape[0]):
        s = 0.0
        for k in range(gt_indptr[row], gt_indptr[row + 1]):
            s += gt_data[k] * lam[gt_indices[k]]
        f_out[row] = s
        u[row] += dt2 * fe_inv[row] * s


@njit(cache=True, fastmath=CONTRACT)
def correct_spheres(coupled, de_inv, lam, dt, x, v, theta, omega, v0, w0):
    """Corrections of the coupled spheres (-lambda on them) and the multiplier work on them,
    -dt/2 lambda . (v(t - dt/2) + v(t + dt/2)) [J]; v0, w0 hold the coupled spheres' v(t - dt/2).
    (dv = dt m^-1 lambda, dx = dt dv: no division per dof.)"""
    n = coupled.shape[0]
    rot = lam.shape[0] > 3 * n
    work = 0.0
    half_dt = 0.5 * dt
    for j in range(n):
        p = coupled[j]
        for c in range(3):
            r = 3 * j + c
            dv = dt * de_inv[r] * lam[r]
            x[p, c] -= dt * dv
            v[p, c] -= dv
            work -= half_dt * lam[r] * (v[p, c] + v0[j, c])
            if rot:
                r2 = 3 * n + r
                dw = dt * de_inv[r2] * lam[r2]
                theta[p, c] -= dt * dw
                omega[p, c] -= dw
                work -= half_dt * lam[r2] * (omega[p, c] + w0[j, c])
    return work


@njit(cache=True)
def gather_rows(src, rows, out):
    for j in range(rows.shape[0]):
        for c in range(3):
            out[j, c] = src[rows[j], c]


# --- element-structured forms of G = [K; H] (per coupled sphere: its element's nodes, N and grad N) ------------
# (G u)_j = [sum_a N_ja u_a ; 1/2 sum_a grad N_ja x u_a],  (G^T lambda)_a = sum_j N_ja l^d_j + 1/2 l^w_j x grad N_ja
# `g_at` and `gt_add` are the two per-sphere loops every kernel below shares; ``inline="always"`` puts them into
# the caller's loop (and under the caller's fastmath flags), so sharing them costs nothing. `idx` holds the row of
# each element node in the field: FE node indices, or the factor's node slots (`Exact`).
@njit(inline="always")
def g_at(idx, N, dNdx, f, j, rot):
    """(sum_a N_ja f_a, sum_a grad N_ja x f_a) at coupled sphere j (the curl part without the 1/2)."""
    d0 = d1 = d2 = 0.0
    w0 = w1 = w2 = 0.0
    for a in range(N.shape[1]):
        i = idx[j, a]
        f0, f1, f2 = f[i, 0], f[i, 1], f[i, 2]
        na = N[j, a]
        d0 += na * f0
        d1 += na * f1
        d2 += na * f2
        if rot:
            g0, g1, g2 = dNdx[j, a, 0], dNdx[j, a, 1], dNdx[j, a, 2]
            w0 += g1 * f2 - g2 * f1
            w1 += g2 * f0 - g0 * f2
            w2 += g0 * f1 - g1 * f0
    return d0, d1, d2, w0, w1, w2


@njit(inline="always")
def gt_add(idx, N, dNdx, j, l0, l1, l2, m0, m1, m2, out):
    """out[idx[j, a]] += N_ja l + m x grad N_ja for every node a of sphere j's element (m: half the rotation
    multiplier)."""
    for a in range(N.shape[1]):
        i = idx[j, a]
        na = N[j, a]
        g0, g1, g2 = dNdx[j, a, 0], dNdx[j, a, 1], dNdx[j, a, 2]
        out[i, 0] += na * l0 + (m1 * g2 - m2 * g1)
        out[i, 1] += na * l1 + (m2 * g0 - m0 * g2)
        out[i, 2] += na * l2 + (m0 * g1 - m1 * g0)


@njit(cache=True)
def apply_g(nodes, N, dNdx, u, out):
    """out = G u (u: (n_nodes, 3)); rotation rows when out has 6 n_dr entries."""
    n = N.shape[0]
    rot = out.shape[0] > 3 * n
    for j in range(n):
        d0, d1, d2, w0, w1, w2 = g_at(nodes, N, dNdx, u, j, rot)
        out[3 * j], out[3 * j + 1], out[3 * j + 2] = d0, d1, d2
        if rot:
            out[3 * n + 3 * j], out[3 * n + 3 * j + 1], out[3 * n + 3 * j + 2] = 0.5 * w0, 0.5 * w1, 0.5 * w2


@njit(cache=True)
def apply_gt(nodes, N, dNdx, lam, out):
    """out (n_nodes, 3) = G^T lambda."""
    n = N.shape[0]
    rot = lam.shape[0] > 3 * n
    out[:] = 0.0
    for j in range(n):
        l0, l1, l2 = lam[3 * j], lam[3 * j + 1], lam[3 * j + 2]
        m0 = m1 = m2 = 0.0
        if rot:
            m0, m1, m2 = 0.5 * lam[3 * n + 3 * j], 0.5 * lam[3 * n + 3 * j + 1], 0.5 * lam[3 * n + 3 * j + 2]
        gt_add(nodes, N, dNdx, j, l0, l1, l2, m0, m1, m2, out)


@njit(cache=True, fastmath=CONTRACT)
def residual_structured(nodes, N, dNdx, u, x, x0c, theta, coupled, out):
    """out = [d~_c - K u~ ; theta~_c - H u~] (rotation rows when out has 6 n_dr entries), one pass."""
    n = N.shape[0]
    rot = out.shape[0] > 3 * n
    for j in range(n):
        d0, d1, d2, w0, w1, w2 = g_at(nodes, N, dNdx, u, j, rot)
        p = coupled[j]
        out[3 * j] = x[p, 0] - x0c[j, 0] - d0
        out[3 * j + 1] = x[p, 1] - x0c[j, 1] - d1
        out[3 * j + 2] = x[p, 2] - x0c[j, 2] - d2
        if rot:
            out[3 * n + 3 * j] = theta[p, 0] - 0.5 * w0
            out[3 * n + 3 * j + 1] = theta[p, 1] - 0.5 * w1
            out[3 * n + 3 * j + 2] = theta[p, 2] - 0.5 * w2


@njit(cache=True, fastmath=CONTRACT)
def correct_fe_structured(nodes, N, dNdx, lam, node_inv_mass, dt2, u, f_out):
    """f_out (n_nodes, 3) = G^T lambda; u += dt^2 M_u^-1 f_out.

    Two ways, whichever touches less memory: when the mesh has no more nodes than the coupled spheres have
    element nodes (n_nodes <= n_dr npe: small meshes, the study cases), f_out is cleared and u updated over all
    nodes (contiguous, vectorised); otherwise (a large mesh around a small overlap) only the visited nodes are
    cleared and updated, once each, and f_out must then be zero at every other node on entry, as it is when only
    this kernel writes it.
    """
    n, npe = N.shape
    rot = lam.shape[0] > 3 * n
    dense = u.shape[0] <= n * npe
    if dense:
        f_out[:] = 0.0
    else:
        for j in range(n):
            for a in range(npe):
                i = nodes[j, a]
                f_out[i, 0] = 0.0
                f_out[i, 1] = 0.0
                f_out[i, 2] = 0.0
    for j in range(n):
        l0, l1, l2 = lam[3 * j], lam[3 * j + 1], lam[3 * j + 2]
        m0 = m1 = m2 = 0.0
        if rot:
            m0, m1, m2 = 0.5 * lam[3 * n + 3 * j], 0.5 * lam[3 * n + 3 * j + 1], 0.5 * lam[3 * n + 3 * j + 2]
        gt_add(nodes, N, dNdx, j, l0, l1, l2, m0, m1, m2, f_out)
    if dense:
        for i in range(u.shape[0]):
            s = dt2 * node_inv_mass[i]
            u[i, 0] += s * f_out[i, 0]
            u[i, 1] += s * f_out[i, 1]
            u[i, 2] += s * f_out[i, 2]
        return
    done = np.zeros(u.shape[0], np.bool_)
    for j in range(n):
        for a in range(npe):
            i = nodes[j, a]
            if not done[i]:
                done[i] = True
                s = dt2 * node_inv_mass[i]
                u[i, 0] += s * f_out[i, 0]
                u[i, 1] += s * f_out[i, 1]
                u[i, 2] += s * f_out[i, 2]
