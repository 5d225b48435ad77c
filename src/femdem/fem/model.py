"""The FE region as a time-invariant `FEModel` and a time-varying `FEState`.

`build_model` turns a `Mesh`, a `LinearElastic` material, optional nodal weights alpha (bridging domain) and
boundary conditions into an `FEModel`: validated quadrature data, alpha-weighted lumped masses, resolved dof
arrays and, for the assembled kernel, the stiffness matrix. Nothing in a built model changes during a run.

alpha weighting (Xiao & Belytschko 2004; Frangin et al. 2006), alpha_q = sum_a N_a(xi_q) alpha_a at the
quadrature points::

    M_i   = sum_e sum_q rho alpha_q N_i(xi_q) w_q det J_q       (row sum of int alpha rho N_i N_k dOmega)
    f_i   = sum_e sum_q alpha_q B_i^T sigma(u) w_q det J_q      (int alpha B^T sigma dOmega)
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from femdem.errors import InputError, require
from femdem.fem import bc as bcs
from femdem.fem.elements import ElementType, shape_values
from femdem.fem.geometry import element_gradients, shape_stiffness, share_shapes
from femdem.fem.kernels import assemble_block_csr, block_csr_pattern, node_elem_index
from femdem.fem.material import LinearElastic
from femdem.fem.mesh import Mesh


class ForceKernel(enum.Enum):
    """How the internal force is computed each step (see `femdem.fem.kernels`)."""

    AUTO = "auto"              #: ELEMENT when most elements share a shape (structured meshes), else ASSEMBLED
    ELEMENT = "element"        #: K_e u_e per element from a table of shared element stiffnesses + CSR gather
    ASSEMBLED = "assembled"    #: block-CSR stiffness assembled once, parallel mat-vec


@dataclass(frozen=True)
class Damping:
    """Rayleigh damping C = mass M + stiffness K; `mass` [1/s] >= 0, `stiffness` [s] >= 0."""

    mass: float = 0.0
    stiffness: float = 0.0

    def __post_init__(self):
        for name in ("mass", "stiffness"):
            v = float(getattr(self, name))
            require(v >= 0.0 and np.isfinite(v), f"damping.{name} = {v:g}: must be >= 0")
            object.__setattr__(self, name, v)


@dataclass(frozen=True)
class BlockCSR:
    """Stiffness K in block-CSR form with 3x3 blocks (see `femdem.fem.kernels`)."""

    row_ptr: np.ndarray   # (n_nodes + 1,) int64
    col: np.ndarray       # (n_blocks,) int64
    block: np.ndarray     # (n_blocks, 3, 3) float64 [N/m]

    def to_scipy(self):
        """The same matrix as a `scipy.sparse.bsr_matrix` (3 n_nodes square)."""
        import scipy.sparse as sp

        n = len(self.row_ptr) - 1
        return sp.bsr_matrix((self.block, self.col, self.row_ptr), shape=(3 * n, 3 * n))


@dataclass(frozen=True, eq=False)
class FEModel:
    """Time-invariant data of the FE region. SI units.

    Attributes
    ----------
    node_x : (n_nodes, 3) float64, reference positions [m]
    elem_nodes : (n_elems, npe) int64, connectivity (npe = 8 hex8, 4 tet4)
    elem_type : ElementType
    material : LinearElastic
    node_mass : (n_nodes,) float64, alpha-weighted lumped (row-sum) mass [kg], all > 0
    node_alpha : (n_nodes,) float64 or None, bridging weights in [0, 1] (None: alpha = 1)
    elem_shape : (n_elems,) int64, row of the shape tables used by each element
    shape_grad : (n_shapes, n_qp, npe, 3) float64, dN_a/dx at the quadrature points [1/m]
    shape_wdetj : (n_shapes, n_qp) float64, alpha_q w_q det J_q [m^3]
    node_elem_ptr, node_elem_slot : CSR index node -> (e * npe + local node), int64
    shape_ke : (n_shapes, 3 npe, 3 npe) float64 or None, element stiffness of each shape [N/m]
        (present with ForceKernel.ELEMENT)
    elem_dt : (n_elems,) float64, element critical step 2 / omega_max,e (undamped) [s]
    bc_fixed_dofs : (k,) int64, dofs held at zero displacement (fixed and rollers)
    bc_velocity : tuple of VelocityGroup, prescribed velocities
    loads : tuple of LoadGroup, external nodal forces (pressures already integrated)
    damping : Damping
    kernel : ForceKernel
    stiffness : BlockCSR or None, present with ForceKernel.ASSEMBLED
    source : str, name used in messages
    """

    node_x: np.ndarray
    elem_nodes: np.ndarray
    elem_type: ElementType
    material: LinearElastic
    node_mass: np.ndarray
    node_alpha: np.ndarray | None
    elem_shape: np.ndarray
    shape_grad: np.ndarray
    shape_wdetj: np.ndarray
    node_elem_ptr: np.ndarray
    node_elem_slot: np.ndarray
    shape_ke: np.ndarray | None
    elem_dt: np.ndarray
    bc_fixed_dofs: np.ndarray
    bc_velocity: tuple
    loads: tuple
    damping: Damping
    kernel: ForceKernel
    stiffness: BlockCSR | None
    source: str = "mesh"

    @property
    def n_nodes(self) -> int:
        return len(self.node_x)

    @property
    def n_elems(self) -> int:
        return len(self.elem_nodes)

    @property
    def mesh(self) -> Mesh:
        return Mesh(self.node_x, self.elem_nodes, self.elem_type, self.source)

    def nbytes(self) -> int:
        """Memory held by the model's arrays [bytes]."""
        arrays = [self.node_x, self.elem_nodes, self.node_mass, self.elem_shape, self.shape_grad,
                  self.shape_wdetj, self.node_elem_ptr, self.node_elem_slot, self.elem_dt, self.bc_fixed_dofs]
        if self.node_alpha is not None:
            arrays.append(self.node_alpha)
        if self.shape_ke is not None:
            arrays.append(self.shape_ke)
        if self.stiffness is not None:
            arrays += [self.stiffness.row_ptr, self.stiffness.col, self.stiffness.block]
        return int(sum(a.nbytes for a in arrays))


