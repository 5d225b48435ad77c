"""Linear elastic explicit finite elements (hex8, tet4) for the far field of the coupled model.

Public API (what the coupling and the case builder call)::

    mesh  = box_mesh(lower, upper, elem_size)            # or read_mesh("part.msh")
    mesh, node_map = remove_elements(mesh, in_box(...))  # the DE-only core
    model = build_model(mesh, LinearElastic(E, nu, rho), node_alpha=alpha, fixed=[Fixed(nodes, (1,))], ...)
    state = FEState.zeros(model); work = FEWork.for_model(model)
    dt    = stable_time_step(model)                      # safety * critical_time_step(model)
    step(model, state, dt, work)                         # or, split for the coupling:
    F = total_force(model, state, work)                  #   f_ext - f_int(u)   (fe_internal_force inside)
    trial_displacement(model, state, F, dt, u_trial)     #   u(t+dt) without multipliers
    ... correct u_trial ...; enforce_bcs(model, state.time, dt, state.node_u, u_trial)
    commit(state, u_trial, dt)
    elem, xi = locate_points(model, points); N, dNdx = shape_at(model, elem, xi)
"""

from femdem.fem.bc import (Fixed, NodalForce, PrescribedVelocity, Pressure, constant, half_sine,
                           smooth_step)
from femdem.fem.elements import ElementType
from femdem.fem.explicit import (FEWork, commit, critical_time_step, elem_stress_voigt, enforce_bcs,
                                 fe_external_force, fe_internal_force, kinetic_energy, stable_time_step, start,
                                 step, strain_energy, total_force, trial_displacement)
from femdem.fem.locate import locate_points, shape_at
from femdem.fem.material import VOIGT, LinearElastic
from femdem.fem.mesh import (Mesh, boundary_faces, box_mesh, face_set, in_ball, in_box, node_set, on_plane,
                             remove_elements)
from femdem.fem.meshio_io import read_mesh, write_mesh
from femdem.fem.model import Damping, FEModel, FEState, ForceKernel, build_model, stiffness_matrix

__all__ = [
    "Damping", "ElementType", "FEModel", "FEState", "FEWork", "Fixed", "ForceKernel", "LinearElastic", "Mesh",
    "NodalForce", "PrescribedVelocity", "Pressure", "VOIGT", "boundary_faces", "box_mesh", "build_model",
    "commit", "constant", "critical_time_step", "elem_stress_voigt", "enforce_bcs", "face_set",
    "fe_external_force", "fe_internal_force", "half_sine", "in_ball", "in_box", "kinetic_energy",
    "locate_points", "node_set", "on_plane", "read_mesh", "remove_elements", "shape_at", "smooth_step",
    "stable_time_step", "start", "step", "stiffness_matrix", "strain_energy", "total_force",
    "trial_displacement", "write_mesh",
]
