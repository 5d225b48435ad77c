"""The FE part against a peer: scikit-fem (an independent FE assembly) on the same distorted hex8 mesh.

femdem's stiffness matrix, row-sum lumped masses and the coupling's interpolation operators (N_i(X_j), and the
gradients behind h = 1/2 curl) are compared with scikit-fem's linear elasticity form, its mass form and its hex8 basis
through its own inverse isoparametric map. scikit-fem is a test dependency only.
"""

import numpy as np
import pytest

skfem = pytest.importorskip("skfem")

E, NU, RHO = 30e9, 0.2, 2400.0


@pytest.fixture(scope="module")
def meshes(tmp_path_factory):
    """The same mesh in both codes: a 3 x 2 x 2 block of 0.1 m hex8 with every node moved by up to 2 cm
    (passed through a .vtu, so scikit-fem's element node order becomes femdem's VTK order)."""
    from skfem.io.meshio import to_meshio

    from femdem.fem import read_mesh

    m = skfem.MeshHex.init_tensor(np.linspace(0, 0.3, 4), np.linspace(0, 0.2, 3), np.linspace(0, 0.2, 3))
    p = m.p + 0.02 * np.random.default_rng(0).uniform(-1.0, 1.0, m.p.shape)
    m = skfem.MeshHex(p, m.t)
    path = tmp_path_factory.mktemp("peer") / "block.vtu"
    to_meshio(m).write(path)
    mesh = read_mesh(path)
    np.testing.assert_array_equal(mesh.node_x, m.p.T)          # the same nodes, in the same order
    return m, mesh


def _vector_basis(m):
    from skfem import Basis, ElementHex1, ElementVector

    basis = Basis(m, ElementVector(ElementHex1()), intorder=3)   # 2 x 2 x 2 Gauss points, as femdem's hex8
    perm = basis.nodal_dofs.T.ravel()                            # femdem's dof 3 node + component
    return basis, perm


def test_stiffness_matrix_equals_scikit_fem(meshes):
    from skfem import asm
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    from femdem.fem import LinearElastic, build_model, stiffness_matrix

    m, mesh = meshes
    basis, perm = _vector_basis(m)
    K_peer = asm(linear_elasticity(*lame_parameters(E, NU)), basis).tocsr()[perm][:, perm]
    K = stiffness_matrix(build_model(mesh, LinearElastic(E, NU, RHO)))
    scale = abs(K_peer).max()
    assert abs(K - K_peer).max() < 1e-12 * scale


def test_lumped_masses_are_the_row_sums_of_scikit_fems_mass_matrix(meshes):
    from skfem import BilinearForm, asm
    from skfem.helpers import dot

    from femdem.fem import LinearElastic, build_model

    m, mesh = meshes
    basis, perm = _vector_basis(m)
    M_peer = asm(BilinearForm(lambda u, v, w: RHO * dot(u, v)), basis).tocsr()[perm][:, perm]
    lumped = np.asarray(M_peer.sum(axis=1)).ravel().reshape(-1, 3)
    model = build_model(mesh, LinearElastic(E, NU, RHO))
    np.testing.assert_allclose(lumped, np.repeat(model.node_mass[:, None], 3, axis=1), rtol=1e-12)
    volume = asm(BilinearForm(lambda u, v, w: dot(u, v)), basis).sum() / 3.0     # integral of 1, three times
    np.testing.assert_allclose(model.node_mass.sum(), RHO * volume, rtol=1e-12)


def test_coupling_interpolation_equals_scikit_fems_basis(meshes):
    """k_ij = N_i(X_j) and the gradients of N that h uses, against scikit-fem's hex8 basis evaluated through its
    own isoparametric inverse map (`MappingIsoparametric.invF`) in the element femdem located (scikit-fem's
    reference coordinates in [0, 1]^3 confirm that element); h u = w for the rigid rotation u = w x X."""
    from skfem import ElementHex1

    from femdem.coupling.operators import coupling_operators
    from femdem.fem import locate_points, shape_at

    m, mesh = meshes
    rng = np.random.default_rng(1)
    pts = rng.uniform([0.03, 0.03, 0.03], [0.27, 0.17, 0.17], (300, 3))
    elem, xi = locate_points(mesh, pts)
    k, h = coupling_operators(mesh, elem, xi)
    mapping = m.mapping()
    X = mapping.invF(pts.T[:, :, None], tind=elem)                       # (3, n, 1) reference coordinates
    assert X.min() >= -1e-12 and X.max() <= 1 + 1e-12
    invDF = mapping.invDF(X, tind=elem)                                  # (3, 3, n, 1)
    element = ElementHex1()
    n, n_nodes = len(pts), mesh.node_x.shape[0]
    P, G = np.zeros((n, n_nodes)), np.zeros((n, n_nodes, 3))
    for i in range(8):                                                   # scikit-fem's local node i
        phi, dphi = element.lbasis(X, i)
        cols = m.t[i, elem]
        P[np.arange(n), cols] = phi[:, 0]
        G[np.arange(n), cols] = np.einsum("lkn,ln->nk", invDF[:, :, :, 0], dphi[:, :, 0])
    np.testing.assert_allclose(P.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(k.toarray(), np.kron(P, np.eye(3)), rtol=0, atol=1e-12)
    N, dNdx = shape_at(mesh, elem, xi)
    grad = np.zeros_like(G)
    grad[np.arange(n)[:, None], mesh.elem_nodes[elem]] = dNdx
    assert np.abs(grad - G).max() < 1e-12 * np.abs(G).max()
    # h = 1/2 [grad N]x from the peer's gradients: (h u)_j = 1/2 sum_i grad N_i(X_j) x u_i for any u
    u = rng.standard_normal((n_nodes, 3))
    h_peer = 0.5 * np.cross(G, u[None, :, :]).sum(axis=1)
    np.testing.assert_allclose((h @ u.ravel()).reshape(-1, 3), h_peer, rtol=0, atol=1e-12 * np.abs(h_peer).max())
    w = np.array([1e-3, -2e-3, 5e-4])                                    # rigid rotation: h u = w everywhere
    u = np.cross(w, mesh.node_x).ravel()
    np.testing.assert_allclose((h @ u).reshape(-1, 3), np.broadcast_to(w, (n, 3)), rtol=0, atol=1e-15)
