"""Cutting a packing into ranks along its space-filling curve.

A case numbers its spheres along the Morton curve (`femdem.dem.order`); consecutive spheres of that numbering
fill compact boxes of space at every scale, so cutting the numbering into N consecutive ranges cuts space into N
compact pieces (the curve's own recursive bisection). `curve_partition` chooses the cuts so that each range
carries the same work, a sphere counting 1 plus its links (the link kernel dominates a step: docs/benchmarks.md).
"""

from __future__ import annotations

import numpy as np

from femdem.errors import InputError


def sphere_work(n_particles: int, link_pairs: np.ndarray) -> np.ndarray:
    """(n,) the work of each sphere in a step: 1 + its number of links (each link counted at both spheres)."""
    return 1.0 + np.bincount(np.asarray(link_pairs).ravel(), minlength=n_particles).astype(np.float64)


def curve_partition(work: np.ndarray, n_ranks: int) -> np.ndarray:
    """(n_ranks + 1,) int64 cuts of the numbering 0..n: rank k owns spheres cuts[k] .. cuts[k+1] - 1, each range
    carrying about 1 / n_ranks of the total `work` (the first sphere at which the cumulative work passes k / n_ranks
    of it starts rank k). Every rank gets at least one sphere."""
    work = np.asarray(work, dtype=np.float64)
    n = len(work)
    if n_ranks < 1:
        raise InputError(f"MPI: {n_ranks} ranks: need at least 1")
    if n_ranks > n:
        raise InputError(f"MPI: {n_ranks} ranks for {n} spheres: use at most one rank per sphere")
    if np.any(work <= 0) or not np.all(np.isfinite(work)):
        raise InputError("MPI: the work of every sphere must be positive and finite")
    before = np.concatenate([[0.0], np.cumsum(work)[:-1]])       # work of the spheres before each one
    targets = np.arange(1, n_ranks) * (before[-1] + work[-1]) / n_ranks
    cuts = np.searchsorted(before, targets, side="left")
    cuts = np.concatenate([[0], cuts, [n]]).astype(np.int64)
    # at least one sphere a rank (only bites when a few heavy spheres hold most of the work)
    for k in range(1, n_ranks):
        cuts[k] = min(max(cuts[k], cuts[k - 1] + 1), n - (n_ranks - k))
    return cuts


def owners(cuts: np.ndarray) -> np.ndarray:
    """(n,) int32, the rank that owns each sphere of the ranges `cuts`."""
    cuts = np.asarray(cuts)
    return np.repeat(np.arange(len(cuts) - 1, dtype=np.int32), np.diff(cuts))
