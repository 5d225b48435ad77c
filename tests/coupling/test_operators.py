"""k and h operators: partition of unity, exact linear interpolation, rigid rotation, zero for pure strain."""

import numpy as np
import pytest

from femdem import fem
from femdem.coupling.operators import coupling_operators


def _distorted_mesh(elem_type):
    mesh = fem.box_mesh([0, 0, 0], [1.0, 0.8, 0.6], counts=(3, 3, 2), elem_type=elem_type)
    rng = np.random.default_rng(4)
    x = mesh.node_x.copy()
    x += 0.08 * rng.uniform(-1, 1, x.shape)       # distorted elements (boundary nodes too)
    return fem.Mesh(x, mesh.elem_nodes, elem_type)


def _points(mesh, rng):
    """Random interior points plus points exactly on nodes, edge mid-points and face centres."""
    xe = mesh.node_x[mesh.elem_nodes]
    e = rng.integers(0, mesh.n_elems, 60)
    w = rng.dirichlet(np.ones(mesh.elem_nodes.shape[1]), 60)
    inner = np.einsum("pa,pak->pk", w, xe[e])
    nodes = mesh.node_x[rng.choice(mesh.n_nodes, 10, replace=False)]
    a = mesh.elem_nodes[:, 0]
    b = mesh.elem_nodes[:, 1]
    edges = 0.5 * (mesh.node_x[a[:10]] + mesh.node_x[b[:10]])
    return np.concatenate([inner, nodes, edges])


@pytest.fixture(params=[fem.ElementType.HEX8, fem.ElementType.TET4], ids=["hex8", "tet4"])
def located(request):
    mesh = _distorted_mesh(request.param)
    pts = _points(mesh, np.random.default_rng(1))
    elem, xi = fem.locate_points(mesh, pts, tol=1e-6, strict=True)
    K, H = coupling_operators(mesh, elem, xi)
    return mesh, pts, K, H


def test_k_rows_sum_to_one(located):
    mesh, pts, K, H = located
    s = np.asarray(K.sum(axis=1)).ravel()
    np.testing.assert_allclose(s, 1.0, rtol=0, atol=1e-12)


def test_k_interpolates_linear_fields_exactly(located):
    mesh, pts, K, H = located
    A = np.array([[0.3, -1.2, 0.5], [2.0, 0.1, -0.4], [0.7, 0.9, 1.1]])
    b = np.array([0.01, -0.02, 0.03])
    u = mesh.node_x @ A.T + b
    np.testing.assert_allclose((K @ u.reshape(-1)).reshape(-1, 3), pts @ A.T + b, rtol=0, atol=1e-12)


def test_h_of_rigid_rotation_is_the_rotation_vector(located):
    mesh, pts, K, H = located
    omega = np.array([0.3, -0.5, 0.8])
    u = np.cross(omega, mesh.node_x) + np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose((H @ u.reshape(-1)).reshape(-1, 3), np.broadcast_to(omega, pts.shape),
                               rtol=0, atol=1e-12)


def test_h_of_pure_strain_is_zero(located):
    mesh, pts, K, H = located
    S = np.array([[1.0, 0.4, -0.3], [0.4, -2.0, 0.6], [-0.3, 0.6, 0.5]])
    u = mesh.node_x @ S.T
    np.testing.assert_allclose(H @ u.reshape(-1), 0.0, rtol=0, atol=1e-12)


def test_h_is_half_curl_of_a_linear_field(located):
    mesh, pts, K, H = located
    A = np.array([[0.3, -1.2, 0.5], [2.0, 0.1, -0.4], [0.7, 0.9, 1.1]])
    curl = np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])
    got = (H @ (mesh.node_x @ A.T).reshape(-1)).reshape(-1, 3)
    np.testing.assert_allclose(got, np.broadcast_to(0.5 * curl, pts.shape), rtol=0, atol=1e-12)


@pytest.mark.parametrize("rotations", [True, False])
def test_structured_kernels_equal_the_sparse_matrices(located, rotations):
    import scipy.sparse as sp

    from femdem.coupling.operators import StructuredG

    mesh, pts, K, H = located
    elem, xi = fem.locate_points(mesh, pts, tol=1e-6)
    ops = StructuredG(mesh, elem, xi, rotations)
    G = sp.vstack([K, H]).tocsr() if rotations else K
    rng = np.random.default_rng(2)
    u = rng.standard_normal(3 * mesh.n_nodes)
    lam = rng.standard_normal(G.shape[0])
    np.testing.assert_allclose(ops.matvec(u), G @ u, rtol=0, atol=1e-12 * np.abs(G @ u).max())
    np.testing.assert_allclose(ops.rmatvec(lam), G.T @ lam, rtol=0, atol=1e-12 * np.abs(G.T @ lam).max())
