r"""Sparse Cholesky factorisation A = L L^T of a symmetric positive definite matrix, with Numba solves.

Used by ``exact`` for the overlap matrix Q (FE-sized, with the node-to-node sparsity of an FE matrix, 3 dofs per
node). scipy has no sparse Cholesky; SuperLU's LU of an SPD matrix stores two factors of the same size (L and
U = D L^T) and its triangular solves go through Python. Here:

* **ordering**: a fill-reducing permutation of the *nodes* (SuperLU's multiple minimum degree on A + A^T of the
  node graph, `node_ordering`), expanded to their 3 dofs, so that each node's dofs stay together;
* **factorisation**: the up-looking algorithm (Davis, *Direct Methods for Sparse Linear Systems*, `cs_chol`):
  elimination tree, row patterns by `ereach`, one pass to count, one to fill; O(flops of the factor);
* **solve**: by supernodes (runs of columns of L with nested patterns, at least the 3 dofs of a node): each is
  stored as a dense column-major block, so L y = b is a small dense triangular solve plus a contiguous update
  gathered/scattered once per supernode row, and L^T x = y the transpose (dot products);
  one array serves both passes. On the overlap of the patch block (372 dofs, 24 333 entries in L) this is
  about 3x faster than the column-by-column solve `chol_solve` (kept as the reference).

No pivoting is needed (A is SPD); a non-positive pivot raises `ValueError` (A not positive definite).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit


def node_ordering(pattern: sp.spmatrix) -> np.ndarray:
    """Fill-reducing order of the rows/columns of the symmetric `pattern` (n x n, any values): ``order[k]`` is
    the original index put at position k. Multiple minimum degree on A + A^T (SuperLU, via a diagonally dominant
    matrix of the same pattern, whose factorisation is a by-product)."""
    from scipy.sparse.linalg import splu

    P = sp.csc_matrix(pattern, dtype=float, copy=True)
    P.data[:] = -1.0
    n = P.shape[0]
    P = (P + sp.diags(np.full(n, float(n + 1)))).tocsc()
    lu = splu(P, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    return np.argsort(lu.perm_c).astype(np.int64)     # perm_c[old] = new position


@njit(cache=True)
def _etree(ap, ai, n):
    """Elimination tree of the symmetric matrix whose upper part is column k: rows ai[ap[k]:ap[k+1]] <= k."""
    parent = np.full(n, -1, np.int64)
    ancestor = np.full(n, -1, np.int64)
    for k in range(n):
        for p in range(ap[k], ap[k + 1]):
            i = ai[p]
            while i != -1 and i < k:
                inext = ancestor[i]
                ancestor[i] = k
                if inext == -1:
                    parent[i] = k
                i = inext
    return parent


@njit(cache=True)
def _ereach(ap, ai, k, parent, s, w):
    """Pattern of row k of L (columns < k) in s[top:n], topologically ordered; w marks visited nodes with k."""
    n = parent.shape[0]
    top = n
    w[k] = k
    for p in range(ap[k], ap[k + 1]):
        i = ai[p]
        if i > k:
            continue
        length = 0
        while w[i] != k:
            s[length] = i
            length += 1
            w[i] = k
            i = parent[i]
        while length > 0:
            top -= 1
            length -= 1
            s[top] = s[length]
    return top


@njit(cache=True)
def _chol(ap, ai, ax, n):
    """L (CSC, diagonal first in each column) of the SPD matrix A (CSC, full symmetric pattern)."""
    parent = _etree(ap, ai, n)
    s = np.empty(n, np.int64)
    w = np.full(n, -1, np.int64)
    count = np.ones(n, np.int64)                   # diagonal
    for k in range(n):                             # symbolic: column counts
        top = _ereach(ap, ai, k, parent, s, w)
        for t in range(top, n):
            count[s[t]] += 1
    lp = np.zeros(n + 1, np.int64)
    for k in range(n):
        lp[k + 1] = lp[k] + count[k]
    li = np.empty(lp[n], np.int64)
    lx = np.empty(lp[n])
    nxt = lp[:n].copy()
    x = np.zeros(n)
    w[:] = -1
    for k in range(n):                             # numeric, row k of L
        top = _ereach(ap, ai, k, parent, s, w)
        x[k] = 0.0
        for p in range(ap[k], ap[k + 1]):
            if ai[p] <= k:
                x[ai[p]] = ax[p]
        d = x[k]
        x[k] = 0.0
        for t in range(top, n):
            i = s[t]
            lki = x[i] / lx[lp[i]]
            x[i] = 0.0
            for p in range(lp[i] + 1, nxt[i]):
                x[li[p]] -= lx[p] * lki
            d -= lki * lki
            p = nxt[i]
            nxt[i] += 1
            li[p] = k
            lx[p] = lki
        if not d > 0.0:
            raise ValueError("matrix is not positive definite")
        p = nxt[k]
        nxt[k] += 1
        li[p] = k
        lx[p] = np.sqrt(d)
    return lp, li, lx


@njit(cache=True)
def chol_solve(lp, li, lx, inv_diag, b):
    """b <- A^-1 b, A = L L^T (L from `_chol`, inv_diag = 1 / diag(L))."""
    n = b.shape[0]
    for j in range(n):                             # L y = b, by columns
        yj = b[j] * inv_diag[j]
        b[j] = yj
        for p in range(lp[j] + 1, lp[j + 1]):
            b[li[p]] -= lx[p] * yj
    for j in range(n - 1, -1, -1):                 # L^T x = y, column j of L is row j of L^T
        s = b[j]
        for p in range(lp[j] + 1, lp[j + 1]):
            s -= lx[p] * b[li[p]]
        b[j] = s * inv_diag[j]


@njit(cache=True)
def _supernodes(lp, li, lx):
    """Fundamental supernodes of L: column j + 1 joins column j when it is j's parent and has one entry less.
    Returns first column per supernode (+ end), row-pattern pointers and rows, block offsets and the blocks
    (column-major, n_rows x width, zero above the diagonal)."""
    n = lp.shape[0] - 1
    first = np.empty(n + 1, np.int64)
    ns = 0
    for j in range(n):
        if j == 0 or not (lp[j] - lp[j - 1] >= 2 and li[lp[j - 1] + 1] == j
                          and lp[j + 1] - lp[j] == lp[j] - lp[j - 1] - 1):
            first[ns] = j
            ns += 1
    first[ns] = n
    first = first[:ns + 1].copy()
    rptr = np.zeros(ns + 1, np.int64)
    off = np.zeros(ns + 1, np.int64)
    for s in range(ns):
        f, w = first[s], first[s + 1] - first[s]
        m = lp[f + 1] - lp[f]
        rptr[s + 1] = rptr[s] + m
        off[s + 1] = off[s] + m * w
    rows = np.empty(rptr[ns], np.int64)
    blocks = np.zeros(off[ns])
    for s in range(ns):
        f, w = first[s], first[s + 1] - first[s]
        m = rptr[s + 1] - rptr[s]
        for r in range(m):
            rows[rptr[s] + r] = li[lp[f] + r]
        for c in range(w):
            base = off[s] + c * m
            for k in range(lp[f + c + 1] - lp[f + c]):
                blocks[base + c + k] = lx[lp[f + c] + k]
    return first, rptr, rows, off, blocks


@njit(cache=True)
def sn_solve(first, rptr, rows, off, blocks, inv_diag, b, tmp, acc):
    """b <- A^-1 b, A = L L^T, L by supernodes (`_supernodes`); tmp: work array of the longest row pattern,
    acc: of the widest supernode. The off-diagonal part of a supernode is applied 4 columns a pass. (Inner
    loops index slices from 0: with offsets, Numba's negative-index checks keep LLVM from vectorising.)"""
    ns = first.shape[0] - 1
    for s in range(ns):                            # L y = b
        f, w = first[s], first[s + 1] - first[s]
        m = rptr[s + 1] - rptr[s]
        o = off[s]
        bs = b[f:f + w]
        for c in range(w):                         # dense lower-triangular block
            col = blocks[o + c * m:o + c * m + w]
            yc = bs[c] * inv_diag[f + c]
            bs[c] = yc
            for r in range(c + 1, w):
                bs[r] -= col[r] * yc
        nb = m - w
        t = tmp[:nb]
        t[:] = 0.0
        for c in range(0, w, 4):                   # tmp = L_below y_s, 4 columns a pass (missing ones: y = 0)
            x0 = blocks[o + c * m + w:o + c * m + m]
            c1, c2, c3 = min(c + 1, w - 1), min(c + 2, w - 1), min(c + 3, w - 1)
            x1 = blocks[o + c1 * m + w:o + c1 * m + m]
            x2 = blocks[o + c2 * m + w:o + c2 * m + m]
            x3 = blocks[o + c3 * m + w:o + c3 * m + m]
            y0 = bs[c]
            y1 = bs[c + 1] if c + 1 < w else 0.0
            y2 = bs[c + 2] if c + 2 < w else 0.0
            y3 = bs[c + 3] if c + 3 < w else 0.0
            for r in range(nb):
                t[r] += (x0[r] * y0 + x1[r] * y1) + (x2[r] * y2 + x3[r] * y3)
        rw = rows[rptr[s] + w:rptr[s + 1]]
        for r in range(nb):
            b[rw[r]] -= t[r]
    for s in range(ns - 1, -1, -1):                # L^T x = y
        f, w = first[s], first[s + 1] - first[s]
        m = rptr[s + 1] - rptr[s]
        o = off[s]
        nb = m - w
        rw = rows[rptr[s] + w:rptr[s + 1]]
        t = tmp[:nb]
        for r in range(nb):
            t[r] = b[rw[r]]
        for c in range(0, w, 4):                   # acc = L_below^T x_below, 4 columns a pass
            x0 = blocks[o + c * m + w:o + c * m + m]
            c1, c2, c3 = min(c + 1, w - 1), min(c + 2, w - 1), min(c + 3, w - 1)
            x1 = blocks[o + c1 * m + w:o + c1 * m + m]
            x2 = blocks[o + c2 * m + w:o + c2 * m + m]
            x3 = blocks[o + c3 * m + w:o + c3 * m + m]
            a0 = a1 = a2 = a3 = 0.0
            for r in range(nb):
                tr = t[r]
                a0 += x0[r] * tr
                a1 += x1[r] * tr
                a2 += x2[r] * tr
                a3 += x3[r] * tr
            acc[c] = a0
            if c + 1 < w:
                acc[c + 1] = a1
            if c + 2 < w:
                acc[c + 2] = a2
            if c + 3 < w:
                acc[c + 3] = a3
        bs = b[f:f + w]
        for c in range(w - 1, -1, -1):             # dense upper-triangular block (L_ss^T)
            col = blocks[o + c * m + c + 1:o + c * m + w]
            xs = bs[c + 1:w]
            k = w - c - 1
            a0 = a1 = a2 = a3 = 0.0
            i = 0
            while i + 4 <= k:
                a0 += col[i] * xs[i]
                a1 += col[i + 1] * xs[i + 1]
                a2 += col[i + 2] * xs[i + 2]
                a3 += col[i + 3] * xs[i + 3]
                i += 4
            while i < k:
                a0 += col[i] * xs[i]
                i += 1
            bs[c] = (bs[c] - acc[c] - ((a0 + a1) + (a2 + a3))) * inv_diag[f + c]


class Cholesky:
    """A = L L^T of a sparse SPD matrix `A` in the order `order` (``A[order][:, order]`` is factorised).

    ``solve_permuted(b)`` works in place on a vector already in that order; ``solve(b)`` takes and returns the
    original order. ``nnz``: entries of L.
    """

    def __init__(self, A: sp.spmatrix, order: np.ndarray | None = None):
        A = sp.csc_matrix(A)
        n = A.shape[0]
        self.order = np.arange(n, dtype=np.int64) if order is None else np.asarray(order, np.int64)
        Ap = A[self.order][:, self.order].tocsc()
        Ap.sort_indices()
        self.lp, self.li, self.lx = _chol(Ap.indptr.astype(np.int64), Ap.indices.astype(np.int64), Ap.data, n)
        self.inv_diag = 1.0 / self.lx[self.lp[:-1]]
        self.nnz = int(self.lp[-1])
        self.sn = _supernodes(self.lp, self.li, self.lx)           # first, rptr, rows, off, blocks
        self.n_supernodes = len(self.sn[0]) - 1
        self.tmp = np.empty(int(np.diff(self.sn[1]).max(initial=0)))
        self.acc = np.empty(int(np.diff(self.sn[0]).max(initial=0)))

    def solve_permuted(self, b: np.ndarray) -> np.ndarray:
        """b <- A^-1 b in place, b in the factor's order."""
        f = self.sn
        sn_solve(f[0], f[1], f[2], f[3], f[4], self.inv_diag, b, self.tmp, self.acc)
        return b

    def solve(self, b: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(b[self.order], dtype=float)
        self.solve_permuted(x)
        out = np.empty_like(x)
        out[self.order] = x
        return out
