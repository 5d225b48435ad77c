"""Prototype, not part of femdem: mass-preserving tuned absorbers on the overlap spheres of the reflection bar.

Each coupled sphere j gets an absorber of mass m_a = mu_j m_j, tied to it along the bar axis by a spring
k = m_a w_a^2 and a dashpot c = 2 zeta m_a w_a (w_a = f w_c, w_c = 2 c / h the FE cut-off). The absorber mass is
taken from the FE nodes through the shape functions (N^T m_a), so at long wavelengths, where an absorber moves with
its sphere, the mass of the overlap is what it was; near and above w_a the absorbers lag and dissipate.
mu_j = mu0 alpha_j^p (3 / n)^q. The absorbers' kinetic and spring energy is added to the solver's total, so the
long-pulse loss counts only what they dissipate. It patches `femdem.studies.reflection` (Bar.coupled,
run_coupled) in this process only.

    python benchmarks/prototypes/reflection_absorbers.py CONFIGS [BASE] [LAYERS]

CONFIGS: JSON {"tag": [mu0, f, zeta, p(, q)]}; BASE: the variant they are added to (default
relaxed_diagonal_linear); LAYERS: default 3,6,9. Environment: RF = relaxation_factor (default 1), OPTS = JSON
overrides of the study's options (e.g. {"pulse": 1.0}). Prints attenuation vs exact and long-pulse loss per n, for
BASE and BASE+tag. Example (docs/coupling.md §9):

    RF=0.35 python benchmarks/prototypes/reflection_absorbers.py '{"a": [0.9, 1.25, 0.15, 1]}'
"""

import json
import os
import sys

import numpy as np

import femdem.coupling as coupling
import femdem.studies.reflection as R
from femdem import fem
from femdem.coupling import bridging_domain, build_parts, couple
from femdem.coupling.operators import coupling_operators
from femdem.coupling.solver import variant_options

CFG, ABSORBERS, STATE = {}, {}, {}


def coupled(self, n, method, dt=None):
    """Bar.coupled, with absorbers when `method` is BASE+tag."""
    base, _, tag = method.partition("+")
    br = bridging_domain(self.region, self.mesh, self.x, self.r, n)
    lateral = fem.Fixed(np.arange(br.fe_mesh.n_nodes), (1, 2))
    fe, dem = build_parts(br, self.material, self.params, density=self.density, fixed=[lateral])
    r = max(1.0, br.de_layers * self.opts["relaxation_factor"])
    absorbers = None
    if tag:
        mu0, f, zeta, p, *rest = CFG[tag]
        mu0 *= (3.0 / max(n, 1)) ** (rest[0] if rest else 0.0)
        c = br.coupled
        ma = mu0 * np.clip(br.particle_alpha[c], 0.0, 1.0) ** p * dem.particle_mass[c]
        K, _ = coupling_operators(fe, br.coupled_elem, br.coupled_xi)
        dm = K.tocsr()[0::3, 0::3].T @ ma
        if not (fe.node_mass - dm > 0).all():
            raise SystemExit(f"{tag}: the absorbers' mass exceeds the FE nodes' mass")
        fe.node_mass[:] = fe.node_mass - dm
        wa = f * 2.0 * self.c / self.h
        absorbers = (c, ma, ma * wa**2, 2.0 * zeta * ma * wa)
    model = couple(fe, dem, br, dt=dt, relaxation=r, **variant_options(base))
    ABSORBERS[id(model)] = absorbers
    return model


def absorber_hook(model):
    """extra_forces hook: the absorbers' forces on their spheres at t, and their leapfrog step."""
    if ABSORBERS.get(id(model)) is None:
        return None
    idx, ma, k, cd = ABSORBERS[id(model)]
    y, vy = None, None

    def hook(sol, f_u):
        nonlocal y, vy
        x, v = sol.dem.state.particle_x[idx, 0], sol.dem.state.particle_v[idx, 0]
        if y is None:
            y, vy = x.copy(), v.copy()
        force = -k * (x - y) - cd * (v - vy)
        sol.dem.force[idx, 0] += force
        v_old = vy.copy()
        vy += sol.dt * (-force) / ma
        STATE["energy"] = 0.5 * float(ma @ (v_old * vy)) + 0.5 * float(k @ ((x - y) ** 2))   # at t
        y += sol.dt * vy
    return hook


def run_coupled(bar, model, T, n_steps, record, _run=R.run_coupled):
    solver_class = coupling.CoupledSolver

    class WithAbsorbers(solver_class):
        def __init__(self, m, *a, **kw):
            super().__init__(m, *a, **kw)
            self.extra_forces = absorber_hook(m)

    coupling.CoupledSolver = WithAbsorbers
    STATE.clear()
    try:
        snaps, energy = _run(bar, model, T, n_steps, record)
    finally:
        coupling.CoupledSolver = solver_class
    if "energy" in STATE:
        energy = dict(energy, total=energy["total"] + STATE["energy"])
    return snaps, energy


def main():
    CFG.update(json.loads(sys.argv[1]))
    base = sys.argv[2] if len(sys.argv) > 2 else "relaxed_diagonal_linear"
    layers = [int(v) for v in (sys.argv[3] if len(sys.argv) > 3 else "3,6,9").split(",")]
    R.Bar.coupled, R.run_coupled = coupled, run_coupled
    opts = dict(R.parse_options({}, False), layer_list=[0] + layers,
                relaxation_factor=float(os.environ.get("RF", "1")), **json.loads(os.environ.get("OPTS", "{}")))
    bar = R.Bar(opts)
    methods = ["exact", base] + [f"{base}+{t}" for t in CFG]
    refl, _, _ = R.reflection_runs(bar, layers, methods, opts["pulse"], "high", [])
    _, loss, _ = R.reflection_runs(bar, layers, methods[1:], opts["low_pulse"], "low", [])
    for m in methods[1:]:
        att = " / ".join(f"{100 * (1 - refl[m][n] / refl['exact'][n]):5.1f}" for n in layers)
        print(f"{m:44s} attenuation {att}   long-pulse loss " + " / ".join(f"{loss[m][n]:.3f}" for n in layers))


if __name__ == "__main__":
    main()
