"""Regions, weights and bad inputs of the bridging domain."""

import numpy as np
import pytest

from femdem import fem
from femdem.coupling import bridging_domain
from femdem.dem.regions import Box
from femdem.errors import InputError


def test_alpha_linear_across_the_overlap_and_weights(block):
    br, fe, dem, mat = block
    h = br.elem_size
    np.testing.assert_allclose(h, 4e-3, rtol=1e-12)
    d = br.de_region.signed_distance(br.fe_mesh.node_x)
    np.testing.assert_allclose(br.node_alpha, np.clip(d / h, br.floor, 1.0), rtol=0, atol=1e-14)
    # spheres: alpha interpolated, in [0, 1]; weights 1 - alpha with the floor
    assert br.particle_alpha.min() >= 0.0 and br.particle_alpha.max() <= 1.0
    np.testing.assert_allclose(br.particle_weight, np.maximum(1 - br.particle_alpha, br.floor), rtol=0, atol=0)
    # DE-only spheres (inside the core) weigh 1; every coupled sphere lies in the overlap
    core = br.de_region.signed_distance(br.particle_x) < 0
    assert (br.particle_weight[core] == 1.0).all()
    assert set(br.coupled) == set(np.flatnonzero(~core))
    # link weights at the mid-points; the DE model carries them
    assert dem.link_weight.min() >= br.floor and dem.link_weight.max() <= 1.0
    assert np.ptp(dem.link_weight) > 0.5
    assert br.de_layers > 1.5 and br.de_layers < 2.5   # ~2 layers of 2 mm spheres across one 4 mm element


def test_alpha_continuous_across_elements(block):
    br = block[0]
    # points on shared faces evaluate to the same alpha from both sides (shape-function interpolation)
    x = np.array([[1.5e-3, 12e-3, 12e-3], [4e-3, 12.3e-3, 9.1e-3], [20.5e-3, 4e-3, 4e-3]])
    a = br.alpha_at(x)
    np.testing.assert_allclose(a, np.clip(br.de_region.signed_distance(x) / br.width, br.floor, 1.0),
                               rtol=0, atol=1e-12)


def _setup(n=1, lo=2, hi=4, pack=(1, 5)):
    mesh = fem.box_mesh([0, 0, 0], [24e-3] * 3, counts=(6, 6, 6))
    core = Box((lo * 4e-3,) * 3, (hi * 4e-3,) * 3)
    rng = np.random.default_rng(0)
    x = rng.uniform(pack[0] * 4e-3, pack[1] * 4e-3, (300, 3))
    return mesh, core, x, np.full(300, 1e-3)


def test_de_region_outside_the_mesh():
    mesh, _, x, r = _setup()
    with pytest.raises(InputError, match="outside the FE mesh"):
        bridging_domain(Box((30e-3,) * 3, (40e-3,) * 3), mesh, x, r, 1)


def test_overlap_without_spheres():
    mesh, core, x, r = _setup()
    inner = x[core.signed_distance(x) < 0]
    with pytest.raises(InputError, match="contains no sphere"):
        bridging_domain(core, mesh, inner, np.full(len(inner), 1e-3), 1)


def test_sphere_of_the_overlap_outside_every_element():
    mesh, core, x, r = _setup()
    # a hole in the mesh where the overlap should be
    holed, _ = fem.remove_elements(mesh, fem.in_box([4e-3] * 3, [8e-3] * 3))
    with pytest.raises(InputError, match="outside every FE element"):
        bridging_domain(core, holed, x, r, 1)


def test_bad_layer_count():
    mesh, core, x, r = _setup()
    with pytest.raises(InputError, match="coupling.layers"):
        bridging_domain(core, mesh, x, r, -1)


def test_zero_layers_ties_the_spheres_touching_the_interface():
    mesh, core, x, r = _setup()
    inner = x[core.signed_distance(x) < 0]
    br = bridging_domain(core, mesh, inner, np.full(len(inner), 1e-3), 0)
    d = core.signed_distance(br.particle_x[br.coupled])
    assert len(br.coupled) > 0 and (d > -1e-3).all()
    np.testing.assert_allclose(core.signed_distance(br.coupled_points), 0.0, atol=1e-12)
    assert (br.node_alpha == 1.0).all() and (br.particle_weight == 1.0).all()


@pytest.mark.parametrize("shape", ["cylinder", "distorted box"])
def test_a_core_whose_boundary_cuts_elements(shape):
    """A core that does not follow element faces (a cylinder in a box mesh; a box core in a distorted mesh):
    the removed elements (centroid inside) reach outside the core; the spheres there are DE-only (alpha 0, not
    tied), every other sphere outside the core is tied, alpha is the floor on the hole's boundary and alpha(x)
    is continuous across it."""
    from femdem.dem.regions import Cylinder

    mesh = fem.box_mesh([0, 0, 0], [24e-3] * 3, counts=(6, 6, 6))
    if shape == "cylinder":
        core = Cylinder(centre=(12e-3, 12e-3, 12e-3), axis="z", radius=5e-3, length=24e-3)
    else:
        x = mesh.node_x.copy()
        interior = ((x > 1e-9) & (x < 24e-3 - 1e-9)).all(axis=1)
        x[interior] += np.random.default_rng(3).uniform(-0.6e-3, 0.6e-3, (int(interior.sum()), 3))
        mesh = fem.Mesh(x, mesh.elem_nodes, mesh.elem_type, "distorted")
        core = Box((8e-3,) * 3, (16e-3,) * 3)
    x = np.random.default_rng(0).uniform(1e-3, 23e-3, (3000, 3))
    br = bridging_domain(core, mesh, x, np.full(len(x), 0.5e-3), 1)
    d = core.signed_distance(br.particle_x)
    hole_elem, _ = fem.locate_points(br.hole, br.particle_x, tol=1e-6)
    kept_elem, _ = fem.locate_points(br.fe_mesh, br.particle_x, tol=1e-6)
    in_hole_only = (hole_elem >= 0) & (kept_elem < 0)
    outside_core_in_hole = (d > 1e-12) & in_hole_only
    assert outside_core_in_hole.any()                    # the case this test is about
    coupled = np.zeros(len(d), bool)
    coupled[br.coupled] = True
    assert np.all(coupled[(d > 1e-12) & ~in_hole_only]) and not coupled[in_hole_only].any()
    assert np.all(br.particle_alpha[in_hole_only] == 0.0) and np.all(br.particle_weight[in_hole_only] == 1.0)
    assert br.fe_mesh.n_elems + br.hole.n_elems == mesh.n_elems
    border = np.isin(br.fe_mesh.node_x.view([("", float)] * 3), br.hole.node_x.view([("", float)] * 3)).ravel()
    assert border.any() and np.all(br.node_alpha[border] == br.floor)
    # alpha(x) across the hole's boundary: from the kept side it tends to the floor, inside the hole it is 0
    pts = br.fe_mesh.node_x[border] + 1e-9
    assert np.all(br.alpha_at(pts) <= br.floor + 1e-5)
    assert np.all(br.alpha_at(br.particle_x[outside_core_in_hole]) == 0.0)


def test_a_mesh_in_millimetres_is_named():
    """A mesh 1000 x too large beside a core in metres: the region holds no element, and the message asks."""
    mesh, core, x, r = _setup()
    mm = fem.Mesh(mesh.node_x * 1000.0, mesh.elem_nodes, mesh.elem_type, "mm")
    with pytest.raises(InputError, match="holds no FE element centroid.*millimetres"):
        bridging_domain(core, mm, x, r, 1)
