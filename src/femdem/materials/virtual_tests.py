"""Simulated laboratory tests on a DEM specimen: static elastic, quasi-static uniaxial tension and compression.

Set-up (after YADE's uniax.py, see physics-notes §2.6): the specimen axis is z; the spheres of the first layer at
each end form the platens, moved along z with prescribed velocities strain_rate x (z - z_mid) and free
across (frictionless platens); every sphere starts with the velocity of the static elastic solution for that
strain rate (`elastic_mode`), so that no shock is sent into the specimen and it is in lateral equilibrium from the
first step. Cundall local damping keeps the test quasi-static.

    stress  sigma = (F_bot,z - F_top,z) / (2 A)     (F_*: link and contact forces on the platen spheres, z
                                                    component; tension positive; A the nominal cross-section)
    strain  eps   = (zbar_top - zbar_bot) / L0 - 1  (zbar: mean centre height of the platen spheres)
    E       slope of sigma(eps) fitted on the elastic window of the rising branch: 10-40 % of the peak in
            tension, 2-10 % of the peak in compression (with f_c/f_t ~ 10, 10 % of f_c is already about f_t: above
            it lateral links start to crack and the secant no longer measures the elastic modulus)
    nu      -1/2 (eps_x + eps_y) / eps_z with eps_k the slope of the interior spheres' displacement increment
            against their position on each axis, over the same window (physics-notes §1.3)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from femdem.dem.model import DEMModel
from femdem.dem.simulation import DEMSolver
from femdem.dem.stiffness import link_network_stiffness
from femdem.errors import InputError, SimulationError


@dataclass(frozen=True, eq=False)
class Specimen:
    """A prismatic specimen along z: platen and interior sphere sets and the nominal geometry."""

    area: float
    length: float
    bottom: np.ndarray
    top: np.ndarray
    interior: np.ndarray


def make_specimen(particle_x: np.ndarray, particle_radius: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> Specimen:
    """Platens: spheres whose centre lies within 1.1 mean radii of the lowest/highest centre.

    Interior (for nu): centres at least 2 mean radii from the lateral faces and in the middle 60 % of the height.
    """
    x, r = particle_x, particle_radius
    rm = float(r.mean())
    z = x[:, 2]
    bottom = np.flatnonzero(z <= z.min() + 1.1 * rm)
    top = np.flatnonzero(z >= z.max() - 1.1 * rm)
    zmid, half = 0.5 * (z.min() + z.max()), 0.5 * (z.max() - z.min())
    lateral = np.min(np.stack([x[:, 0] - lo[0], hi[0] - x[:, 0], x[:, 1] - lo[1], hi[1] - x[:, 1]]), axis=0)
    interior = np.flatnonzero((lateral >= 2.0 * rm) & (np.abs(z - zmid) <= 0.6 * half))
    if len(bottom) < 3 or len(top) < 3 or len(interior) < 10:
        raise InputError("specimen: too few spheres for platens and interior (use a finer packing)")
    area = float((hi[0] - lo[0]) * (hi[1] - lo[1]))
    length = float(z[top].mean() - z[bottom].mean())
    return Specimen(area=area, length=length, bottom=bottom, top=top, interior=interior)


def _strain_slopes(x0: np.ndarray, du: np.ndarray) -> np.ndarray:
    """Least-squares slopes d(du_k)/d(x_k) for k = x, y, z."""
    return np.array([np.polyfit(x0[:, k], du[:, k], 1)[0] for k in range(3)])


#: how a test's axial strain is measured: between the platens (the specimen's length change) or on a gauge over
#: its middle (the interior spheres' axial displacement gradient, as an extensometer on the middle of a lab
#: specimen), which the end zones at the platens do not enter
MODULI = ("platens", "gauge")


def elastic_mode(model: DEMModel, spec: Specimen, modulus: str = "platens", *,
                 stiffness: sp.spmatrix | None = None) -> tuple[float, float, np.ndarray]:
    """Static elastic response to a unit axial strain: (E, nu, u) with u (n, 6) the displacement and rotation
    of every sphere per unit strain. One sparse linear solve of the intact link network (no dynamics). E is the
    stress over the strain `modulus` measures (`MODULI`).

    The platen spheres take u_z = (z - z_mid) (the same field the quasi-static test prescribes) and are free
    across; a weak spring (1e-10 of the mean diagonal) on every DOF removes the rigid modes across the axis.
    `stiffness`: the network's `network_stiffness`, if the caller has it already.
    """
    if modulus not in MODULI:
        raise InputError(f"modulus = {modulus!r}: must be one of {', '.join(MODULI)}")
    stress, e, u = _unit_strain_response(model, spec, stiffness)
    young = stress if modulus == "platens" else stress / e[2]
    return float(young), float(-0.5 * (e[0] + e[1]) / e[2]), u


def static_moduli(model: DEMModel, spec: Specimen) -> tuple[float, float, float]:
    """(E between the platens, E on the gauge, nu) from the one solve of `elastic_mode`."""
    stress, e, _ = _unit_strain_response(model, spec)
    return float(stress), float(stress / e[2]), float(-0.5 * (e[0] + e[1]) / e[2])


def flexural_modulus(model: DEMModel, spec: Specimen, lo, hi, modulus: str = "platens", *,
                     stiffness: sp.spmatrix | None = None) -> float:
    """The specimen's static flexural modulus E_f = M / (kappa I) about its y axis, by one linear solve: the platen
    spheres take u_z = (x - x_c)(z - z_mid) (each platen rotated by a unit curvature's end slope, free across, as
    `elastic_mode` moves them for a unit strain), M is the moment of the top platen's reaction about x_c (the mean
    of both platens'), I = W_y W_x^3 / 12 of the nominal section [lo, hi]. `modulus` says where kappa is read:
    ``platens`` the unit curvature imposed, ``gauge`` the slope along x of the interior spheres' axial strain
    (u_z fitted by a + b x + c y + z (d + e x + f y) over `spec.interior`: kappa = e), which the platens' end
    zones do not enter, as `elastic_mode`'s gauge E. For a homogeneous continuum in pure bending E_f = E."""
    if modulus not in MODULI:
        raise InputError(f"modulus = {modulus!r}: must be one of {', '.join(MODULI)}")
    x = model.particle_x0
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    K = network_stiffness(model) if stiffness is None else stiffness
    zmid = 0.5 * (x[spec.top, 2].mean() + x[spec.bottom, 2].mean())
    xc = 0.5 * (lo[0] + hi[0])
    platens = np.concatenate([spec.bottom, spec.top])
    u = solve_network(K, 6 * platens + 2, (x[platens, 0] - xc) * (x[platens, 2] - zmid), x)
    f = K @ u
    moment = 0.5 * (((x[spec.top, 0] - xc) * f[6 * spec.top + 2]).sum()
                    - ((x[spec.bottom, 0] - xc) * f[6 * spec.bottom + 2]).sum())
    kappa = 1.0
    if modulus == "gauge":
        xi = x[spec.interior]
        A = np.stack([np.ones(len(xi)), xi[:, 0], xi[:, 1], xi[:, 2], xi[:, 0] * xi[:, 2], xi[:, 1] * xi[:, 2]],
                     axis=1)
        coef, *_ = np.linalg.lstsq(A, u.reshape(-1, 6)[spec.interior, 2], rcond=None)
        kappa = float(coef[4])
    inertia = float((hi[1] - lo[1]) * (hi[0] - lo[0]) ** 3 / 12.0)
    return float(moment / (kappa * inertia))


