"""Verification figures of the FE region, shared by the tests and by ``python -m femdem.fem.verification``
(which prints them as one JSON line): the cantilever's first bending frequency against Euler-Bernoulli and the
energy drift of an undamped run.
"""

from __future__ import annotations

import json

import numpy as np

from femdem.fem.bc import Fixed
from femdem.fem.elements import ElementType
from femdem.fem.explicit import (FEWork, fe_internal_force, kinetic_energy, stable_time_step, start, step,
                                 strain_energy)
from femdem.fem.material import LinearElastic
from femdem.fem.mesh import Mesh, box_mesh, node_set, on_plane
from femdem.fem.model import FEState, build_model, stiffness_matrix

CONCRETE = LinearElastic(young=30e9, poisson=0.2, density=2400.0)

#: beta_1 L of the first clamped-free bending mode (cos bL cosh bL = -1)
BETA1_L = 1.8751040687119611


def cantilever_frequency(length: float = 1.0, depth: float = 0.05, counts=(80, 4, 4)) -> dict:
    """First bending frequency of a clamped square beam of hex8.

    The explicit run starts at rest in the first mode shape (from a sparse eigen-solve of K, M); the tip
    displacement first crosses zero at T/4, so omega_run = (pi / 2) / t_cross. Euler-Bernoulli:
    omega_1 = (beta_1 L)^2 sqrt(E I / (rho A L^4)), I = depth^4 / 12, A = depth^2.
    """
    import scipy.sparse as sp
    import scipy.sparse.linalg as sla

    mesh = box_mesh([0, 0, 0], [length, depth, depth], counts=counts)
    model = build_model(mesh, CONCRETE, fixed=[Fixed(node_set(mesh, on_plane(0, 0.0)))])
    K = stiffness_matrix(model).tocsr()
    free = np.setdiff1d(np.arange(3 * model.n_nodes), model.bc_fixed_dofs)
    M = sp.diags(np.repeat(model.node_mass, 3)[free])
    w2, vec = sla.eigsh(K[free][:, free], k=1, M=M, sigma=0, which="LM")
    omega_eigen = float(np.sqrt(w2[0]))
    E, rho = CONCRETE.young, CONCRETE.density
    omega_eb = BETA1_L ** 2 * np.sqrt(E * depth ** 4 / 12 / (rho * depth ** 2 * length ** 4))
    state, work = FEState.zeros(model), FEWork.for_model(model)
    u = np.zeros(3 * model.n_nodes)
    u[free] = vec[:, 0] * 1e-4 * length / np.abs(vec[:, 0]).max()
    state.node_u[:] = u.reshape(-1, 3)
    dt = stable_time_step(model)
    start(model, state, dt, work)
    tip = node_set(mesh, on_plane(0, length))
    comp = int(np.argmax(np.abs(state.node_u[tip]).sum(axis=0)))
    crossing, prev, steps = None, state.node_u[tip, comp].mean(), 0
    while crossing is None and state.time < 2 * np.pi / omega_eigen:
        step(model, state, dt, work)
        steps += 1
        cur = state.node_u[tip, comp].mean()
        if np.sign(cur) != np.sign(prev):
            crossing = state.time - dt * cur / (cur - prev)
        prev = cur
    omega_run = 0.5 * np.pi / crossing
    return {"omega_run": omega_run, "omega_eigen": omega_eigen, "omega_euler_bernoulli": float(omega_eb),
            "relative_error": float(omega_run / omega_eb - 1.0), "elements": model.n_elems, "steps": steps}


def distorted_box(elem_type=ElementType.HEX8, counts=(3, 3, 3), size=(1.0, 0.8, 0.6), amount=0.2,
                  seed=0) -> Mesh:
    """A box mesh whose interior nodes are moved randomly by up to `amount` element sizes."""
    mesh = box_mesh([0, 0, 0], size, counts=counts, elem_type=elem_type)
    x = mesh.node_x.copy()
    h = np.asarray(size) / np.asarray(counts)
    inner = np.all((x > 1e-9) & (x < np.asarray(size) - 1e-9), axis=1)
    x[inner] += np.random.default_rng(seed).uniform(-amount, amount, (int(inner.sum()), 3)) * h
    return Mesh(x, mesh.elem_nodes, elem_type, "distorted")


def energy_history(model, state, dt: float, n_steps: int) -> np.ndarray:
    """Time-centred total energy E_n = 1/2 M v(t-dt/2).v(t+dt/2) + 1/2 u.f_int(u) at each of `n_steps`."""
    work = FEWork.for_model(model)
    energy = np.empty(n_steps)
    f_int = np.empty_like(state.node_u)
    for k in range(n_steps):
        v_before = state.node_v.copy()
        e_strain = strain_energy(state.node_u, fe_internal_force(model, state.node_u, f_int, work))
        step(model, state, dt, work)
        energy[k] = kinetic_energy(model, v_before, state.node_v) + e_strain
    return energy


def energy_drift(elem_type=ElementType.HEX8, alpha: bool = False, n_steps: int = 10_000) -> float:
    """max_n |E_n - E_0| / E_0 of an undamped run at 0.9 dt_crit: a distorted 4 x 2 x 2 box clamped at
    x = 0, released at rest from a smooth displacement field (alpha: weights 0.2 .. 1 along x)."""
    mesh = distorted_box(elem_type, counts=(4, 2, 2), amount=0.2, seed=1)
    node_alpha = 0.2 + 0.8 * mesh.node_x[:, 0] if alpha else None
    model = build_model(mesh, CONCRETE, node_alpha=node_alpha, fixed=[Fixed(node_set(mesh, on_plane(0, 0.0)))])
    state = FEState.zeros(model)
    x = mesh.node_x
    state.node_u[:] = 1e-5 * np.stack([np.sin(np.pi * x[:, 0]), x[:, 0] ** 2 * x[:, 1], np.cos(x[:, 2] + x[:, 0])], 1)
    state.node_u.reshape(-1)[model.bc_fixed_dofs] = 0.0
    energy = energy_history(model, state, stable_time_step(model, 0.9), n_steps)
    return float(np.abs(energy - energy[0]).max() / energy[0])


def main() -> None:
    cant = cantilever_frequency()
    out = {"cantilever_relative_error": cant["relative_error"], "cantilever_omega_run": cant["omega_run"],
           "cantilever_omega_euler_bernoulli": cant["omega_euler_bernoulli"],
           "cantilever_omega_eigen": cant["omega_eigen"]}
    for et in ElementType:
        for alpha in (False, True):
            out[f"energy_drift_{et.name.lower()}{'_alpha' if alpha else ''}"] = energy_drift(et, alpha)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