@dataclass(eq=False)
class FEState:
    """Time-varying data of the FE region.

    Attributes
    ----------
    node_u : (n_nodes, 3) float64, displacement u(t) [m]
    node_v : (n_nodes, 3) float64, velocity at the previous half step v(t - dt/2) [m/s]
        (central differences in leapfrog form; u(t - dt) = u(t) - dt v(t - dt/2))
    time : float, t [s]
    """

    node_u: np.ndarray
    node_v: np.ndarray
    time: float = 0.0

    @classmethod
    def zeros(cls, model: FEModel) -> "FEState":
        return cls(np.zeros((model.n_nodes, 3)), np.zeros((model.n_nodes, 3)), 0.0)


def _element_dt(shape_ke, shape_mass, rho) -> np.ndarray:
    """2 / omega_max of each shape from its own stiffness and lumped mass (an upper bound of the global
    omega_max by the element eigenvalue theorem, so the step it gives is safe); inf for a shape without
    stiffness or with a massless node."""
    m = np.repeat(shape_mass * rho, 3, axis=1)
    live = (m > 0).all(axis=1)
    scale = 1.0 / np.sqrt(np.where(m > 0, m, 1.0))
    out = np.empty(len(shape_ke))
    for s0 in range(0, len(shape_ke), 4096):
        sl = slice(s0, s0 + 4096)
        A = shape_ke[sl] * scale[sl, :, None] * scale[sl, None, :]
        om2 = np.linalg.eigvalsh(A)[:, -1]
        out[sl] = np.where(live[sl] & (om2 > 0), 2.0 / np.sqrt(np.maximum(om2, 1e-300)), np.inf)
    return out