def network_stiffness(model: DEMModel) -> sp.csc_matrix:
    """The intact link network's stiffness at the reference configuration (`femdem.dem.stiffness`)."""
    return link_network_stiffness(model.particle_x0, model.particle_radius, model.link_pairs, model.link_kn,
                                  model.link_ks, model.link_kr).tocsc()


def platen_stress(f: np.ndarray, spec: Specimen) -> float:
    """The axial stress [Pa, tension positive] of the platens' reactions f (6 n,) of a static solve."""
    return float(0.5 * (f[6 * spec.top + 2].sum() - f[6 * spec.bottom + 2].sum()) / spec.area)


def _unit_strain_response(model: DEMModel, spec: Specimen, K=None) -> tuple[float, np.ndarray, np.ndarray]:
    """(axial stress, interior strain slopes (3,), u (n, 6)) of the static solve for a unit platen strain."""
    x = model.particle_x0
    K = network_stiffness(model) if K is None else K
    zmid = 0.5 * (x[spec.top, 2].mean() + x[spec.bottom, 2].mean())
    platens = np.concatenate([spec.bottom, spec.top])
    fixed = 6 * platens + 2
    u_fixed = x[platens, 2] - zmid
    u = solve_network(K, fixed, u_fixed, x)
    stress = platen_stress(K @ u, spec)
    u = u.reshape(-1, 6)
    return stress, _strain_slopes(x[spec.interior], u[spec.interior, :3]), u


