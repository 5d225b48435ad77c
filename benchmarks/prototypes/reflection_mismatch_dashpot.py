"""Prototype, not part of femdem: a dashpot on the DE/FE velocity mismatch of the coupled spheres of the reflection
bar, F_j = -m_j eta_j (v_j - (K v_FE)_j) with its reaction K^T on the FE nodes (momentum kept), added to a relaxed
variant (default relaxed_diagonal_linear); eta_j = zeta (2 c / h) w_j, w_j = (1 - alpha_j)^p ("de"), alpha_j^p
("fe") or 1 ("all"). It patches `femdem.studies.reflection` in this process only (docs/coupling.md §9):

    NUMBA_NUM_THREADS=1 python benchmarks/prototypes/reflection_mismatch_dashpot.py \\
        '{"z0.1": [0.1, 1, "de"], "z0.3": [0.3, 1, "de"]}' [BASE]

CONFIGS: JSON {"tag": [zeta, p, side]}; environment RF = relaxation_factor (default 1).
"""
import json
import os
import sys

import numpy as np

import femdem.coupling as coupling
import femdem.studies.reflection as R

CFG = json.loads(sys.argv[1])
base = sys.argv[2] if len(sys.argv) > 2 else "relaxed_diagonal_linear"
CUR = {}
_coupled = R.Bar.coupled

def coupled(self, n, method, dt=None):
    model = _coupled(self, n, method.partition("+")[0], dt)
    tag = method.partition("+")[2]
    if tag:
        zeta, p, side = CFG[tag]
        a = np.clip(model.bridging.particle_alpha[model.coupled], 0, 1)
        w = (1 - a) ** p if side == "de" else a ** p if side == "fe" else np.ones_like(a)
        CUR[id(model)] = zeta * 2 * self.c / self.h * w
    return model

def run_coupled(bar, model, T, n_steps, record, _run=R.run_coupled):
    eta = CUR.get(id(model))
    cls = coupling.CoupledSolver
    class S(cls):
        def __init__(self, m, *a, **kw):
            super().__init__(m, *a, **kw)
            if eta is None:
                return
            c = m.coupled
            K = m.K.tocsr()
            KT = K.T.tocsr()
            mass = self.dem.model.particle_mass[c]
            def hook(sol, f_u):
                vd = sol.dem.state.particle_v[c]
                vf = (K @ sol.fe_state.node_v.reshape(-1)).reshape(-1, 3)
                f = -(mass * eta)[:, None] * (vd - vf)
                sol.dem.force[c] += f
                f_u += (KT @ (-f).reshape(-1)).reshape(-1, 3)
            self.extra_forces = hook
    coupling.CoupledSolver = S
    try:
        return _run(bar, model, T, n_steps, record)
    finally:
        coupling.CoupledSolver = cls

R.Bar.coupled, R.run_coupled = coupled, run_coupled
layers = [3, 6, 9]
opts = dict(R.parse_options({}, False), layer_list=[0] + layers, relaxation_factor=float(os.environ.get("RF", "1")))
bar = R.Bar(opts)
methods = ["exact", base] + [f"{base}+{t}" for t in CFG]
refl, _, _ = R.reflection_runs(bar, layers, methods, opts["pulse"], "high", [])
_, loss, _ = R.reflection_runs(bar, layers, methods[1:], opts["low_pulse"], "low", [])
for m in methods[1:]:
    att = " / ".join(f"{100 * (1 - refl[m][n] / refl['exact'][n]):5.1f}" for n in layers)
    print(f"{m:40s} attenuation {att}   loss " + " / ".join(f"{loss[m][n]:.3f}" for n in layers), flush=True)