def build_model(mesh: Mesh, material: LinearElastic, *, node_alpha=None, fixed=(), velocities=(), forces=(),
                pressures=(), damping: Damping | None = None, kernel: ForceKernel = ForceKernel.AUTO,
                share: bool = True, incompatible_modes: bool = False) -> FEModel:
    """Build an `FEModel`.

    Parameters
    ----------
    mesh : Mesh
    material : LinearElastic
    node_alpha : (n_nodes,) array in [0, 1] or None
        Bridging weights; stiffness and mass are weighted by alpha interpolated at the quadrature points.
    fixed, velocities, forces, pressures : sequences of `femdem.fem.bc` specifications
    damping : Damping or None
    kernel : ForceKernel
        AUTO picks ELEMENT when there are at most half as many distinct shapes as elements.
    share : bool
        Let elements of identical shape share one gradient table (exact to 1e-12 of the mesh extent).
    incompatible_modes : bool
        hex8 with Wilson-Taylor incompatible modes, condensed per element (`femdem.fem.incompatible`): right in
        bending with few elements across a member's depth.

    Raises
    ------
    InputError
        inverted or degenerate elements, alpha out of [0, 1], a node without mass, conflicting BCs.
    """
    require(isinstance(material, LinearElastic), "build_model: material must be a LinearElastic")
    require(not incompatible_modes or mesh.elem_type.module.NAME == "hex8",
            f"fem.incompatible_modes: only for hex8 elements (the mesh has {mesh.elem_type.module.NAME})")
    kernel = ForceKernel(kernel)
    damping = damping or Damping()
    node_x, elem_nodes, et = mesh.node_x, mesh.elem_nodes, mesh.elem_type
    n_nodes, (n_elems, npe) = len(node_x), elem_nodes.shape
    mod = et.module
    if share:
        elem_shape, shape_elem = share_shapes(node_x, elem_nodes)
    else:
        elem_shape, shape_elem = np.arange(n_elems, dtype=np.int64), np.arange(n_elems, dtype=np.int64)
    rep = np.ascontiguousarray(elem_nodes[shape_elem])
    shape_grad, shape_wdetj = element_gradients(node_x, rep, et, mesh.source, elem_ids=shape_elem)
    _, mass_wdetj = element_gradients(node_x, rep, et, mesh.source, points=mod.MASS_QP_POINTS,
                                      weights=mod.MASS_QP_WEIGHTS, elem_ids=shape_elem)
    N_mass, _ = shape_values(et, mod.MASS_QP_POINTS)          # (n_mq, npe)
    N_qp, _ = shape_values(et, mod.QP_POINTS)                 # (n_qp, npe)

    elem_mass_w = mass_wdetj[elem_shape]                      # (n_elems, n_mq)
    if node_alpha is not None:
        node_alpha = np.ascontiguousarray(node_alpha, dtype=np.float64)
        require(node_alpha.shape == (n_nodes,), f"node_alpha has shape {node_alpha.shape}: must be ({n_nodes},)")
        bad = np.flatnonzero(~((node_alpha >= 0.0) & (node_alpha <= 1.0)))
        require(len(bad) == 0, f"node_alpha[{bad[0] if len(bad) else 0}] = "
                               f"{node_alpha[bad[0]] if len(bad) else 0:g}: must be in [0, 1]")
        elem_alpha_nodes = node_alpha[elem_nodes]             # (n_elems, npe)
        elem_mass_w = elem_mass_w * (elem_alpha_nodes @ N_mass.T)
        elem_qp_alpha = elem_alpha_nodes @ N_qp.T             # (n_elems, n_qp)
        # elements whose nodes all have alpha = 1 are unweighted (their interpolated sum_a N_a = 1 is only 1
        # to round-off, which would give every element its own shape and the slow assembled kernel)
        unweighted = (elem_alpha_nodes == 1.0).all(axis=1)
        elem_qp_alpha[unweighted] = 1.0
        elem_mass_w[unweighted] = mass_wdetj[elem_shape[unweighted]]
        weighted = np.flatnonzero(~unweighted)
        if len(weighted):
            # alpha-weighted elements get their own rows in the shape tables
            new = len(shape_elem) + np.arange(len(weighted))
            shape_elem = np.concatenate([shape_elem, weighted])     # each shape's representative element
            shape_grad = np.concatenate([shape_grad, shape_grad[elem_shape[weighted]]])
            shape_wdetj = np.concatenate([shape_wdetj, shape_wdetj[elem_shape[weighted]]
                                          * elem_qp_alpha[weighted]])
            elem_shape = elem_shape.copy()
            elem_shape[weighted] = new
    elem_mass = material.density * (elem_mass_w @ N_mass)    # (n_elems, npe) row sums
    node_mass = np.bincount(elem_nodes.ravel(), weights=elem_mass.ravel(), minlength=n_nodes)
    massless = np.flatnonzero(~(node_mass > 0.0))
    if len(massless):
        i = int(massless[0])
        raise InputError(f"{mesh.source}: node {i} has no mass (alpha = 0 over its whole support, or it "
                         "belongs to no element); floor alpha or remove the node")
    shape_mass = np.zeros((len(shape_wdetj), npe))
    np.add.at(shape_mass, elem_shape, elem_mass / material.density)   # per-shape element row sums
    counts = np.bincount(elem_shape, minlength=len(shape_wdetj))
    shape_mass /= np.maximum(counts, 1)[:, None]
    lam, mu = material.lame_lambda, material.shear_modulus
    if incompatible_modes:
        from femdem.fem.incompatible import condensed_stiffness

        shape_ke = condensed_stiffness(node_x[elem_nodes[shape_elem]], shape_grad, shape_wdetj, lam, mu)
    else:
        shape_ke = shape_stiffness(shape_grad, shape_wdetj, lam, mu)
    elem_dt = np.ascontiguousarray(_element_dt(shape_ke, shape_mass, material.density)[elem_shape])
    if kernel == ForceKernel.AUTO:
        kernel = ForceKernel.ELEMENT if 2 * len(shape_ke) <= n_elems else ForceKernel.ASSEMBLED

    ptr = np.empty(n_nodes + 1, dtype=np.int64)
    slot = np.empty(n_elems * npe, dtype=np.int64)
    node_elem_index(elem_nodes, n_nodes, ptr, slot)
    fixed_dofs, vel_groups, load_groups = bcs.resolve(n_nodes, node_x, fixed, velocities, forces, pressures)

    stiffness = None
    if kernel == ForceKernel.ASSEMBLED:
        stiffness = assemble_stiffness(elem_nodes, elem_shape, shape_ke, ptr, slot)
        shape_ke = None
    return FEModel(node_x=node_x, elem_nodes=elem_nodes, elem_type=et, material=material,
                   node_mass=np.ascontiguousarray(node_mass), node_alpha=node_alpha,
                   elem_shape=np.ascontiguousarray(elem_shape), shape_grad=np.ascontiguousarray(shape_grad),
                   shape_wdetj=np.ascontiguousarray(shape_wdetj), node_elem_ptr=ptr, node_elem_slot=slot,
                   shape_ke=shape_ke, elem_dt=elem_dt, bc_fixed_dofs=fixed_dofs, bc_velocity=vel_groups,
                   loads=load_groups,
                   damping=damping, kernel=kernel, stiffness=stiffness, source=mesh.source)