#: dofs from which `solve_network` uses algebraic multigrid instead of a direct factorisation
AMG_FROM_DOFS = 6000


def solve_network(K: sp.spmatrix, fixed: np.ndarray, u_fixed: np.ndarray, particle_x: np.ndarray, *,
                  load: np.ndarray | None = None, method: str = "auto", rtol: float = 1e-10) -> np.ndarray:
    """The static displacement u (6 n,) of a link network of stiffness `K` (6 dofs per sphere) with the dofs
    `fixed` at `u_fixed` and the forces `load` (6 n,) on the others (none by default); a weak spring (1e-10 of
    the mean diagonal) on every dof removes the rigid modes the held dofs leave.

    ``direct``: SuperLU on the free dofs (exact; its fill grows fast with a 3D packing: 17 s and 0.86 GB for
    3 928 spheres here, ~340 s and 5 GB for 14 000). ``amg``: conjugate gradients preconditioned by pyamg's
    smoothed aggregation on the 6 x 6 blocks of the spheres (a held dof's row: its diagonal alone), with the six rigid
    motions (translations; rotations, with the spheres' own rotations) as its near-null space, to a relative
    residual `rtol` (benchmarks/static_solve.py). ``auto``: amg from `AMG_FROM_DOFS` dofs."""
    if method not in ("auto", "direct", "amg"):
        raise InputError(f"solve_network: method = {method!r}: must be auto, direct or amg")
    N = K.shape[0]
    if method == "auto":
        method = "amg" if N >= AMG_FROM_DOFS else "direct"
    reg = 1e-10 * float(K.diagonal().mean())
    u = np.zeros(N)
    u[fixed] = u_fixed
    if method == "direct":
        free = np.setdiff1d(np.arange(N), fixed)
        K = K.tocsc()
        Kff = (K[free][:, free] + reg * sp.identity(len(free), format="csc")).tocsc()
        rhs = -K[free][:, fixed] @ u_fixed
        if load is not None:
            rhs = rhs + load[free]
        u[free] = spla.spsolve(Kff, rhs)
        return u

    held = np.zeros(N)
    held[fixed] = 1.0
    scale = np.zeros(N)
    scale[fixed] = K.diagonal()[fixed]                # a held dof's row: its own diagonal, so CG weighs it alike
    keep = sp.diags(1.0 - held)
    A = (keep @ K @ keep + sp.diags(scale) + reg * sp.identity(N)).tobsr(blocksize=(6, 6))
    b = -(K @ u)
    if load is not None:
        b += load
    b[fixed] = (scale[fixed] + reg) * u_fixed
    c = particle_x.mean(axis=0)
    B = np.zeros((len(particle_x), 6, 6))
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1.0
        B[:, k, k] = 1.0                                  # translation along k
        B[:, 0:3, 3 + k] = np.cross(e, particle_x - c)    # rotation about k: u = e x (x - c), theta = e
        B[:, 3 + k, 3 + k] = 1.0
    return amg_cg(A, b, B=B.reshape(N, 6), max_coarse=300, rtol=rtol, maxiter=2000, name="solve_network")


def amg_cg(A: sp.spmatrix, b: np.ndarray, *, B: np.ndarray | None = None, max_coarse: int = 300,
           rtol: float = 1e-10, maxiter: int = 2000, name: str = "static solve") -> np.ndarray:
    """x of A x = b (A symmetric positive definite) by conjugate gradients preconditioned with pyamg's smoothed
    aggregation (near-null space `B`); SimulationError if the relative residual stays above 10 `rtol`.

    pyamg's setup estimates spectral radii from random start vectors drawn from numpy's global generator: it is
    seeded here (and its state put back), so that the same system gives the same x bit for bit."""
    import pyamg

    state = np.random.get_state()
    np.random.seed(0)
    try:
        ml = pyamg.smoothed_aggregation_solver(A, B=B, max_coarse=max_coarse, coarse_solver="splu")
        residuals: list = []
        x = ml.solve(b, tol=rtol, accel="cg", maxiter=maxiter, residuals=residuals)
    finally:
        np.random.set_state(state)
    if residuals[-1] > 10 * rtol * residuals[0]:
        raise SimulationError(f"{name}: conjugate gradients stopped at a relative residual "
                              f"{residuals[-1] / residuals[0]:.2g} after {len(residuals)} iterations")
    return x


