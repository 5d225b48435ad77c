r"""Triaxial compression of a DEM specimen: a lateral confining pressure p, then axial compression past the peak.

Why this set-up (docs/triaxial.md): a triaxial cell loads the specimen's lateral surface through an oil-filled
membrane, a pressure that follows the surface and carries no shear. Here the pressure is applied the same way, as
forces on the spheres of the four lateral faces: each face carries p times its current area (its height and width
measured from the platens' and the faces' sphere layers as the specimen deforms), shared among the face's spheres
by r^2 times a linear correction that centres the resultant on the face (`centred_shares`), normal to the face
and inward. A rigid servo-controlled wall would add a stiffness of its
own and friction or none depending on its law; the membrane has neither. The platens are frictionless (free
across), as in `femdem.materials.virtual_tests`.

Protocol, as in a lab cell:

1. **hydrostatic stage**: the lateral pressure and the axial stress rise together to p. The path is the static
   elastic solution for that state (`hydrostatic_mode`: one linear solve per unit pressure), followed at the
   axial strain rate of the test from rest in equilibrium (every sphere takes the mode's velocity, as the
   uniaxial test starts from its own elastic mode);
2. **axial stage**: the platens close at the strain rate while p holds (`virtual_tests.uniaxial_test` with this
   confinement), until the axial stress has dropped to `stop_drop` of its peak or the strain reaches
   `max_strain`.

The applied pressure is checked inside the specimen, not only on its faces: `lateral_stress` sums the link and
contact forces crossing the mid-planes x = x_mid and y = y_mid (the stress a lab cannot measure).

Rigid motions: the platens are free across and the pressure's resultants are collinear (each face's share
centred on it, `centred_shares`), so nothing holds the specimen's sliding across and turning about its axis but
nothing drives them either; two spheres of the bottom platen pin them (3-2-1: x and y of the one nearest the axis,
x of one on the y axis), moving with the elastic mode, so they carry no force in the elastic range.

Bad input: p < 0; p at or above the specimen's **hydrostatic capacity** (`HydrostaticMode.capacity`: the pressure
at which the first link inside the specimen, away from the loaded layers of the faces and platens, reaches its
tensile or Mohr-Coulomb limit in the elastic hydrostatic state: past it the specimen is damaged before the axial
load starts; the loaded layers' few links are left out, their forces are the point loads' local effect).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from femdem.dem.model import DEMModel
from femdem.dem.stiffness import link_frames
from femdem.errors import InputError
from femdem.materials.virtual_tests import (
    Specimen,
    elastic_mode,
    network_stiffness,
    platen_stress,
    solve_network,
    uniaxial_test,
)

#: outward normals of the four lateral faces, in the order of `LateralFaces.faces`
FACE_NORMALS = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 1.0, 0.0]])


@dataclass(frozen=True, eq=False)
class LateralFaces:
    """The sphere layers of the four lateral faces (-x, +x, -y, +y) and each sphere's share of its face's force."""

    faces: tuple
    shares: tuple
    width: np.ndarray           # (2,) initial distance between the -x/+x and the -y/+y layers' mean centres
    size: np.ndarray            # (3,) the specimen's nominal box [m]
    centre: np.ndarray          # (3,) its centre [m]
    centre_x: np.ndarray        # (n, 3) the reference centres of the spheres [m]

    def widths(self, x: np.ndarray) -> np.ndarray:
        """(2,) the current distances between the -x/+x and the -y/+y layers' mean centres."""
        f = self.faces
        return np.array([x[f[1], 0].mean() - x[f[0], 0].mean(), x[f[3], 1].mean() - x[f[2], 1].mean()])


