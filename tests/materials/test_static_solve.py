"""The static solve behind calibration: algebraic multigrid (pyamg, rigid motions as near-null space) gives the
direct factorisation's E and nu to 1e-6 on a specimen of ~1 000 spheres."""

import numpy as np
import pytest

import femdem.materials.virtual_tests as vt
from femdem.dem.model import build_model
from femdem.dem.packing import pack_region
from femdem.dem.regions import Box
from femdem.errors import InputError
from femdem.materials.builtin import DEFAULT_PARAMS


@pytest.fixture(scope="module")
def specimen():
    L = 0.016
    pk = pack_region(Box((0, 0, 0), (L, L, 2 * L)), 1e-3, 0.3, seed=4)
    model = build_model(pk.particle_x, pk.particle_radius, DEFAULT_PARAMS, density=2400.0)
    spec = vt.make_specimen(pk.particle_x, pk.particle_radius, np.zeros(3), np.array([L, L, 2 * L]))
    return model, spec


def test_amg_gives_the_direct_solve(specimen, monkeypatch):
    model, spec = specimen
    assert len(model.particle_radius) > 800
    monkeypatch.setattr(vt, "AMG_FROM_DOFS", 10**9)
    E_d, nu_d, u_d = vt.elastic_mode(model, spec)
    monkeypatch.setattr(vt, "AMG_FROM_DOFS", 0)
    E_a, nu_a, u_a = vt.elastic_mode(model, spec)
    assert abs(E_a - E_d) <= 1e-6 * E_d and abs(nu_a - nu_d) <= 1e-6 * nu_d
    np.testing.assert_allclose(u_a, u_d, rtol=0, atol=1e-6 * np.abs(u_d).max())
    assert 2.0e10 < E_d < 5.0e10 and 0.1 < nu_d < 0.3        # the built-in concrete, as calibrated


def test_amg_is_bitwise_reproducible(specimen, monkeypatch):
    """pyamg's setup draws random vectors: the same system solved twice gives the same bits, and numpy's global
    generator is left as it was."""
    model, spec = specimen
    monkeypatch.setattr(vt, "AMG_FROM_DOFS", 0)
    np.random.seed(7)
    before = np.random.get_state()[1].copy()
    u1 = vt.elastic_mode(model, spec)[2]
    u2 = vt.elastic_mode(model, spec)[2]
    np.testing.assert_array_equal(u1, u2)
    np.testing.assert_array_equal(np.random.get_state()[1], before)


def test_unknown_method():
    with pytest.raises(InputError, match="method"):
        vt.solve_network(None, np.arange(1), np.zeros(1), np.zeros((1, 3)), method="qr")
