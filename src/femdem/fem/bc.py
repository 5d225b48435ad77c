"""Boundary conditions and loads of the FE region, and time histories.

Specifications (what a user or case builder writes) are resolved by `femdem.fem.model.build_model` into flat
degree-of-freedom arrays, dof = 3 * node + component (component 0, 1, 2 = x, y, z):

* `Fixed(nodes, components)`: u = 0 on those components (all three: clamped; one: a roller, e.g.
  ``Fixed(nodes, (1,))`` lets the nodes slide in x and z but not in y).
* `PrescribedVelocity(nodes, component, history)`: v = history(t) [m/s] on one component.
* `NodalForce(nodes, force, history)`: f = force * history(t) [N] per node, force (3,) or (k, 3).
* `Pressure(faces, pressure, history)`: p = pressure * history(t) [Pa] on a face set (outward node order,
  from `femdem.fem.mesh.face_set`); positive pressure pushes into the body. Nodal forces are the consistent
  ones, ``f_a = -p int_face N_a n dA`` on the reference configuration (small strain).

A history is any callable ``t [s] -> float``; `constant`, `smooth_step` and `half_sine` are provided.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from femdem.errors import InputError, require

History = Callable[[float], float]


def constant(value: float = 1.0) -> History:
    """t -> value."""
    value = float(value)
    return lambda t: value


def smooth_step(amplitude: float, rise_time: float) -> History:
    """0 before t = 0, amplitude (1 - cos(pi t / rise_time)) / 2 while rising, amplitude after."""
    require(rise_time > 0, f"rise_time = {rise_time:g}: must be > 0")

    def h(t: float) -> float:
        if t <= 0.0:
            return 0.0
        if t >= rise_time:
            return float(amplitude)
        return float(amplitude) * 0.5 * (1.0 - math.cos(math.pi * t / rise_time))
    return h


def half_sine(amplitude: float, duration: float) -> History:
    """amplitude sin(pi t / duration) for 0 <= t <= duration, 0 otherwise."""
    require(duration > 0, f"duration = {duration:g}: must be > 0")
    return lambda t: float(amplitude) * math.sin(math.pi * t / duration) if 0.0 <= t <= duration else 0.0


def _nodes(nodes, what: str) -> np.ndarray:
    arr = np.unique(np.asarray(nodes, dtype=np.int64).ravel())
    require(len(arr) > 0, f"{what}: empty node set")
    return arr


def _components(components, what: str) -> tuple[int, ...]:
    comps = tuple(sorted({int(c) for c in np.atleast_1d(components)}))
    require(len(comps) > 0 and all(c in (0, 1, 2) for c in comps),
            f"{what}: components = {components}: must be among 0, 1, 2 (x, y, z)")
    return comps


@dataclass(frozen=True)
class Fixed:
    """u = 0 on `components` of `nodes` (clamped with all three, roller with one)."""

    nodes: np.ndarray
    components: tuple[int, ...] = (0, 1, 2)

    def __post_init__(self):
        object.__setattr__(self, "nodes", _nodes(self.nodes, "Fixed"))
        object.__setattr__(self, "components", _components(self.components, "Fixed"))


@dataclass(frozen=True)
class PrescribedVelocity:
    """v = history(t) [m/s] on `component` of `nodes`."""

    nodes: np.ndarray
    component: int
    history: History

    def __post_init__(self):
        object.__setattr__(self, "nodes", _nodes(self.nodes, "PrescribedVelocity"))
        object.__setattr__(self, "component", _components(self.component, "PrescribedVelocity")[0])


@dataclass(frozen=True)
class NodalForce:
    """f = force * history(t) [N] on each of `nodes`; force (3,) for all, or (k, 3) one row per node."""

    nodes: np.ndarray
    force: np.ndarray
    history: History = field(default_factory=constant)

    def __post_init__(self):
        nodes = np.asarray(self.nodes, dtype=np.int64).ravel()
        force = np.asarray(self.force, dtype=np.float64)
        force = np.broadcast_to(force, (len(nodes), 3)) if force.shape == (3,) else force
        require(force.shape == (len(nodes), 3), f"NodalForce: force has shape {force.shape}: must be (3,) or "
                                                 f"({len(nodes)}, 3)")
        object.__setattr__(self, "nodes", nodes)
        object.__setattr__(self, "force", np.ascontiguousarray(force))


@dataclass(frozen=True)
class Pressure:
    """Pressure [Pa] * history(t) on `faces` (k, 3 or 4) in outward node order; positive pushes inwards."""

    faces: np.ndarray
    pressure: float
    history: History = field(default_factory=constant)

    def __post_init__(self):
        faces = np.ascontiguousarray(self.faces, dtype=np.int64)
        require(faces.ndim == 2 and faces.shape[1] in (3, 4) and len(faces) > 0,
                f"Pressure: faces has shape {faces.shape}: must be (k >= 1, 3 or 4)")
        object.__setattr__(self, "faces", faces)
        object.__setattr__(self, "pressure", float(self.pressure))


@dataclass(frozen=True)
class VelocityGroup:
    """Resolved prescribed velocity: flat `dofs` (k,) int64 follow `history`."""

    dofs: np.ndarray
    history: History


@dataclass(frozen=True)
class LoadGroup:
    """Resolved load: f[dofs] += values * history(t), `dofs` (k,) int64, `values` (k,) [N]."""

    dofs: np.ndarray
    values: np.ndarray
    history: History


def pressure_nodal_forces(node_x: np.ndarray, faces: np.ndarray, pressure: float) -> np.ndarray:
    """(n_nodes, 3) consistent nodal forces of a uniform `pressure` on `faces` (reference configuration)."""
    from femdem.fem import hex8, tet4

    mod = hex8 if faces.shape[1] == 4 else tet4
    out = np.zeros((len(node_x), 3))
    xf = node_x[faces]                                        # (k, nf, 3)
    for s, w in zip(mod.FACE_QP_POINTS, mod.FACE_QP_WEIGHTS):
        N, dN = mod.face_shape(s)
        t1 = np.einsum("a,kai->ki", dN[:, 0], xf)
        t2 = np.einsum("a,kai->ki", dN[:, 1], xf)
        n_da = np.cross(t1, t2) * w                           # outward normal times area weight
        contrib = -pressure * N[None, :, None] * n_da[:, None, :]
        np.add.at(out, faces, contrib)
    return out


def resolve(n_nodes: int, node_x: np.ndarray, fixed=(), velocities=(), forces=(), pressures=()):
    """Flat dof arrays from specifications: (fixed_dofs, velocity groups, load groups). Conflicts raise."""
    def check_nodes(nodes, what):
        if len(nodes) and (nodes.min() < 0 or nodes.max() >= n_nodes):
            bad = nodes[(nodes < 0) | (nodes >= n_nodes)][0]
            raise InputError(f"{what}: node {bad} does not exist (mesh has {n_nodes} nodes)")

    fixed_dofs = []
    for bc in fixed:
        check_nodes(bc.nodes, "Fixed")
        fixed_dofs.append((3 * bc.nodes[:, None] + np.array(bc.components)[None, :]).ravel())
    fixed_dofs = np.unique(np.concatenate(fixed_dofs)) if fixed_dofs else np.zeros(0, dtype=np.int64)
    groups, taken = [], set(fixed_dofs.tolist())
    for bc in velocities:
        check_nodes(bc.nodes, "PrescribedVelocity")
        dofs = 3 * bc.nodes + bc.component
        clash = taken.intersection(dofs.tolist())
        if clash:
            d = min(clash)
            raise InputError(f"PrescribedVelocity: node {d // 3} component {d % 3} is already constrained")
        taken.update(dofs.tolist())
        groups.append(VelocityGroup(dofs.astype(np.int64), bc.history))
    loads = []
    for bc in forces:
        check_nodes(bc.nodes, "NodalForce")
        loads.append(LoadGroup((3 * bc.nodes[:, None] + np.arange(3)).ravel(), bc.force.ravel().copy(),
                               bc.history))
    for bc in pressures:
        check_nodes(bc.faces.ravel(), "Pressure")
        f = pressure_nodal_forces(node_x, bc.faces, bc.pressure)
        nodes = np.unique(bc.faces)
        loads.append(LoadGroup((3 * nodes[:, None] + np.arange(3)).ravel(), f[nodes].ravel(), bc.history))
    return fixed_dofs.astype(np.int64), tuple(groups), tuple(loads)