def lateral_faces(particle_x: np.ndarray, particle_radius: np.ndarray, lo, hi) -> LateralFaces:
    """The spheres whose centre lies within 1.1 mean radii of the outermost centre on each lateral face of the box
    [lo, hi] (the platens' rule, `virtual_tests.make_specimen`); shares r^2 centred on each face
    (`centred_shares`)."""
    x, r = particle_x, particle_radius
    rm = float(r.mean())
    centre = 0.5 * (np.asarray(lo, float) + np.asarray(hi, float))
    faces, shares = [], []
    for k in range(4):
        axis, sign = k // 2, (-1.0 if k % 2 == 0 else 1.0)
        c = sign * x[:, axis]
        idx = np.flatnonzero(c >= c.max() - 1.1 * rm)
        if len(idx) < 3:
            raise InputError("triaxial specimen: too few spheres on a lateral face (use a finer packing)")
        faces.append(idx)
        shares.append(centred_shares(x[idx][:, [1 - axis, 2]] - centre[[1 - axis, 2]], r[idx] ** 2))
    out = LateralFaces(faces=tuple(faces), shares=tuple(shares), width=np.zeros(2),
                       size=np.asarray(hi, float) - np.asarray(lo, float), centre=centre, centre_x=x)
    out.width[:] = out.widths(x)
    return out


