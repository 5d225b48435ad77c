"""Element types and their common signature.

Every element module (`hex8`, `tet4`) provides the same names: ``NAME``, ``MESHIO_NAME``, ``N_NODES``,
``REF_NODES``, ``FACES`` (outward-ordered local face nodes), ``QP_POINTS``/``QP_WEIGHTS`` (stiffness),
``MASS_QP_POINTS``/``MASS_QP_WEIGHTS`` (row-sum mass), ``FACE_QP_POINTS``/``FACE_QP_WEIGHTS`` (pressure),
the Numba functions ``shape(xi, N, dN)`` and ``outside(xi)``, and ``face_shape(s) -> (N, dN)``.
"""

from __future__ import annotations

import enum
from types import ModuleType

import numpy as np

from femdem.fem import hex8, tet4


class ElementType(enum.IntEnum):
    """The element family of a mesh (one family per mesh). The value is what kernels branch on."""

    HEX8 = 0
    TET4 = 1

    @property
    def module(self) -> ModuleType:
        return _MODULES[self]

    @property
    def n_nodes(self) -> int:
        return self.module.N_NODES

    @property
    def meshio_name(self) -> str:
        return self.module.MESHIO_NAME

    @classmethod
    def from_meshio(cls, name: str) -> "ElementType | None":
        return _BY_MESHIO.get(name)


_MODULES = {ElementType.HEX8: hex8, ElementType.TET4: tet4}
_BY_MESHIO = {m.MESHIO_NAME: t for t, m in _MODULES.items()}


def shape_values(elem_type: ElementType, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shape functions (n_pts, n_nodes) and reference gradients (n_pts, n_nodes, 3) at reference `points`."""
    mod = elem_type.module
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    N = np.empty((len(points), mod.N_NODES))
    dN = np.empty((len(points), mod.N_NODES, 3))
    for p, xi in enumerate(points):
        mod.shape(xi, N[p], dN[p])
    return N, dN
