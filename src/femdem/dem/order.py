"""Spatial order of a packing: the spheres numbered along a Morton (Z-order) curve.

Why: the link kernel reads the rows of both spheres of each link, and the links are sorted by their first sphere;
how far apart in memory the two rows are depends on how the spheres are numbered. A packing file comes in whatever
order its writer chose (YADE's `randomDensePack` tiles a periodic cell; a file may even be shuffled), and the DEM
step slows down by up to half when the neighbours of a sphere are far from it in memory (docs/benchmarks.md,
"Sphere order"). Numbering along a space-filling curve keeps the spheres of every small box of space in a short
range of rows, at every scale, so neighbours are close in memory whatever the size of the model.

`morton_order(x, cell)` is that numbering: centres quantised on a grid of `cell` (by default the mean diameter),
the three cell indices' bits interleaved (x the lowest bit of each triple), the keys sorted (ties by position). It
depends on the positions only, so the same packing gives the same order on any machine and thread count. The case
numbers its packing with it when a model is built and keeps the user's numbering as the spheres' ``id``
(`femdem.case.inputs.dem_packing`).
"""

from __future__ import annotations

import numpy as np

from femdem.errors import InputError

#: the orders a case's packing may take: along the curve, or as the file (or generator) gives it
ORDERS = ("morton", "given")

#: bits of each cell index in a 63-bit key
_BITS = 21


def _spread_bits(v: np.ndarray) -> np.ndarray:
    """The 21 low bits of each uint64 of `v` moved to every third bit (bit k to bit 3 k)."""
    v = v & np.uint64(0x1FFFFF)
    v = (v | (v << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    v = (v | (v << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    v = (v | (v << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    v = (v | (v << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    v = (v | (v << np.uint64(2))) & np.uint64(0x1249249249249249)
    return v


def morton_keys(x: np.ndarray, cell: float) -> np.ndarray:
    """(n,) uint64 Morton keys of the points `x` on a grid of spacing `cell` anchored at their lower corner (the
    spacing grows by powers of two where 2^21 cells would not span the points)."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3:
        raise InputError(f"morton_keys: positions must be (n, 3), not {x.shape}")
    if not (cell > 0.0 and np.isfinite(cell)):
        raise InputError(f"morton_keys: cell = {cell!r}: must be a positive length")
    if len(x) == 0:
        return np.zeros(0, np.uint64)
    lo = x.min(axis=0)
    span = float((x.max(axis=0) - lo).max())
    while span / cell >= 2**_BITS:
        cell *= 2.0
    ijk = np.floor((x - lo) / cell).astype(np.uint64)
    one, two = np.uint64(1), np.uint64(2)
    return _spread_bits(ijk[:, 0]) | (_spread_bits(ijk[:, 1]) << one) | (_spread_bits(ijk[:, 2]) << two)


def morton_order(x: np.ndarray, cell: float | None = None, radius: np.ndarray | None = None) -> np.ndarray:
    """The permutation (int64) that numbers the points `x` along the Morton curve: ``x[order]`` is in curve order.

    `cell` is the grid spacing [m]; by default the mean diameter of `radius` (one sphere a cell), or, without
    radii, the mean spacing of the points in their bounding box. Two centres in one cell are ordered by x, then y,
    then z, so that the order depends on the positions only, not on how they were numbered before."""
    x = np.asarray(x, dtype=np.float64)
    if cell is None:
        if radius is not None and len(radius):
            cell = 2.0 * float(np.mean(radius))
        else:
            extent = np.ptp(x, axis=0) if len(x) else np.zeros(3)
            cell = float(np.prod(np.maximum(extent, 1e-300)) / max(len(x), 1)) ** (1.0 / 3.0) or 1.0
    keys = morton_keys(x, cell)
    return np.lexsort((x[:, 2], x[:, 1], x[:, 0], keys)).astype(np.int64)


def locality(pairs: np.ndarray) -> float:
    """Median |a - b| of the pairs' row indices: how far apart in memory the two spheres of a link are (the figure
    the bench prints next to each order)."""
    pairs = np.asarray(pairs)
    if len(pairs) == 0:
        return 0.0
    return float(np.median(np.abs(pairs[:, 1] - pairs[:, 0])))