def centred_shares(d: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Shares w (1 + a d_0 + b d_1), normalised, whose centroid is at d = 0 (the face's centre): opposite faces'
    resultants are then collinear and the pressure exerts no moment on the specimen."""
    A = np.einsum("i,ij,ik->jk", w, d, d)
    ab = np.linalg.solve(A, -(w @ d))
    out = w * (1.0 + d @ ab)
    if np.any(out <= 0):
        raise InputError("triaxial specimen: a lateral face too irregular to centre the pressure on it")
    return out / out.sum()


def face_areas(spec: Specimen, faces: LateralFaces, x: np.ndarray) -> np.ndarray:
    """(4,) the faces' current areas: nominal side x height, scaled by the layers' current over initial distances."""
    height = (x[spec.top, 2].mean() - x[spec.bottom, 2].mean()) / spec.length
    wx, wy = faces.widths(x) / faces.width
    sx, sy, sz = faces.size
    a_x = sy * sz * wy * height      # the faces normal to x span y and z
    a_y = sx * sz * wx * height
    return np.array([a_x, a_x, a_y, a_y])


def pressure_forces(spec: Specimen, faces: LateralFaces, pressure, x: np.ndarray, out: np.ndarray) -> None:
    """Write into `out` (n, 3) the forces of the pressure [Pa] on the lateral faces at positions `x` (inward, p
    times each face's current area, shared as `LateralFaces.shares`); `pressure` is one value or two, on the faces
    normal to x and to y; the other rows are left as they are."""
    areas = face_areas(spec, faces, x)
    px, py = np.broadcast_to(np.asarray(pressure, float), (2,))
    for idx in faces.faces:
        out[idx] = 0.0
    for k, (idx, share) in enumerate(zip(faces.faces, faces.shares)):
        out[idx] -= ((px if k < 2 else py) * areas[k]) * share[:, None] * FACE_NORMALS[k]


@dataclass(frozen=True, eq=False)
class HydrostaticMode:
    """The static elastic state of the specimen under a unit hydrostatic pressure (1 Pa laterally and axially)."""

    u: np.ndarray               # (n, 6) displacement and rotation of every sphere per unit pressure [m/Pa, rad/Pa]
    axial_strain: float         # platen strain per unit pressure [1/Pa] (negative)
    capacity: float             # the pressure at which the first inner link reaches its limit [Pa]
    lateral_stress: np.ndarray  # (2,) sigma_xx, sigma_yy through the mid-planes per unit pressure [-]


def hydrostatic_mode(model: DEMModel, spec: Specimen, faces: LateralFaces) -> HydrostaticMode:
    """The unit hydrostatic state by superposition of two static solves of the intact network: the lateral
    pressure with the platens held (axial stress s_L), plus the unit platen strain of `elastic_mode` (stress E per
    unit strain) times (-1 - s_L)/E, so that the axial stress is -1 Pa too."""
    x = model.particle_x0
    K = network_stiffness(model)
    platens = np.concatenate([spec.bottom, spec.top])
    load = np.zeros((len(x), 3))
    pressure_forces(spec, faces, 1.0, x, load)
    load6 = np.zeros((len(x), 6))
    load6[:, :3] = load
    u_lat = solve_network(K, 6 * platens + 2, np.zeros(len(platens)), x, load=load6.ravel())
    stress_lat = platen_stress(K @ u_lat, spec)
    young, _, u_unit = elastic_mode(model, spec, stiffness=K)
    alpha = (-1.0 - stress_lat) / young
    u = u_lat.reshape(-1, 6) + alpha * u_unit
    fn, fs = _link_forces(model, u)
    loaded = np.zeros(len(x), bool)
    for idx in (*faces.faces, spec.bottom, spec.top):
        loaded[idx] = True
    inner = ~(loaded[model.link_pairs[:, 0]] | loaded[model.link_pairs[:, 1]])
    capacity = _capacity(model, fn[inner], np.linalg.norm(fs[inner], axis=1), inner)
    return HydrostaticMode(u=u, axial_strain=float(alpha), capacity=capacity,
                           lateral_stress=_plane_stress_static(model, fn, fs, spec, faces))


def _link_forces(model: DEMModel, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(normal force, tension positive (m,); shear force (m, 3)) of every link on its first sphere's side for the
    small displacement u (n, 6), with the kinematics of `femdem.dem.stiffness`."""
    a, b = model.link_pairs[:, 0], model.link_pairs[:, 1]
    n, la, lb = link_frames(model.particle_x0, model.particle_radius, model.link_pairs)
    delta = u[b, :3] - u[a, :3] + la[:, None] * np.cross(n, u[a, 3:]) + lb[:, None] * np.cross(n, u[b, 3:])
    dn = np.sum(delta * n, axis=1)
    return model.link_kn * dn, model.link_ks[:, None] * (delta - dn[:, None] * n)


def _capacity(model: DEMModel, fn: np.ndarray, fs: np.ndarray, links: np.ndarray) -> float:
    """The smallest load factor at which one of the links `links` (mask), of forces (fn, fs) per unit load, reaches
    its tensile limit (fn > 0: t S) or its Mohr-Coulomb limit |F_s| = C S + tan(phi) <-F_n> (the law of
    `femdem.dem.laws.hentz`)."""
    tan_phi = math.tan(model.params.friction_angle)
    with np.errstate(divide="ignore", invalid="ignore"):
        tension = np.where(fn > 0, model.link_fn_max[links] / fn, np.inf)
        excess = fs - tan_phi * np.maximum(-fn, 0.0)
        shear = np.where(excess > 0, model.link_coh0[links] / excess, np.inf)
    return float(min(tension.min(initial=np.inf), shear.min(initial=np.inf)))


def _crossing(x: np.ndarray, pairs: np.ndarray, axis: int, mid: float) -> tuple[np.ndarray, np.ndarray]:
    """The pairs whose segment crosses the plane x_axis = mid, and +1/-1 where their first sphere lies below it."""
    below_a = x[pairs[:, 0], axis] < mid
    below_b = x[pairs[:, 1], axis] < mid
    cross = np.flatnonzero(below_a != below_b)
    return cross, np.where(below_a[cross], 1.0, -1.0)


def _plane_area(spec: Specimen, faces: LateralFaces, x: np.ndarray, axis: int) -> float:
    """The current area of the mid-plane normal to `axis` (0: x, 1: y)."""
    return float(face_areas(spec, faces, x)[2 * axis])


def _plane_stress_static(model, fn, fs, spec, faces) -> np.ndarray:
    """sigma_xx, sigma_yy through the mid-planes of the static state of link forces (fn, fs) (`_link_forces`)."""
    x = model.particle_x0
    pairs = model.link_pairs
    d = x[pairs[:, 1]] - x[pairs[:, 0]]
    n = d / np.linalg.norm(d, axis=1)[:, None]
    force_on_a = fn[:, None] * n + fs           # tension pulls a towards b
    out = np.zeros(2)
    for axis in (0, 1):
        mid = 0.5 * (x[faces.faces[2 * axis], axis].mean() + x[faces.faces[2 * axis + 1], axis].mean())
        cross, sign = _crossing(x, pairs, axis, mid)
        out[axis] = np.sum(sign * force_on_a[cross, axis]) / _plane_area(spec, faces, x, axis)
    return out


def lateral_stress(solver, spec: Specimen, faces: LateralFaces) -> np.ndarray:
    """(sigma_xx, sigma_yy) [Pa, tension positive] inside the specimen now: the link and contact forces crossing
    the mid-planes between the lateral faces, over the planes' current areas (at the last force computation)."""
    x = solver.state.particle_x
    out = np.zeros(2)
    c = solver.contacts
    for axis in (0, 1):
        mid = 0.5 * (x[faces.faces[2 * axis], axis].mean() + x[faces.faces[2 * axis + 1], axis].mean())
        total = 0.0
        for pairs, force in ((solver.model.link_pairs, solver.link_force), (c.pairs[: c.n], c.force[: c.n])):
            cross, sign = _crossing(x, pairs, axis, mid)
            total += float(np.sum(sign * force[cross, axis]))
        out[axis] = total / _plane_area(spec, faces, x, axis)
    return out


def _pins(spec: Specimen, faces: LateralFaces) -> tuple[int, int]:
    """Two spheres of the bottom platen: the one nearest the axis and one far along +y near the x = centre line."""
    b = spec.bottom
    off = faces.centre_x[b, :2] - faces.centre[:2]
    a, c = int(b[np.argmin(np.hypot(off[:, 0], off[:, 1]))]), int(b[np.argmax(off[:, 1] - np.abs(off[:, 0]))])
    if faces.centre_x[c, 1] - faces.centre_x[a, 1] < 0.25 * faces.size[1]:
        raise InputError("triaxial specimen: its bottom platen has no sphere far enough along y to pin the "
                         "rotation about the axis (use a finer packing)")
    return a, c


class Confinement:
    """A lateral pressure for `virtual_tests.uniaxial_test`: `start` brings the specimen to the hydrostatic state
    p at the test's strain rate, `apply` keeps p on the faces as they move."""

    def __init__(self, spec: Specimen, faces: LateralFaces, mode: HydrostaticMode, pressure: float):
        if not pressure >= 0 or not math.isfinite(pressure):
            raise InputError(f"confinement = {pressure:g} Pa: must be >= 0")
        if pressure >= mode.capacity:
            raise InputError(f"confinement = {pressure / 1e6:.4g} MPa: at or above the specimen's hydrostatic "
                             f"capacity {mode.capacity / 1e6:.4g} MPa (its first link fails under that pressure "
                             "before any axial load)")
        self.spec, self.faces, self.mode, self.pressure = spec, faces, mode, float(pressure)
        self.pins = _pins(spec, faces)
        self.hydrostatic_steps = 0
        self.hydrostatic_lateral_stress = np.zeros(2)

    def start(self, solver, strain_rate: float, *, min_steps: int = 2000, progress=None) -> None:
        """The hydrostatic stage: the static path to p followed at `strain_rate` of axial strain (at least
        `min_steps` steps), from the mode's velocity; the platens follow the mode's axial strain."""
        s = solver.state
        p = self.pressure
        if p == 0.0:
            return
        steps = max(min_steps, math.ceil(abs(self.mode.axial_strain) * p / (strain_rate * solver.dt)))
        duration = steps * solver.dt
        s.particle_v[:] = (p / duration) * self.mode.u[:, :3]
        s.particle_omega[:] = (p / duration) * self.mode.u[:, 3:]
        z = s.particle_x[:, 2]
        zmid = 0.5 * (z[self.spec.top].mean() + z[self.spec.bottom].mean())
        for group in (self.spec.bottom, self.spec.top):
            solver.fixed[group, 2] = True
            solver.v_fixed[group, 2] = (p / duration) * self.mode.axial_strain * (z[group] - zmid)
        self.hold(solver, s.particle_v)
        chunk = 10
        done = 0
        while done < steps:
            k = min(chunk, steps - done)
            pressure_forces(self.spec, self.faces, p * (done + 0.5 * k) / steps, s.particle_x, solver.external_force)
            solver.run(k)
            done += k
            if progress is not None:
                progress.advance(k, sim=f"p={p * done / steps / 1e6:.2f} MPa")
        self.apply(solver, -p)
        self.hydrostatic_steps = steps
        self.hydrostatic_lateral_stress = lateral_stress(solver, self.spec, self.faces)

    def lateral_stress(self, solver) -> np.ndarray:
        """sigma_xx, sigma_yy inside the specimen now (`lateral_stress`)."""
        return lateral_stress(solver, self.spec, self.faces)

    def hold(self, solver, v: np.ndarray) -> None:
        """Pin the rigid motions across the axis: the pins move with the velocities v (n, 3) of the mode."""
        a, b = self.pins
        solver.fixed[a, :2] = True
        solver.v_fixed[a, :2] = v[a, :2]
        solver.fixed[b, 0] = True
        solver.v_fixed[b, 0] = v[b, 0]

    def apply(self, solver, axial_stress: float) -> None:
        """p on the faces at their current positions."""
        pressure_forces(self.spec, self.faces, self.pressure, solver.state.particle_x, solver.external_force)


class Biaxial(Confinement):
    """Biaxial compression for `virtual_tests.uniaxial_test`: the faces normal to x carry `ratio` times the axial
    compressive stress as it is measured (a load that follows the platens' force, as in a servo-controlled biaxial
    frame; it lags by one record, 1/400 of the rise to the peak), those normal to y are free. ratio 1:
    sigma_x = sigma_z, the equal biaxial compression of Kupfer, Hilsdorf & Ruesch (1969)."""

    def __init__(self, spec: Specimen, faces: LateralFaces, ratio: float = 1.0):
        if not 0 < ratio <= 1:
            raise InputError(f"biaxial stress ratio = {ratio:g}: must be in (0, 1]")
        self.spec, self.faces, self.pressure, self.ratio = spec, faces, 0.0, float(ratio)
        self.pins = _pins(spec, faces)
        self.hydrostatic_steps = 0
        self.hydrostatic_lateral_stress = np.zeros(2)

    def apply(self, solver, axial_stress: float) -> None:
        p = self.ratio * max(0.0, -axial_stress)
        pressure_forces(self.spec, self.faces, (p, 0.0), solver.state.particle_x, solver.external_force)


def biaxial_test(model: DEMModel, spec: Specimen, faces: LateralFaces, *, strain_rate: float, ratio: float = 1.0,
                 expected_peak_strain: float | None = None, **kwargs):
    """Equal (``ratio`` 1) or proportional biaxial compression (`Biaxial`): a `virtual_tests.UniaxialResult`
    whose strength is the peak axial compressive stress."""
    return uniaxial_test(model, spec, "compression", strain_rate=strain_rate, confinement=Biaxial(spec, faces, ratio),
                         expected_peak_strain=expected_peak_strain, **kwargs)



def triaxial_series(model: DEMModel, spec: Specimen, faces: LateralFaces, mode: HydrostaticMode, fc: float, ratios,
                    *, strain_rate: float, unconfined_peak_strain: float, progress_bar=None, **kwargs) -> list:
    """One triaxial test (`Confinement`) per confinement p = ratio f_c in `ratios` (all below the hydrostatic
    capacity, else InputError before any is run), the records spaced for a peak strain (1 + 5 p / f_c) times the
    unconfined one (a guess for the spacing only: the DEM's confined peak strains lie below it).
    `progress_bar(label)`: a context manager giving each test's progress; other keywords go to
    `virtual_tests.uniaxial_test`."""
    from contextlib import nullcontext

    over = [r for r in ratios if r * fc >= mode.capacity]
    if over:
        raise InputError(f"confinement p = {over[0] * fc / 1e6:.4g} MPa ({over[0]:.3g} f_c) is at or above the "
                         f"specimen's hydrostatic capacity {mode.capacity / 1e6:.4g} MPa "
                         f"({mode.capacity / fc:.3g} f_c): its links fail before the axial load")
    out = []
    for r in ratios:
        with (progress_bar(f"triaxial p = {r:.3g} f_c") if progress_bar is not None else nullcontext()) as bar:
            out.append(uniaxial_test(model, spec, "compression", strain_rate=strain_rate, progress=bar,
                                     confinement=Confinement(spec, faces, mode, r * fc),
                                     expected_peak_strain=unconfined_peak_strain * (1.0 + 5.0 * r), **kwargs))
    return out
