"""Multiplier variants: exact meets the constraints to round-off, Woodbury = direct factorisation,
relaxed_diagonal = per-dof penalty, diagonal lumping, unknown names."""

import warnings

import numpy as np
import pytest

from femdem.coupling import CoupledSolver, couple
from femdem.coupling.multipliers import ConstraintSystem
from femdem.coupling.multipliers.exact import Exact
from femdem.errors import InputError


@pytest.mark.parametrize("rotations", [True, False])
def test_exact_meets_the_constraints_every_step(compatible, block, rotations):
    br, fe, dem, mat = block
    model = couple(fe, dem, br, multiplier="exact", rotations=rotations)
    sol = CoupledSolver(model)
    compatible(sol, model, seed=3)
    scale = model.dt * 1.0                       # displacement per step at the velocity amplitude
    for _ in range(40):
        sol.step()
        gd, gw = sol.constraint_residual()
        assert gd < 1e-12 * scale * 1e3
        if rotations:
            assert gw < 1e-12 * scale / br.elem_size * 1e3
    # the constraints hold to round-off relative to the motion itself
    u = np.abs(sol.fe_state.node_u).max()
    assert sol.constraint_residual()[0] < 1e-10 * u


def test_woodbury_equals_the_direct_factorisation(compatible, block):
    br, fe, dem, mat = block
    model = couple(fe, dem, br, multiplier="exact")
    system = ConstraintSystem(model.G, model.fe_inv_mass, model.de_inv_mass, model.dt, 1.0,
                              n_translation=3 * model.n_coupled)
    g = np.random.default_rng(0).standard_normal(model.G.shape[0]) * 1e-9
    a = Exact(system).solve(g)
    b = Exact(system, direct=True).solve(g)
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12 * np.abs(b).max())
    # and it solves S lambda = g
    np.testing.assert_allclose(system.matrix() @ a, g, rtol=0, atol=1e-9 * np.abs(g).max())


def test_relaxed_diagonal_equals_per_dof_penalty(compatible, block):
    br, fe, dem, mat = block
    runs = []
    for name in ("relaxed_diagonal", "penalty"):
        model = couple(fe, dem, br, multiplier=name)
        sol = CoupledSolver(model)
        compatible(sol, model, seed=5)
        for _ in range(100):
            sol.step()
        runs.append((sol.fe_state.node_u.copy(), sol.dem.state.particle_x.copy(), sol.dem.state.particle_theta.copy()))
    for a, b in zip(*runs):
        # different floating-point paths (g / (r rowsum) vs kappa g), amplified over 100 steps
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * np.abs(b).max())


def test_penalty_coefficients(compatible, block):
    br, fe, dem, mat = block
    per = couple(fe, dem, br, multiplier="penalty").multiplier.kappa
    const = couple(fe, dem, br, multiplier="penalty_min").multiplier.kappa
    nt = 3 * br.n_coupled
    assert (per > 0).all()
    np.testing.assert_allclose(const[:nt], per[:nt].min(), rtol=0)
    np.testing.assert_allclose(const[nt:], per[nt:].min(), rtol=0)


def test_block_lumped_diagonals_are_positive_here(compatible, block):
    br, fe, dem, mat = block
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # no fallback warning on this case
        couple(fe, dem, br, multiplier="diagonal")


def test_relaxation_defaults_to_de_layers(compatible, block):
    br, fe, dem, mat = block
    model = couple(fe, dem, br, multiplier="relaxed")
    assert model.relaxation == pytest.approx(br.de_layers)
    lam_e = couple(fe, dem, br, multiplier="exact").multiplier
    g = np.ones(model.G.shape[0]) * 1e-9
    np.testing.assert_allclose(model.multiplier.solve(g), lam_e.solve(g) / br.de_layers, rtol=1e-12)


def test_unknown_multiplier(compatible, block):
    br, fe, dem, mat = block
    with pytest.raises(InputError, match="coupling.multiplier = 'lagrange'"):
        couple(fe, dem, br, multiplier="lagrange")
