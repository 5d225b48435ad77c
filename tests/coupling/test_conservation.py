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
