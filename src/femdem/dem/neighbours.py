"""O(N) neighbour search with cell lists.

`find_pairs(x, r, factor)` returns every pair (a, b), a < b, with ``|x_b - x_a| <= factor (r_a + r_b)``.
The cell edge is ``2 factor max(r)`` so that only the 27 surrounding cells need to be visited. Counts
are made per particle in parallel, turned into offsets by a prefix sum and filled in a second pass, so
the output order is deterministic (sorted by a, then by cell order) whatever the thread count.

Cell layout (flattened index ``c = (ix * ny + iy) * nz + iz``)::

    cell_start[c] .. cell_start[c+1]  ->  slots in cell_items holding the particle ids of cell c
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True)
def _bin_particles(x, lo, inv_cell, dims, cell_of, cell_start, cell_items):
    n = x.shape[0]
    ncell = dims[0] * dims[1] * dims[2]
    for c in range(ncell + 1):
        cell_start[c] = 0
    for i in range(n):
        ix = min(max(int((x[i, 0] - lo[0]) * inv_cell), 0), dims[0] - 1)
        iy = min(max(int((x[i, 1] - lo[1]) * inv_cell), 0), dims[1] - 1)
        iz = min(max(int((x[i, 2] - lo[2]) * inv_cell), 0), dims[2] - 1)
        c = (ix * dims[1] + iy) * dims[2] + iz
        cell_of[i] = c
        cell_start[c + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:ncell].copy()
    for i in range(n):
        c = cell_of[i]
        cell_items[fill[c]] = i
        fill[c] += 1


@njit(parallel=True, cache=True)
def _pair_pass(x, r, factor, dims, cell_of, cell_start, cell_items, offsets, pairs, dist, fill):
    """fill=False: count pairs per particle into offsets[i+1]; fill=True: write them at offsets[i]."""
    n = x.shape[0]
    for i in prange(n):
        c = cell_of[i]
        iz = c % dims[2]
        iy = (c // dims[2]) % dims[1]
        ix = c // (dims[1] * dims[2])
        k = offsets[i] if fill else 0
        for dx in range(-1, 2):
            jx = ix + dx
            if jx < 0 or jx >= dims[0]:
                continue
            for dy in range(-1, 2):
                jy = iy + dy
                if jy < 0 or jy >= dims[1]:
                    continue
                for dz in range(-1, 2):
                    jz = iz + dz
                    if jz < 0 or jz >= dims[2]:
                        continue
                    cj = (jx * dims[1] + jy) * dims[2] + jz
                    for s in range(cell_start[cj], cell_start[cj + 1]):
                        j = cell_items[s]
                        if j <= i:
                            continue
                        d0 = x[j, 0] - x[i, 0]
                        d1 = x[j, 1] - x[i, 1]
                        d2 = x[j, 2] - x[i, 2]
                        d = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
                        if d <= factor * (r[i] + r[j]):
                            if fill:
                                pairs[k, 0] = i
                                pairs[k, 1] = j
                                dist[k] = d
                            k += 1
        if not fill:
            offsets[i + 1] = k


@njit(cache=True)
def _sort_pairs_within_rows(offsets, pairs, dist):
    # rows are visited in cell order; sort each row by partner id for a canonical order
    n = offsets.shape[0] - 1
    for i in range(n):
        a, b = offsets[i], offsets[i + 1]
        if b - a > 1:
            order = np.argsort(pairs[a:b, 1])
            p = pairs[a:b, 1].copy()
            d = dist[a:b].copy()
            for t in range(b - a):
                pairs[a + t, 1] = p[order[t]]
                dist[a + t] = d[order[t]]


class CellGrid:
    """Cell-list binning of particles, reusable for several searches on the same positions."""

    def __init__(self, particle_x: np.ndarray, cell_size: float):
        x = np.ascontiguousarray(particle_x, dtype=np.float64)
        n = x.shape[0]
        lo = x.min(axis=0) - 1e-12
        hi = x.max(axis=0) + 1e-12
        extent = np.maximum(hi - lo, cell_size)
        # never more cells than ~8 per particle: huge empty grids cost memory, not accuracy
        size = float(cell_size)
        while np.prod(np.maximum(np.floor(extent / size), 1)) > 8 * n + 27:
            size *= 1.26
        self.dims = np.maximum(np.floor(extent / size), 1).astype(np.int64)
        self.cell_size = size
        self.lo = lo
        self.cell_of = np.empty(n, np.int64)
        self.cell_start = np.empty(int(np.prod(self.dims)) + 1, np.int64)
        self.cell_items = np.empty(n, np.int64)
        _bin_particles(x, lo, 1.0 / size, self.dims, self.cell_of, self.cell_start, self.cell_items)


def find_pairs(particle_x: np.ndarray, particle_radius: np.ndarray, factor: float) -> tuple[np.ndarray, np.ndarray]:
    """All pairs within ``factor (r_a + r_b)``.

    Parameters
    ----------
    particle_x : (n, 3) float64 [m]
    particle_radius : (n,) float64 [m]
    factor : float, >= 1 for links (the interaction range gamma), 1 for contacts

    Returns
    -------
    pairs : (m, 2) int64, a < b, sorted by a then b
    dist : (m,) float64 centre distance [m]
    """
    x = np.ascontiguousarray(particle_x, dtype=np.float64)
    r = np.ascontiguousarray(particle_radius, dtype=np.float64)
    n = x.shape[0]
    if n < 2:
        return np.empty((0, 2), np.int64), np.empty(0)
    grid = CellGrid(x, 2.0 * factor * float(r.max()))
    offsets = np.zeros(n + 1, np.int64)
    dummy_p = np.empty((0, 2), np.int64)
    dummy_d = np.empty(0)
    _pair_pass(x, r, factor, grid.dims, grid.cell_of, grid.cell_start, grid.cell_items, offsets, dummy_p, dummy_d, False)
    offsets = np.cumsum(offsets)
    m = int(offsets[-1])
    pairs = np.empty((m, 2), np.int64)
    dist = np.empty(m)
    _pair_pass(x, r, factor, grid.dims, grid.cell_of, grid.cell_start, grid.cell_items, offsets, pairs, dist, True)
    _sort_pairs_within_rows(offsets, pairs, dist)
    return pairs, dist
