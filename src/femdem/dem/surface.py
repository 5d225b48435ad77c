r"""The free-surface layer of a packing and the correction of its links (docs/dem-law.md §surface).

Why: a packing's spheres lie inside the body, so its outermost layer of spheres has no neighbours beyond it and no
link reaches the band between the body's face and their centres. Each free face of a DEM body is softer than
the interior by about one sphere radius of material (`femdem study bending`: the uniaxial E of a prism with 5,
10, 20 spheres across is 27.2, 33.1, 36.9 GPa at the same micro parameters, and a strip with 10 across is 1.24x
softer in bending than the continuum of the modulus calibrated on a 12-across specimen). Calibration absorbs the
layer into E_DE for its specimen's size only, and bending, whose outer fibres carry the load, feels it more.

The correction: a link between two spheres of the free-surface layer stands for `surface_factor` (c) times its
section, its stiffnesses and its strengths alike (the same strain at failure), so that the layer carries the
in-plane stress of the missing band. c is chosen by one condition on the network, not on any test result: the
modulus of a prism does not depend on how many spheres it has across (`surface_factor_for_size_independence`,
`femdem calibrate --surface-factor auto`).

A sphere belongs to the free-surface layer when one of 14 probes at (1 + gap) R from its centre (the 6 axes and
the 8 diagonals) lies outside the body, with gap = 0.5: the spheres that touch a face (a packing's first layer
sits at gap 0, its second beyond 1.4 R).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: probe distance beyond the radius, relative to it
SURFACE_GAP = 0.5


def _probe_directions() -> np.ndarray:
    axes = np.vstack([np.eye(3), -np.eye(3)])
    diag = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float) / np.sqrt(3.0)
    return np.vstack([axes, diag])


def free_surface_spheres(particle_x: np.ndarray, particle_radius: np.ndarray,
                         inside: Callable[[np.ndarray], np.ndarray], *, gap: float = SURFACE_GAP) -> np.ndarray:
    """(n,) bool: the spheres of the free-surface layer of the body whose membership test is `inside` (points
    (m, 3) -> bool (m,)): a probe at (1 + gap) R from the centre lies outside the body."""
    x = np.asarray(particle_x, float)
    r = np.asarray(particle_radius, float)
    dirs = _probe_directions()
    probes = x[:, None, :] + ((1.0 + gap) * r)[:, None, None] * dirs[None, :, :]
    outside = ~np.asarray(inside(probes.reshape(-1, 3)), bool).reshape(len(x), len(dirs))
    return outside.any(axis=1)


def box_inside(lo, hi) -> Callable[[np.ndarray], np.ndarray]:
    """The membership test of the box [lo, hi]."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return lambda p: np.all((p >= lo) & (p <= hi), axis=1)


def surface_link_factor(link_pairs: np.ndarray, surface: np.ndarray | None, factor: float) -> np.ndarray | None:
    """Per link: `factor` where both spheres belong to the free-surface layer, else 1; None when nothing changes."""
    if surface is None or factor == 1.0:
        return None
    both = surface[link_pairs[:, 0]] & surface[link_pairs[:, 1]]
    return np.where(both, float(factor), 1.0)
