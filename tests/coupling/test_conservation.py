"""Momentum (every variant) and energy (exact) of the free coupled block."""

import numpy as np
import pytest

from femdem.coupling import MULTIPLIERS, CoupledSolver, couple


@pytest.mark.parametrize("name, profile", [(m, "uniform") for m in MULTIPLIERS]
                         + [("relaxed_diagonal", "linear"), ("penalty", "linear")])
def test_momentum_is_conserved(compatible, block, name, profile):
    br, fe, dem, mat = block
    model = couple(fe, dem, br, multiplier=name, relaxation_profile=profile)
    sol = CoupledSolver(model)
    compatible(sol, model, seed=7)
    sol.dem.state.particle_v[model.coupled] += 0.3      # an incompatible kick: the multipliers must act
    p0 = sol.momentum()
    scale = np.sum(fe.node_mass) + np.sum(dem.particle_mass)    # momentum of the block at 1 m/s
    for _ in range(150):
        sol.step()
    np.testing.assert_allclose(sol.momentum(), p0, rtol=0, atol=1e-12 * scale)
    assert np.abs(sol.lam).max() > 0


def test_exact_conserves_energy(compatible, block):
    br, fe, dem, mat = block
    model = couple(fe, dem, br, multiplier="exact")
    sol = CoupledSolver(model)
    compatible(sol, model, seed=2)
    energies = []
    for k in range(600):
        sol.step(record=k % 20 == 0)
        if k % 20 == 0:
            energies.append(sol.energy())
    e = np.array([x["total"] for x in energies])
    assert np.abs(e - e[0]).max() < 1e-5 * e[0]
    # exact multipliers do no work (the constraint holds at every step)
    assert abs(energies[-1]["multiplier_work"]) < 1e-8 * e[0]
    # both regions hold energy and exchange it
    assert min(energies[-1][k] for k in ("fe_kinetic", "fe_elastic", "de_kinetic", "de_elastic")) > 0


@pytest.mark.parametrize("profile", ["uniform", "linear"])
def test_relaxed_multipliers_dissipate_and_the_books_balance(compatible, block, profile):
    br, fe, dem, mat = block
    model = couple(fe, dem, br, multiplier="relaxed_diagonal", relaxation_profile=profile)
    sol = CoupledSolver(model)
    compatible(sol, model, seed=2)
    sol.step(record=True)
    e0 = sol.energy()
    for k in range(400):
        sol.step(record=True)
    e1 = sol.energy()
    lost = e0["total"] - e1["total"]
    assert lost > 0.01 * e0["total"]
    # the work of the multipliers accounts for the loss to within 2 %
    assert abs((e1["multiplier_work"] - e0["multiplier_work"]) + lost) < 0.02 * lost


def test_a_core_that_cuts_elements_conserves_momentum_and_energy(compatible):
    """A cylindrical core in a box mesh (its boundary cuts elements: DE-only spheres in the removed elements'
    part outside it, alpha = floor on the hole's boundary): exact multipliers keep momentum and energy."""
    from femdem import fem
    from femdem.coupling import bridging_domain, build_parts
    from femdem.dem.packing import pack_region
    from femdem.dem.regions import Box, Cylinder
    from femdem.studies.patch import elastic_params

    h = 4e-3
    mesh = fem.box_mesh([0, 0, 0], [6 * h] * 3, counts=(6, 6, 6))
    core = Cylinder(centre=(3 * h, 3 * h, 3 * h), axis="z", radius=1.1 * h, length=2 * h)
    pk = pack_region(Box((h,) * 3, (5 * h,) * 3), 1e-3, 0.3, seed=1)
    br = bridging_domain(core, mesh, pk.particle_x, pk.particle_radius, 1)
    d = core.signed_distance(br.particle_x)
    coupled = np.zeros(len(d), bool)
    coupled[br.coupled] = True
    assert ((d > 0) & ~coupled).any()                   # DE-only spheres outside the core, in the hole
    fe, dem = build_parts(br, fem.LinearElastic(34e9, 0.2, 2400.0), elastic_params(), density=2400.0 / 0.6)
    model = couple(fe, dem, br, multiplier="exact")
    sol = CoupledSolver(model)
    compatible(sol, model, seed=4)
    p0 = sol.momentum()
    energies = []
    for k in range(600):
        sol.step(record=k % 20 == 0)
        if k % 20 == 0:
            energies.append(sol.energy()["total"])
    scale = np.sum(fe.node_mass) + np.sum(dem.particle_mass)
    np.testing.assert_allclose(sol.momentum(), p0, rtol=0, atol=1e-12 * scale)
    e = np.array(energies)
    assert np.abs(e - e[0]).max() < 1e-4 * e[0]