def elastic_static(model: DEMModel, spec: Specimen, modulus: str = "platens") -> tuple[float, float]:
    """E and nu of the intact link network by one linear static solve (see `elastic_mode`)."""
    young, nu, _ = elastic_mode(model, spec, modulus)
    return young, nu


@dataclass
class UniaxialResult:
    """Curve and figures of one uniaxial test (tension: stress > 0, compression: stress < 0)."""

    mode: str
    strain_rate: float
    dt: float
    dt_critical: float
    strain: np.ndarray
    stress: np.ndarray
    strength: float
    peak_strain: float
    young_modulus: float
    poisson_ratio: float
    steps: int
    #: E from the interior's axial strain over the same window (`MODULI`: "gauge")
    young_modulus_gauge: float = math.nan
    #: time from the start of the axial loading to the peak [s], and the gauge (interior) axial strain there: the
    #: strain rate the specimen's middle had, gauge_peak_strain / peak_time (`femdem study rate`)
    peak_time: float = math.nan
    gauge_peak_strain: float = math.nan
    #: the lateral confining pressure [Pa] (`femdem.materials.triaxial`; 0: uniaxial), the lateral strain record
    #: (mean of x and y, between the lateral faces' layers) and sigma_xx, sigma_yy inside the specimen at the end
    #: of the hydrostatic stage and at the peak
    confinement: float = 0.0
    lateral_strain: np.ndarray = field(repr=False, default=None)
    lateral_stress_hydrostatic: np.ndarray = field(repr=False, default=None)
    lateral_stress_peak: np.ndarray = field(repr=False, default=None)
    hydrostatic_steps: int = 0
    peak_damage: np.ndarray = field(repr=False, default=None)
    peak_x: np.ndarray = field(repr=False, default=None)
    final_damage: np.ndarray = field(repr=False, default=None)
    final_x: np.ndarray = field(repr=False, default=None)


