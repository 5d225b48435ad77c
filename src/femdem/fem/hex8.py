"""Trilinear 8-node hexahedron (hex8) on the reference cube [-1, 1]^3.

Node order (VTK, gmsh, meshio ``hexahedron``, Abaqus C3D8)::

           7 -------- 6          zeta
          /|         /|           |  eta
         4 -------- 5 |           | /
         | 3 -------|-2           |/
         |/         |/            +---- xi
         0 -------- 1

``N_a(xi) = 1/8 (1 + xi_a xi)(1 + eta_a eta)(1 + zeta_a zeta)`` with ``(xi_a, eta_a, zeta_a)`` the corner
signs in `REF_NODES`. Full 2x2x2 Gauss integration: exact for the stiffness and for the alpha-weighted row-sum
mass (trilinear alpha) of a parallelepiped; on a general hexahedron det J is not constant and both are
approximations of the usual O(h^2) quadrature accuracy.
"""

from __future__ import annotations

import numpy as np
from numba import njit

NAME = "hex8"
MESHIO_NAME = "hexahedron"
N_NODES = 8

REF_NODES = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                      [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=np.float64)

#: local node lists of the six faces, ordered so that the right-hand normal points out of the element
FACES = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4],
                  [2, 3, 7, 6], [0, 4, 7, 3], [1, 2, 6, 5]], dtype=np.int64)

_G = 1.0 / np.sqrt(3.0)
#: 2x2x2 Gauss points (n_qp, 3) and weights (n_qp,)
QP_POINTS = np.array([[sx * _G, sy * _G, sz * _G] for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)],
                     dtype=np.float64)
QP_WEIGHTS = np.ones(8, dtype=np.float64)
#: the mass uses the same rule (exact for  int alpha rho N_i  on parallelepipeds, alpha trilinear)
MASS_QP_POINTS = QP_POINTS
MASS_QP_WEIGHTS = QP_WEIGHTS

#: face quadrature (2x2 Gauss on the bilinear quad face, reference square [-1, 1]^2)
FACE_QP_POINTS = np.array([[sx * _G, sy * _G] for sy in (-1, 1) for sx in (-1, 1)], dtype=np.float64)
FACE_QP_WEIGHTS = np.ones(4, dtype=np.float64)


@njit(cache=True)
def shape(xi, N, dN):
    """Shape functions `N` (8,) and reference gradients `dN` (8, 3) at `xi` (3,); outputs filled in place."""
    x, y, z = xi[0], xi[1], xi[2]
    for a in range(8):
        sa = 2.0 * ((a + 1) // 2 % 2) - 1.0          # -1 1 1 -1 -1 1 1 -1
        sb = 2.0 * ((a // 2) % 2) - 1.0              # -1 -1 1 1 -1 -1 1 1
        sc = 2.0 * (a // 4) - 1.0                    # -1 -1 -1 -1 1 1 1 1
        fx = 1.0 + sa * x
        fy = 1.0 + sb * y
        fz = 1.0 + sc * z
        N[a] = 0.125 * fx * fy * fz
        dN[a, 0] = 0.125 * sa * fy * fz
        dN[a, 1] = 0.125 * sb * fx * fz
        dN[a, 2] = 0.125 * sc * fx * fy


@njit(cache=True)
def outside(xi):
    """How far `xi` lies outside the reference cube (<= 0 inside), in reference units."""
    return max(abs(xi[0]), abs(xi[1]), abs(xi[2])) - 1.0


def face_shape(s):
    """Bilinear face shape functions (4,) and their gradients (4, 2) at face coordinates `s` (2,)."""
    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
    fx = 1.0 + signs[:, 0] * s[0]
    fy = 1.0 + signs[:, 1] * s[1]
    N = 0.25 * fx * fy
    dN = 0.25 * np.stack([signs[:, 0] * fy, signs[:, 1] * fx], axis=1)
    return N, dN
