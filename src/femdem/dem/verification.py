"""DEM verification figures against closed forms, shared by the tests and printable:

    python -m femdem.dem.verification

- `energy_drift`: an undamped elastic block (jittered cubic lattice, 125 spheres, gamma = 1.6, every link
  intact) over 10^4 steps; the energy is the invariant of central differences, elastic energy at x(t) plus
  ½ m v(t-dt/2)·v(t+dt/2) (exact for a linear system); returns max |E - E0| / E0.
- `two_sphere_period`: two equal spheres on one link oscillate with the reduced mass m/2, T = 2 pi sqrt(m / 2 K_n);
  returns (measured, closed form).
"""

from __future__ import annotations

import json
import math

import numpy as np

from femdem.dem.laws.hentz import HentzParams
from femdem.dem.model import build_model
from femdem.dem.simulation import DEMSolver


def elastic_block(n_side=5, jitter=1e-3, gamma=1.6, seed=0, **kw):
    """A jittered cubic block of spheres (R = 10 mm ± 10 %) with links strong enough to stay elastic."""
    rng = np.random.default_rng(seed)
    g = np.arange(n_side) * 0.02
    x = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T + rng.uniform(-jitter, jitter, (n_side**3, 3))
    r = 0.01 * (1 + 0.1 * rng.uniform(-1, 1, n_side**3))
    p = HentzParams(young_de=3e10, stiffness_ratio=kw.pop("stiffness_ratio", 0.25),
                    tensile_strength=kw.pop("tensile_strength", 1e10), cohesion=kw.pop("cohesion", 1e11),
                    gamma=gamma, **kw)
    return build_model(np.ascontiguousarray(x), r, p, density=2500.0)


def leapfrog_kinetic_energy(solver: DEMSolver, v_before: np.ndarray, w_before: np.ndarray) -> float:
    """½ m v(t-dt/2)·v(t+dt/2) + ½ I w(t-dt/2)·w(t+dt/2), the kinetic energy central differences conserve."""
    s, m = solver.state, solver.model
    return float(0.5 * np.sum(m.particle_mass * np.sum(v_before * s.particle_v, axis=1))
                 + 0.5 * np.sum(m.particle_inertia * np.sum(w_before * s.particle_omega, axis=1)))


def energy_drift(rolling_stiffness: float = 0.0, steps: int = 10_000) -> tuple[float, bool]:
    """(max relative energy change, all links intact) of the undamped elastic block."""
    model = elastic_block(rolling_stiffness=rolling_stiffness)
    solver = DEMSolver(model, contacts=False, dt_safety=0.3)
    rng = np.random.default_rng(1)
    solver.state.particle_v[:] = rng.normal(0, 1e-3, solver.state.particle_v.shape)
    solver.state.particle_omega[:] = rng.normal(0, 0.1, solver.state.particle_v.shape)
    energies = np.empty(steps)
    for k in range(steps):
        solver.compute_forces()
        e_el = solver.elastic_energy()          # at x(t), with the shear forces of x(t)
        v0, w0 = solver.state.particle_v.copy(), solver.state.particle_omega.copy()
        solver.advance()
        energies[k] = e_el + leapfrog_kinetic_energy(solver, v0, w0)
    return float(np.abs(energies - energies[0]).max() / energies[0]), bool(np.all(solver.state.link_state == 0))


def two_sphere_period() -> tuple[float, float]:
    """(measured, closed-form) period of two equal linked spheres, 2 pi sqrt(m / (2 K_n)) [s]."""
    x = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0]])
    p = HentzParams(young_de=3e10, stiffness_ratio=0.3, tensile_strength=1e9, cohesion=1e10, gamma=1.2)
    model = build_model(x, np.full(2, 0.01), p, density=2500.0)
    solver = DEMSolver(model, contacts=False, dt_safety=0.05)
    m, kn = model.particle_mass[0], model.link_kn[0]
    period = 2 * math.pi * math.sqrt(m / (2 * kn))
    solver.state.particle_v[0, 0], solver.state.particle_v[1, 0] = -1e-3, 1e-3
    n = int(3.2 * period / solver.dt)
    gap, times = np.empty(n), np.empty(n)
    for k in range(n):
        solver.step()
        gap[k] = solver.state.particle_x[1, 0] - solver.state.particle_x[0, 0] - 0.02
        times[k] = solver.state.time
    up = np.flatnonzero((gap[:-1] < 0) & (gap[1:] >= 0))
    t_cross = times[up] - gap[up] * (times[up + 1] - times[up]) / (gap[up + 1] - gap[up])
    return float(np.diff(t_cross).mean()), period


def main():
    drift0, _ = energy_drift(0.0)
    drift1, _ = energy_drift(0.3)
    measured, period = two_sphere_period()
    print(json.dumps({"energy_drift_free_rotations": drift0, "energy_drift_moment_transfer": drift1,
                      "two_sphere_period": measured, "two_sphere_period_theory": period,
                      "two_sphere_period_relative_error": measured / period - 1.0}))


if __name__ == "__main__":
    main()
