r"""Hex8 with incompatible modes (Wilson, Taylor, Beresford & Wilson 1976; Taylor's patch-test correction), for
members with few elements across their depth (docs/fem.md "Bending").

Fully integrated trilinear hex8 locks in bending: a 0.8 m strip with 4 elements through its 80 mm depth is 13 %
too stiff in three-point bending (`femdem study bending`). Three quadratic bubble modes per displacement
component, P_k = 1 - xi_k^2 (k = 1, 2, 3), enrich each element's displacement, u = sum_a N_a u_a + sum_k P_k alpha_k;
their 9 amplitudes are internal to the element and condensed out statically,

    K_e = K_uu - K_ua K_aa^-1 K_au,

so the element keeps its 24 dofs, its lumped mass and the explicit kernels (the force is still K_e u_e). The
modes' gradients use the Jacobian at the element's centre, scaled by det J_0 / det J (Taylor's correction): every
element then passes the patch test, also distorted. On a parallelepiped the modes' gradient averages to zero over
the element, so the element's mean strain (the stress the FE warning and the adaptive criterion read) is the
compatible one's.
"""

from __future__ import annotations

import numpy as np

from femdem.fem import hex8


def _jacobians(X: np.ndarray, points: np.ndarray) -> np.ndarray:
    """J (n, n_points, 3, 3), J_ij = dx_i / dxi_j, of the hex8 elements with node coordinates X (n, 8, 3)."""
    N = np.empty(8)
    dN = np.empty((len(points), 8, 3))
    for q, xi in enumerate(points):
        hex8.shape(np.ascontiguousarray(xi, dtype=np.float64), N, dN[q])
    return np.einsum("nai,qaj->nqij", X, dN)


def condensed_stiffness(X: np.ndarray, shape_grad: np.ndarray, shape_wdetj: np.ndarray, lam: float, mu: float,
                        chunk: int = 2048) -> np.ndarray:
    """The condensed (n, 24, 24) stiffness of hex8 elements with incompatible modes.

    X : (n, 8, 3) node coordinates of each shape's element; shape_grad (n, 8, 8, 3), shape_wdetj (n, 8): the
    compatible gradients and integration weights at the 2x2x2 Gauss points (any bridging weight alpha included in
    the weights, as for the plain element)."""
    from femdem.fem.geometry import shape_stiffness

    n = len(X)
    out = np.empty((n, 24, 24))
    qp = hex8.QP_POINTS
    for s0 in range(0, n, chunk):
        Xs = X[s0:s0 + chunk]
        J0 = _jacobians(Xs, np.zeros((1, 3)))[:, 0]                   # (m, 3, 3)
        Jq = _jacobians(Xs, qp)                                      # (m, 8, 3, 3)
        det0 = np.linalg.det(J0)
        detq = np.linalg.det(Jq)
        J0invT = np.linalg.inv(J0).transpose(0, 2, 1)
        # reference gradient of P_k at each point: -2 xi_k e_k  ->  (8 points, 3 modes, 3)
        dP = np.zeros((len(qp), 3, 3))
        for k in range(3):
            dP[:, k, k] = -2.0 * qp[:, k]
        g_inc = np.einsum("mij,qkj->mqki", J0invT, dP) * (det0[:, None] / detq)[:, :, None, None]
        g = np.concatenate([shape_grad[s0:s0 + chunk], g_inc], axis=2)    # (m, 8, 11, 3)
        K = shape_stiffness(g, shape_wdetj[s0:s0 + chunk], lam, mu)        # (m, 33, 33)
        Kuu, Kua, Kaa = K[:, :24, :24], K[:, :24, 24:], K[:, 24:, 24:]
        out[s0:s0 + chunk] = Kuu - Kua @ np.linalg.solve(Kaa, Kua.transpose(0, 2, 1))
    return 0.5 * (out + out.transpose(0, 2, 1))
