"""Rigid impactor against discrete elements: closed-form head-on impacts, friction cap, bad starts."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from femdem.contact.rigid_sphere import RigidSphereImpactor
from femdem.contact.sphere_law import ImpactorContact, hertz_duration, linear_stiffness
from femdem.dem.laws.hentz import HentzParams
from femdem.dem.model import build_model
from femdem.dem.simulation import DEMSolver
from femdem.errors import InputError

R_DE = 0.01


def target(x=((0.0, 0.0, 0.0),)):
    p = HentzParams(young_de=3e10, stiffness_ratio=0.2, tensile_strength=1e6, cohesion=1e6, gamma=1.0)
    return build_model(np.array(x, dtype=float), np.full(len(x), R_DE), p, density=2500.0)


def collide(impactor, model, dt, n_max=400_000):
    """Drive spheres + impactor; return (contact start, contact end) times."""
    solver = DEMSolver(model, dt=dt, contacts=False)
    s = solver.state
    t_on = t_off = None
    for k in range(n_max):
        solver.force[:] = 0.0
        solver.torque[:] = 0.0
        impactor.add_forces(s.particle_x, s.particle_v, s.particle_omega, model.particle_radius, dt,
                            solver.force, solver.torque)
        if impactor.contacts and t_on is None:
            t_on = s.time
        if t_on is not None and not impactor.contacts and t_off is None:
            t_off = s.time
            break
        solver.advance()
        impactor.advance(dt)
    return solver, t_on, t_off


def test_linear_head_on_impact_matches_closed_form():
    """Duration pi sqrt(m*/k); after impact the 1-D elastic collision velocities; momentum kept."""
    model = target()
    m = model.particle_mass[0]
    M, v0 = 4.0 * m, 2.0
    imp = RigidSphereImpactor(mass=M, radius=0.02, position=[-0.0301, 0, 0], velocity=[v0, 0, 0],
                              contact=ImpactorContact(young_de=3e10))
    k = linear_stiffness(3e10, R_DE)
    m_eff = m * M / (m + M)
    dt = 2e-3 * math.pi * math.sqrt(m_eff / k)
    solver, t_on, t_off = collide(imp, model, dt)
    assert_allclose(t_off - t_on, math.pi * math.sqrt(m_eff / k), rtol=5e-3)
    assert_allclose(imp.velocity[0], (M - m) / (M + m) * v0, rtol=2e-3)
    assert_allclose(solver.state.particle_v[0, 0], 2 * M / (M + m) * v0, rtol=2e-3)
    p = M * imp.velocity + m * solver.state.particle_v[0]
    assert_allclose(p, [M * v0, 0, 0], rtol=1e-12, atol=1e-12)


def test_hertz_head_on_impact_duration():
    model = target()
    m = model.particle_mass[0]
    M, v0 = 10.0 * m, 1.0
    c = ImpactorContact(law="hertz", impactor_young=2.1e11, impactor_poisson=0.3, concrete_young=3.4e10,
                        concrete_poisson=0.2)
    imp = RigidSphereImpactor(mass=M, radius=0.05, position=[-0.0601, 0, 0], velocity=[v0, 0, 0], contact=c)
    m_eff = m * M / (m + M)
    r_eff = 0.05 * R_DE / (0.05 + R_DE)
    t_c = hertz_duration(m_eff, r_eff, c.effective_modulus, v0)
    solver, t_on, t_off = collide(imp, model, t_c / 2000)
    assert_allclose(t_off - t_on, t_c, rtol=1e-2)
    e0 = 0.5 * M * v0**2
    e1 = imp.kinetic_energy() + solver.kinetic_energy()
    assert_allclose(e1, e0, rtol=1e-3)


def test_friction_is_capped_by_coulomb():
    """A sphere pressed and dragged: the tangential force never exceeds mu F_n."""
    model = target()
    c = ImpactorContact(friction=0.3)
    imp = RigidSphereImpactor(mass=1.0, radius=0.02, position=[0.0, 0.0, 0.0299], velocity=[0.5, 0, -0.01],
                              contact=c)
    solver = DEMSolver(model, dt=1e-7, contacts=False)
    s = solver.state
    ratios = []
    for _ in range(2000):
        solver.force[:] = 0.0
        solver.torque[:] = 0.0
        imp.add_forces(s.particle_x, s.particle_v, s.particle_omega, model.particle_radius, 1e-7,
                       solver.force, solver.torque)
        f = solver.force[0]
        n = s.particle_x[0] - imp.position
        n /= np.linalg.norm(n)
        fn = f @ n
        if fn > 0:
            ratios.append(np.linalg.norm(f - fn * n) / fn)
        s.particle_v[:] = 0.0                       # hold the sphere
        imp.advance(1e-7)
    assert max(ratios) == pytest.approx(0.3, rel=1e-9)   # it slides: the cap is reached, never passed


def test_bad_starts():
    model = target()
    with pytest.raises(InputError, match="starts inside the target"):
        RigidSphereImpactor(mass=1, radius=0.02, position=[0.025, 0, 0], velocity=[-1, 0, 0]).check_start(
            model.particle_x0, model.particle_radius)
    with pytest.raises(InputError, match="moves away from the target"):
        RigidSphereImpactor(mass=1, radius=0.02, position=[0.05, 0, 0], velocity=[1, 0, 0]).check_start(
            model.particle_x0, model.particle_radius)
    with pytest.raises(InputError, match="impactor.mass = -1: must be > 0"):
        RigidSphereImpactor(mass=-1, radius=0.02, position=[0.05, 0, 0], velocity=[1, 0, 0])
    with pytest.raises(InputError, match="impactor.law = 'soft'"):
        ImpactorContact(law="soft")
