"""Linear 4-node tetrahedron (tet4) on the reference simplex {xi, eta, zeta >= 0, xi + eta + zeta <= 1}.

Node order (VTK, gmsh, meshio ``tetra``, Abaqus C3D4): 0 at the origin, 1 on xi, 2 on eta, 3 on zeta::

    N_0 = 1 - xi - eta - zeta,   N_1 = xi,   N_2 = eta,   N_3 = zeta

The strain is constant: one Gauss point integrates the stiffness exactly, also with a linear weight alpha
(int alpha B^T D B = V alpha(centroid) B^T D B). The row-sum mass with a linear alpha is of degree 2 and uses
the 4-point rule.
"""

from __future__ import annotations

import numpy as np
from numba import njit

NAME = "tet4"
MESHIO_NAME = "tetra"
N_NODES = 4

REF_NODES = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64)

#: local node lists of the four faces, right-hand normal pointing out of the element
FACES = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]], dtype=np.int64)

QP_POINTS = np.array([[0.25, 0.25, 0.25]], dtype=np.float64)
QP_WEIGHTS = np.array([1.0 / 6.0])

_A = 0.5854101966249685   # (5 + 3 sqrt 5) / 20
_B = 0.1381966011250105   # (5 - sqrt 5) / 20
MASS_QP_POINTS = np.array([[_B, _B, _B], [_A, _B, _B], [_B, _A, _B], [_B, _B, _A]], dtype=np.float64)
MASS_QP_WEIGHTS = np.full(4, 1.0 / 24.0)

#: face quadrature (linear triangle: one point at the centroid of the reference triangle)
FACE_QP_POINTS = np.array([[1.0 / 3.0, 1.0 / 3.0]], dtype=np.float64)
FACE_QP_WEIGHTS = np.array([0.5])


@njit(cache=True)
def shape(xi, N, dN):
    """Shape functions `N` (4,) and reference gradients `dN` (4, 3) at `xi` (3,); outputs filled in place."""
    N[0] = 1.0 - xi[0] - xi[1] - xi[2]
    N[1] = xi[0]
    N[2] = xi[1]
    N[3] = xi[2]
    for a in range(4):
        for k in range(3):
            dN[a, k] = 0.0
    for k in range(3):
        dN[0, k] = -1.0
        dN[k + 1, k] = 1.0


@njit(cache=True)
def outside(xi):
    """How far `xi` lies outside the reference simplex (<= 0 inside): the most negative barycentric."""
    return -min(xi[0], xi[1], xi[2], 1.0 - xi[0] - xi[1] - xi[2])


def face_shape(s):
    """Linear triangle shape functions (3,) and their gradients (3, 2) at face coordinates `s` (2,)."""
    N = np.array([1.0 - s[0] - s[1], s[0], s[1]])
    dN = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
    return N, dN