def assemble_stiffness(elem_nodes, elem_shape, shape_ke, node_elem_ptr, node_elem_slot) -> BlockCSR:
    """Assemble K (alpha-weighted when the shape stiffnesses are) in block-CSR form."""
    n_nodes = len(node_elem_ptr) - 1
    row_ptr = np.zeros(n_nodes + 1, dtype=np.int64)
    block_csr_pattern(elem_nodes, node_elem_ptr, node_elem_slot, row_ptr, np.zeros(0, dtype=np.int64), True)
    row_ptr = np.cumsum(row_ptr)
    col = np.empty(row_ptr[-1], dtype=np.int64)
    block_csr_pattern(elem_nodes, node_elem_ptr, node_elem_slot, row_ptr, col, False)
    block = np.empty((len(col), 3, 3))
    assemble_block_csr(elem_nodes, elem_shape, shape_ke, row_ptr, col, block)
    return BlockCSR(row_ptr, col, block)


def stiffness_matrix(model: FEModel):
    """K of `model` as a scipy sparse matrix (3 n_nodes square, dof = 3 node + component) [N/m]."""
    K = model.stiffness
    if K is None:
        K = assemble_stiffness(model.elem_nodes, model.elem_shape, model.shape_ke, model.node_elem_ptr,
                               model.node_elem_slot)
    return K.to_scipy()
