"""Cohesive links at t = 0 (the interaction-range criterion) and the particle -> link CSR index."""

from __future__ import annotations

import numpy as np
from numba import njit

from femdem.dem.neighbours import find_pairs
from femdem.errors import InputError


def create_links(particle_x: np.ndarray, particle_radius: np.ndarray, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (a < b) with ``gamma (R_a + R_b) >= D_ab`` and their distances D_init [m] (O(N) cell lists)."""
    if not gamma >= 1.0:
        raise InputError(f"dem.gamma = {gamma:g}: must be >= 1")
    pairs, dist = find_pairs(particle_x, particle_radius, gamma)
    if np.any(dist <= 0.0):
        k = int(np.argmin(dist))
        raise InputError(f"packing: spheres {pairs[k, 0]} and {pairs[k, 1]} have the same centre")
    return pairs, dist


def mean_coordination(n_particles: int, n_links: int) -> float:
    """Mean number of links per particle, 2 n_links / n_particles."""
    return 2.0 * n_links / max(n_particles, 1)


@njit(cache=True)
def _csr(pairs, n, start, entry):
    m = pairs.shape[0]
    for p in range(n + 1):
        start[p] = 0
    for l in range(m):
        start[pairs[l, 0] + 1] += 1
        start[pairs[l, 1] + 1] += 1
    for p in range(n):
        start[p + 1] += start[p]
    fill = start[:n].copy()
    for l in range(m):
        for side in range(2):
            p = pairs[l, side]
            entry[fill[p]] = 2 * l + side
            fill[p] += 1


def link_csr(pairs: np.ndarray, n_particles: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR index particle -> (2 link + side), in link order for each particle."""
    start = np.empty(n_particles + 1, np.int64)
    entry = np.empty(2 * pairs.shape[0], np.int64)
    _csr(np.ascontiguousarray(pairs, dtype=np.int64), n_particles, start, entry)
    return start, entry
