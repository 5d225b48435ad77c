"""Shared meshes for the FEM tests."""

import numpy as np
import pytest

from femdem.fem import ElementType, LinearElastic, Mesh, box_mesh

CONCRETE = LinearElastic(young=30e9, poisson=0.2, density=2400.0)


def distorted_box(elem_type=ElementType.HEX8, counts=(3, 3, 3), size=(1.0, 0.8, 0.6), amount=0.2, seed=0):
    """A box mesh whose interior nodes are moved randomly by up to `amount` element sizes."""
    mesh = box_mesh([0, 0, 0], size, counts=counts, elem_type=elem_type)
    x = mesh.node_x.copy()
    h = np.asarray(size) / np.asarray(counts)
    inner = np.all((x > 1e-9) & (x < np.asarray(size) - 1e-9), axis=1)
    x[inner] += np.random.default_rng(seed).uniform(-amount, amount, (int(inner.sum()), 3)) * h
    return Mesh(x, mesh.elem_nodes, elem_type, "distorted")


@pytest.fixture(params=[ElementType.HEX8, ElementType.TET4], ids=["hex8", "tet4"])
def elem_type(request):
    return request.param
