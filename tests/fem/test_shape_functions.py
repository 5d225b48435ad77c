"""Element identities: partition of unity, nodality, reference gradients vs finite differences, and the
physical gradients returned by `shape_at` vs finite differences of the isoparametric map."""

import numpy as np

from femdem.fem import locate_points, shape_at
from femdem.fem.elements import shape_values

from conftest import distorted_box


def _random_ref_points(elem_type, n, seed=0):
    rng = np.random.default_rng(seed)
    if elem_type.name == "HEX8":
        return rng.uniform(-1, 1, (n, 3))
    return rng.dirichlet(np.ones(4), n)[:, 1:]      # uniform in the reference simplex


def test_partition_of_unity_and_zero_gradient_sum(elem_type):
    xi = _random_ref_points(elem_type, 50)
    N, dN = shape_values(elem_type, xi)
    np.testing.assert_allclose(N.sum(axis=1), 1.0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(dN.sum(axis=1), 0.0, rtol=0, atol=1e-14)


def test_nodality(elem_type):
    N, _ = shape_values(elem_type, elem_type.module.REF_NODES)
    np.testing.assert_allclose(N, np.eye(elem_type.n_nodes), rtol=0, atol=1e-15)


def test_linear_completeness(elem_type):
    """sum_a N_a(xi) xi_a = xi: the map of the reference element onto itself is the identity."""
    xi = _random_ref_points(elem_type, 30, seed=3)
    N, dN = shape_values(elem_type, xi)
    ref = elem_type.module.REF_NODES
    np.testing.assert_allclose(N @ ref, xi, rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.einsum("pak,ai->pik", dN, ref), np.broadcast_to(np.eye(3), (len(xi), 3, 3)),
                               rtol=0, atol=1e-14)


def test_reference_gradients_match_finite_differences(elem_type):
    xi = _random_ref_points(elem_type, 20, seed=1) * 0.9
    _, dN = shape_values(elem_type, xi)
    eps = 1e-6
    for k in range(3):
        step = np.zeros(3)
        step[k] = eps
        Np, _ = shape_values(elem_type, xi + step)
        Nm, _ = shape_values(elem_type, xi - step)
        np.testing.assert_allclose((Np - Nm) / (2 * eps), dN[:, :, k], rtol=0, atol=1e-9)


def test_physical_gradients_match_finite_differences(elem_type):
    """dN_a/dx from shape_at vs central differences of N_a(xi(x)) located at x +- eps e_k."""
    mesh = distorted_box(elem_type, counts=(2, 2, 2), amount=0.15, seed=4)
    rng = np.random.default_rng(5)
    e = rng.integers(0, mesh.n_elems, 10)
    xi = _random_ref_points(elem_type, 10, seed=10)
    xi = 0.5 * xi if elem_type.name == "HEX8" else 0.5 * xi + 0.1      # well inside
    N, dNdx = shape_at(mesh, e, xi)
    x = np.einsum("pa,pai->pi", N, mesh.node_x[mesh.elem_nodes[e]])
    eps = 1e-6
    for k in range(3):
        fd = []
        for sign in (1, -1):
            p = x.copy()
            p[:, k] += sign * eps
            # evaluate the same element's shape functions at the shifted point (inverse map, no containment)
            from femdem.fem.locate import _inverse_map
            vals = []
            for i in range(len(p)):
                xi_i = np.empty(3)
                npe = mesh.elem_nodes.shape[1]
                ok = _inverse_map(int(mesh.elem_type), mesh.node_x, mesh.elem_nodes, e[i], p[i], xi_i,
                                  np.empty(npe), np.empty((npe, 3)), np.empty((3, 3)), np.empty(3), np.empty(3))
                assert ok
                vals.append(shape_values(mesh.elem_type, xi_i)[0][0])
            fd.append(np.array(vals))
        np.testing.assert_allclose((fd[0] - fd[1]) / (2 * eps), dNdx[:, :, k], rtol=0, atol=1e-6 * np.abs(dNdx).max())


def test_locate_points_inverts_the_map(elem_type):
    mesh = distorted_box(elem_type, counts=(4, 3, 3), amount=0.2, seed=7)
    rng = np.random.default_rng(8)
    pts = rng.uniform([0, 0, 0], [1.0, 0.8, 0.6], (400, 3))
    pts = np.vstack([pts, mesh.node_x, mesh.node_x[mesh.elem_nodes[:, :2]].mean(axis=1)])   # nodes and edges
    elem, xi = locate_points(mesh, pts)
    assert (elem >= 0).all()
    N, _ = shape_at(mesh, elem, xi)
    back = np.einsum("pa,pai->pi", N, mesh.node_x[mesh.elem_nodes[elem]])
    np.testing.assert_allclose(back, pts, rtol=0, atol=1e-12)
    outside = [elem_type.module.outside(x) for x in xi]
    assert max(outside) <= 1e-9


def test_locate_points_outside_and_strict(elem_type):
    import pytest

    from femdem.errors import InputError

    mesh = distorted_box(elem_type, counts=(2, 2, 2))
    elem, _ = locate_points(mesh, [[0.5, 0.4, 0.3], [1.2, 0.4, 0.3], [-1e-3, 0.1, 0.1]])
    assert elem[0] >= 0 and elem[1] == -1 and elem[2] == -1
    with pytest.raises(InputError, match=r"point 1 at \(1.2, 0.4, 0.3\) lies outside"):
        locate_points(mesh, [[0.5, 0.4, 0.3], [1.2, 0.4, 0.3]], strict=True)


def test_shape_at_reproduces_linear_fields(elem_type):
    """For u(x) = G x + c, sum_a N_a u_a = u(x) and sum_a u_a (dN_a/dx)^T = G at any point."""
    mesh = distorted_box(elem_type, counts=(3, 2, 2), amount=0.2, seed=9)
    G = np.array([[0.1, -0.3, 0.2], [0.05, 0.4, -0.1], [0.3, 0.2, -0.25]])
    c = np.array([1.0, -2.0, 0.5])
    node_u = mesh.node_x @ G.T + c
    pts = np.random.default_rng(1).uniform([0, 0, 0], [1.0, 0.8, 0.6], (200, 3))
    elem, xi = locate_points(mesh, pts, strict=True)
    N, dNdx = shape_at(mesh, elem, xi)
    ue = node_u[mesh.elem_nodes[elem]]
    np.testing.assert_allclose(np.einsum("pa,pai->pi", N, ue), pts @ G.T + c, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("pai,paj->pij", ue, dNdx), np.broadcast_to(G, (len(pts), 3, 3)),
                               rtol=0, atol=1e-12)