def uniaxial_test(model: DEMModel, spec: Specimen, mode: str, *, strain_rate: float, damping: float = 0.4,
                  dt_safety: float = 0.8, stop_drop: float = 0.5, max_strain: float = 2e-2,
                  records_to_peak: int = 400, expected_peak_strain: float | None = None,
                  progress=None, max_steps: int = 2_000_000, confinement=None) -> UniaxialResult:
    """Quasi-static uniaxial tension (``mode='tension'``) or compression until the stress has dropped to
    `stop_drop` times its peak (or `max_strain`).

    strain_rate : |d eps/dt| [1/s]
    confinement : a lateral pressure (`femdem.materials.triaxial.Confinement`): the specimen is first brought to
        the hydrostatic state p, then loaded axially with p held on its lateral faces (a triaxial test); the
        strain and stress records then start from the unloaded state and include the hydrostatic stage
    """
    if mode not in ("tension", "compression"):
        raise InputError(f"mode = {mode!r}: must be 'tension' or 'compression'")
    sign = 1.0 if mode == "tension" else -1.0
    solver = DEMSolver(model, damping=damping, dt_safety=dt_safety)
    s = solver.state
    lateral0 = None
    if confinement is not None:
        lateral0 = confinement.faces.width
        confinement.start(solver, strain_rate, progress=progress)
    z = s.particle_x[:, 2]
    zmid = 0.5 * (z[spec.top].mean() + z[spec.bottom].mean())
    rate = sign * strain_rate
    # start from the velocity of the static elastic mode: the specimen is in equilibrium from the first step,
    # laterally too (with a small K_s/K_n lateral waves are slow and an axial-only start would lag)
    _, _, u_mode = elastic_mode(model, spec)
    s.particle_v[:] = rate * u_mode[:, :3]
    s.particle_omega[:] = rate * u_mode[:, 3:]
    for group in (spec.bottom, spec.top):
        solver.fixed[group, 2] = True
        solver.v_fixed[group, 2] = rate * (z[group] - zmid)
    if confinement is not None:
        confinement.hold(solver, s.particle_v)
    L0 = spec.length
    dt = solver.dt
    if expected_peak_strain is None:
        expected_peak_strain = 3.0 * model.params.tensile_strength / model.params.young_de
        if mode == "compression":
            expected_peak_strain *= 10.0
    every = max(1, int(expected_peak_strain / (strain_rate * dt) / records_to_peak))
    x_int0 = s.particle_x[spec.interior].copy()
    strains, stresses, interior = [0.0], [0.0], [np.zeros_like(x_int0)]
    lateral = [0.0]
    if confinement is not None:       # the record starts unloaded; the hydrostatic state is its second point
        strains.append((s.particle_x[spec.top, 2].mean() - s.particle_x[spec.bottom, 2].mean()) / L0 - 1.0)
        stresses.append(-confinement.pressure)
        interior.append(np.zeros_like(x_int0))
        lateral.append(float(np.mean(confinement.faces.widths(s.particle_x) / lateral0 - 1.0)))
    peak, peak_at = 0.0, 0
    peak_lateral = None
    step = 0
    while step < max_steps:
        solver.run(every)
        step += every
        f = solver.force
        stress = 0.5 * (f[spec.bottom, 2].sum() - f[spec.top, 2].sum()) / spec.area
        strain = (s.particle_x[spec.top, 2].mean() - s.particle_x[spec.bottom, 2].mean()) / L0 - 1.0
        strains.append(strain)
        stresses.append(stress)
        interior.append(s.particle_x[spec.interior] - x_int0)
        if confinement is not None:
            lateral.append(float(np.mean(confinement.faces.widths(s.particle_x) / lateral0 - 1.0)))
        if progress is not None:
            progress.advance(every, sim=f"eps={strain:+.2e}")
        if sign * stress > peak:
            peak, peak_at = sign * stress, len(stresses) - 1
            peak_damage, peak_x = solver.link_damage(), s.particle_x.copy()
            if confinement is not None:
                peak_lateral = confinement.lateral_stress(solver)
        if confinement is not None:
            confinement.apply(solver, stress)
        if (peak > 0 and sign * stress < stop_drop * peak and len(stresses) - 1 > peak_at) or abs(strain) > max_strain:
            break
    strain_arr, stress_arr = np.array(strains), np.array(stresses)
    window = (0.1, 0.4) if mode == "tension" else (0.02, 0.10)
    young, nu, gauge = _elastic_window(strain_arr, stress_arr, peak_at, interior, x_int0, sign, window)
    first = 1 if confinement is None else 2      # the records on the axial path: every `every` steps from here
    out = UniaxialResult(mode=mode, strain_rate=strain_rate, dt=dt, dt_critical=solver.dt_critical, strain=strain_arr,
                         stress=stress_arr, strength=peak, peak_strain=float(abs(strain_arr[peak_at])),
                         young_modulus=young, poisson_ratio=nu, steps=step, young_modulus_gauge=gauge,
                         peak_time=(peak_at - first + 1) * every * dt,
                         gauge_peak_strain=float(np.polyfit(x_int0[:, 2], interior[peak_at][:, 2], 1)[0]),
                         peak_damage=peak_damage, peak_x=peak_x, final_damage=solver.link_damage(),
                         final_x=s.particle_x.copy())
    if confinement is not None:
        # the elastic window of a confined test starts at the hydrostatic state, a point not measured on the
        # axial path: its E and nu are not the material's (femdem study uniaxial measures those)
        out.young_modulus = out.poisson_ratio = out.young_modulus_gauge = math.nan
        out.confinement = confinement.pressure
        out.lateral_strain = np.array(lateral)
        out.lateral_stress_hydrostatic = confinement.hydrostatic_lateral_stress
        out.lateral_stress_peak = peak_lateral
        out.hydrostatic_steps = confinement.hydrostatic_steps
        out.steps += confinement.hydrostatic_steps
    return out


def _elastic_window(strain, stress, peak_at, interior, x_int0, sign, window):
    """E (platens), nu and E (gauge: the interior's axial strain) from the records between window[0] and
    window[1] times the peak stress on the rising branch."""
    rising = sign * stress[: peak_at + 1]
    peak = rising.max()
    lo = int(np.argmax(rising >= window[0] * peak))
    hi = int(np.argmax(rising >= window[1] * peak))
    if hi - lo < 2:
        lo, hi = 0, max(2, peak_at)
    window = slice(lo, hi + 1)
    young = float(np.polyfit(strain[window], stress[window], 1)[0])
    du = interior[hi] - interior[lo]
    e = _strain_slopes(x_int0, du)
    nu = float(-0.5 * (e[0] + e[1]) / e[2]) if e[2] != 0 else math.nan
    eps_gauge = np.array([np.polyfit(x_int0[:, 2], interior[k][:, 2], 1)[0] for k in range(lo, hi + 1)])
    gauge = float(np.polyfit(eps_gauge, stress[window], 1)[0])
    return young, nu, gauge
