"""Bridging-domain coupling of the FE and DE regions (Xiao & Belytschko 2004; Frangin et al. 2006 §3).

Public API (docs/coupling.md)::

    br = bridging_domain(de_region, mesh, particle_x, particle_radius, n_layers)   # regions, alpha, weights
    fe, dem = build_parts(br, LinearElastic(...), HentzParams(...), density=rho_de, fixed=...)
    model = couple(fe, dem, br, multiplier="exact", rotations=True)               # k, h, multipliers, dt
    solver = CoupledSolver(model); solver.step(record=True); solver.energy()
"""

from femdem.coupling.bridging import Bridging, bridging_domain
from femdem.coupling.multipliers import NAMES as MULTIPLIERS
from femdem.coupling.operators import coupling_operators
from femdem.coupling.solver import CoupledModel, CoupledSolver, build_parts, couple

__all__ = ["Bridging", "CoupledModel", "CoupledSolver", "MULTIPLIERS", "bridging_domain", "build_parts",
           "couple", "coupling_operators"]
