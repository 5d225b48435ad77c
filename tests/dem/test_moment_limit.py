"""The moment transfer's bound (`moment_limit`): |M| <= (R_min / 4) max(0, F_lim - F_n), the bending strength of the
bond's circular section with its normal force (`femdem.dem.forces.interaction_forces`).

Two linked spheres held in place, one turned at a constant rate: the moment grows as K_r theta (the elastic law)
until it reaches the bound computed here by hand from the section, then stays there; compressing the link raises
the bound by R_min / 4 times the compression; a link pulled onto its softening envelope carries none. Without the
option the moment keeps growing (the law before it)."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from femdem.dem.laws.hentz import HentzParams
from femdem.dem.model import build_model
from femdem.dem.simulation import DEMSolver
from femdem.errors import InputError
from femdem.materials.params_file import params_from_dict

R, D, T = 0.01, 0.02, 1.0e6            # radius, centre distance [m], local tensile strength [Pa]
F_MAX = T * math.pi * R**2             # the link's tensile limit t S_int [N]


def turned_pair(limit: bool, spin=(0.0, 0.0, 1.0), stretch: float = 0.0):
    """Two linked spheres, b moved by `stretch` along the link and turning at `spin` [rad/s]."""
    p = HentzParams(young_de=3e10, stiffness_ratio=0.3, tensile_strength=T, cohesion=1e10, gamma=1.2,
                    softening=4.0, rolling_stiffness=0.5, moment_limit=limit)
    model = build_model(np.array([[0.0, 0.0, 0.0], [D, 0.0, 0.0]]), np.full(2, R), p, density=2500.0)
    solver = DEMSolver(model)
    solver.state.particle_x[1, 0] += stretch
    solver.state.particle_omega[1] = spin
    return model, solver


def moment_after(solver, steps: int) -> float:
    for _ in range(steps):
        solver.compute_forces()          # each call adds K_r dt (omega_b - omega_a) to the stored moment
    return float(np.linalg.norm(solver.state.link_mr[0]))


@pytest.mark.parametrize("spin", [(0.0, 0.0, 1.0), (1.0, 0.0, 0.0)], ids=["bending", "twisting"])
def test_the_moment_stops_at_the_section_s_bending_strength(spin):
    model, solver = turned_pair(True, spin)
    kr, dt = float(model.link_kr[0]), solver.dt
    cap = 0.25 * R * F_MAX                                  # F_n = 0: the section's edge at t
    n_el = int(cap / (kr * dt)) // 2                        # half-way to the bound: still elastic
    assert_allclose(moment_after(solver, n_el), kr * dt * n_el, rtol=1e-9)
    assert_allclose(moment_after(solver, 4 * n_el), cap, rtol=1e-12)
    _, free = turned_pair(False, spin)
    assert_allclose(moment_after(free, 5 * n_el), kr * dt * 5 * n_el, rtol=1e-9)   # no bound without the option


def test_compression_raises_the_bound_and_the_softening_envelope_removes_it():
    model, solver = turned_pair(True, stretch=-1e-7)
    kn = float(model.link_kn[0])
    compression = kn * 1e-7
    cap = 0.25 * R * (F_MAX + compression)
    assert_allclose(moment_after(solver, 200_000), cap, rtol=1e-9)
    u_el = F_MAX / kn
    _, soft = turned_pair(True, stretch=2.0 * u_el)        # on the softening envelope: F_n = F_lim
    assert moment_after(soft, 1000) <= 1e-9 * 0.25 * R * F_MAX
    assert soft.state.link_state[0] == 0                   # still intact: the moment is gone before the link


def test_moment_limit_in_a_params_file():
    base = {"young_de": 3e10, "stiffness_ratio": 0.2, "tensile_strength": 2e6, "cohesion": 6e6}
    assert params_from_dict({**base, "moment_limit": True})[0].moment_limit
    assert not params_from_dict(base)[0].moment_limit
    with pytest.raises(InputError, match="moment_limit = 1: must be true or false"):
        params_from_dict({**base, "moment_limit": 1})
