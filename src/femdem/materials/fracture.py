r"""Fracture energy of a DEM concrete: a notched beam in three-point bending, G_F from the work of fracture.

Why this test (docs/fracture.md): G_F is what RILEM TC-50 FMC (1985) defines it by, the work of fracture of a beam
notched to half its depth, loaded at mid-span, over the ligament area; it is the test concrete's fracture energy is
tabulated from (the fib Model Code 2010's estimate G_F = 73 f_cm^0.18 N/m is fitted to such tests), and its
curve (load against deflection and against the crack mouth opening, CMOD) is what a lab reports. A wedge splitting
test needs a wedge and its friction; the notched beam needs two rollers and a bearing plate.

Geometry (`NotchedBeam`): depth d, width b, span S = 4 d (RILEM's beams have S = 8 d for d = 100 mm; a DEM beam
costs its length), length S + d / 2, a straight notch of depth d / 2 and one largest sphere diameter wide, cut from
the packing (no link crosses it). The beam's axis is x, its depth z, mid-span at x = 0.

Bearings (`_Bearings`): the load P is applied as forces, down on the top layer's spheres within 2.5 mean radii of
mid-span and up on the bottom layer's within 2.5 mean radii of x = +-S / 2 (bands about 10 mm wide, as a lab's
bearing plates; 11-13 and 22-28 spheres on the 50 mm beam; a band is widened where its spheres cannot take shares
centred on the width), shared so that the forces have no resultant and no moment: the beam is a free body on
its bearings. A band of one sphere row (one mean radius) put 0.5 P on one sphere of some packings, crushed the
concrete under it and moved G_F by 60 % between packings (docs/notes/fracture-2026-12.md). A band held in z
would be a clamp: a cracked half turning about the crack tip shears the links of a held band, which then carries
load long after the crack has crossed the ligament (a first version with held bands 2 d / 10 wide kept 40 % of the
peak load at a CMOD of 1 mm).

Protocol (`bending_test`): every sphere starts on the static elastic mode under these forces (`beam_mode`), so the
beam is in equilibrium from the first step (as the uniaxial tests start from their own elastic mode); the load
follows a **crosshead at a constant rate through a stiff spring on the load point's deflection** where the moment
transfer is bounded or off, else the **crack mouth opening (CMOD) is servo-controlled**, as in a lab's closed-loop
test, through a stiff spring between its programme and the measured CMOD (`bending_test`'s `control`: a beam
whose links carry an elastic moment to rupture still carries load cracked through, docs/fracture.md); Cundall
damping as the calibration's tests have it.

    G_F = (W + W_tail) / (b (d - a))      the work of fracture (RILEM TC-50 FMC) over the ligament area
          W = integral of P d(delta) to the stop (P < `stop_fraction` P_max after the peak)
          W_tail = P_end delta_end, the tail of a hinge's P ~ 1/delta^2 beyond the stop (Elices, Guinea & Planas
          1992, Part 3)

delta is the plate's descent relative to the supports (the work-conjugate of P under these shares). The beam has
no weight (the lab's compensation of self weight is not needed). The energy books are kept beside it: the Cundall
damping's work (booked step by step, `damping_work`: it takes the vibrations each link's failure sets off, in a lab
the material's own damping; in the elastic range it closes the balance, tested), and the kinetic and elastic
energy left at the end (`absorbed_energy` = the work less what is still stored: with the built-in concrete at
zeta = 20 on the 50 mm beam, 20-40 % of the work is still stored in the links' residual stresses when P has
fallen, and how much depends on the CMOD rate, while the work of fracture does not: 186.8 and 189.2 N/m at 0.01
and 0.005 m/s; docs/fracture.md).

Bad input: a beam with too few spheres across its ligament (< 4), a CMOD rate <= 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from femdem.dem.model import DEMModel
from femdem.dem.simulation import DEMSolver
from femdem.errors import InputError, SimulationError
from femdem.materials.virtual_tests import network_stiffness, solve_network

#: span over depth, notch depth over depth (module docstring); the bearings' half widths in mean radii, tried in
#: turn: the narrowest band whose spheres take positive shares centred on the width (`_Bearings`)
SPAN_RATIO, NOTCH_RATIO = 4.0, 0.5
BEARING_HALF_WIDTHS = (2.5, 3.0, 3.5, 4.0)
#: the test's records per first flexural period of the beam (the CMOD servo's update; the load point's stop is
#: judged on one period's mean load)
RECORDS_PER_PERIOD = 50


@dataclass(frozen=True, eq=False)
class NotchedBeam:
    """Geometry and sphere sets of a notched three-point bending beam (axis x, depth z, mid-span at x = 0)."""

    depth: float
    width: float
    span: float
    length: float
    notch_depth: float
    notch_width: float
    supports: np.ndarray
    load: np.ndarray
    mouth_left: np.ndarray
    mouth_right: np.ndarray

    @property
    def ligament_area(self) -> float:
        return self.width * (self.depth - self.notch_depth)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return (np.array([-0.5 * self.length, 0.0, 0.0]), np.array([0.5 * self.length, self.width, self.depth]))


def beam_packing(depth: float, width: float, radius: float, spread: float, seed: int = 1):
    """(x, r, lo, hi) of a notched beam's spheres: a dense packing of the prism (`pack_region`) without the
    spheres that reach into the notch."""
    from femdem.dem.packing import pack_region
    from femdem.dem.regions import Box

    if depth <= 0 or width <= 0:
        raise InputError(f"notched beam: depth {depth:g} m, width {width:g} m: must be > 0")
    span = SPAN_RATIO * depth
    length = span + 0.5 * depth
    lo, hi = np.array([-0.5 * length, 0.0, 0.0]), np.array([0.5 * length, width, depth])
    pk = pack_region(Box(tuple(lo), tuple(hi)), radius, spread, seed=seed)
    x, r = pk.particle_x, pk.particle_radius
    keep = ~((np.abs(x[:, 0]) < notch_half_width(r) + r) & (x[:, 2] < NOTCH_RATIO * depth))
    return x[keep], r[keep], lo, hi


def notch_half_width(r: np.ndarray) -> float:
    """Half the notch's width: one largest diameter, so that no link (gamma <= 2) spans the cut."""
    return float(r.max())


def make_beam(x: np.ndarray, r: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> NotchedBeam:
    """The sphere sets of the beam packed in [lo, hi] (`beam_packing`)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    depth, width, length = float(hi[2] - lo[2]), float(hi[1] - lo[1]), float(hi[0] - lo[0])
    span = SPAN_RATIO * depth
    rm = float(r.mean())
    z = x[:, 2]
    bottom = z <= z.min() + 1.1 * rm
    top = z >= z.max() - 1.1 * rm
    notch = NOTCH_RATIO * depth
    across = (depth - notch) / (2 * rm)
    if across < 4:
        raise InputError(f"notched beam: {across:.1f} spheres across the ligament ({1e3 * (depth - notch):.3g} mm "
                         f"against mean radius {1e3 * rm:.3g} mm): at least 4 are needed; use a deeper beam")
    for factor in BEARING_HALF_WIDTHS:      # the narrowest rows whose shares can be centred on the mid-width
        half = factor * rm
        supports = np.flatnonzero(bottom & (np.abs(np.abs(x[:, 0]) - 0.5 * span) <= half))
        load = np.flatnonzero(top & (np.abs(x[:, 0]) <= half))
        rows = (load, supports[x[supports, 0] < 0], supports[x[supports, 0] > 0])
        if all(_centrable(x[row, 1] - 0.5 * width) for row in rows):
            break
    else:
        raise InputError(f"notched beam: its bearing rows (within {BEARING_HALF_WIDTHS[-1]:g} mean radii of the "
                         "supports and mid-span) cannot carry a load centred on its width: use a wider beam")
    w = notch_half_width(r)
    mouth_left = np.flatnonzero(bottom & (x[:, 0] < 0) & (x[:, 0] > -w - 4 * rm))
    mouth_right = np.flatnonzero(bottom & (x[:, 0] > 0) & (x[:, 0] < w + 4 * rm))
    if min(len(mouth_left), len(mouth_right)) < 2:
        raise InputError("notched beam: fewer than 2 spheres beside the notch's mouth to measure its opening")
    return NotchedBeam(depth=depth, width=width, span=span, length=length, notch_depth=notch, notch_width=2 * w,
                       supports=supports, load=load, mouth_left=mouth_left, mouth_right=mouth_right)


def _centrable(dy: np.ndarray) -> bool:
    """Whether a row of spheres at offsets dy from the mid-width can take positive shares centred on it."""
    from femdem.materials.triaxial import centred_shares

    if len(dy) < 2 or dy.min() >= 0 or dy.max() <= 0:
        return False
    try:
        centred_shares(dy[:, None], np.ones(len(dy)))
    except InputError:
        return False
    return True


def beam_mode(model: DEMModel, beam: NotchedBeam, bearings: "_Bearings | None" = None
              ) -> tuple[np.ndarray, float, float]:
    """Static elastic response of the beam to the test's loading (`_Bearings`: the plate's load and the supports'
    reactions as forces, a free body), scaled to a unit deflection: (u (n, 6), the load per unit deflection
    [N/m], dCMOD/d delta [-]). Six pins (x, y, z of a left support sphere, y, z of a right one, z of a second left
    one off their line) hold the rigid motions; the forces are balanced, so they carry none."""
    K = network_stiffness(model)
    bearings = _Bearings(model, beam) if bearings is None else bearings
    f = np.zeros((model.n_particles, 3))
    bearings.forces(f, 1.0)
    load = np.zeros((model.n_particles, 6))
    load[:, :3] = f
    a, b = bearings.left[0], bearings.right[0]
    y = model.particle_x0[:, 1]
    c = bearings.left[np.argmax(np.abs(y[bearings.left] - y[a]))]
    fixed = np.array([6 * a, 6 * a + 1, 6 * a + 2, 6 * b + 1, 6 * b + 2, 6 * c + 2])
    u = solve_network(K, fixed, np.zeros(len(fixed)), model.particle_x0, load=load.ravel()).reshape(-1, 6)
    delta = bearings.deflection(u[:, 2])
    return u / delta, 1.0 / delta, cmod(u[:, :3], beam) / delta


def cmod(displacement: np.ndarray, beam: NotchedBeam) -> float:
    """Crack mouth opening: the mean x displacement of the mouth's right spheres minus the left's."""
    return float(displacement[beam.mouth_right, 0].mean() - displacement[beam.mouth_left, 0].mean())


@dataclass
class FractureResult:
    """Curves and figures of one notched-beam test (`bending_test`)."""

    deflection: np.ndarray
    load: np.ndarray
    cmod: np.ndarray
    peak_load: float
    work: float
    tail_work: float
    #: G_F [N/m]: the work of fracture over the ligament area, (W + W_tail) / A (RILEM TC-50)
    fracture_energy: float
    #: (W + W_tail + E_kin,0 - E_kin - E_el) / A [N/m]: the part of it the beam absorbed by the end (the rest is
    #: still stored in its links: residual stresses of slipped and damaged links)
    absorbed_energy: float
    ligament_area: float
    cmod_rate: float
    elastic_stiffness: float
    #: dCMOD / d delta of the elastic mode [-]
    cmod_ratio: float
    dt: float
    steps: int
    #: how the test ended: "load" (P below stop_fraction P_max after the peak) or "cmod" (max_cmod reached)
    stopped_by: str = "load"
    broken_links: int = 0
    #: the net tensile strength of the ligament at the peak, 1.5 P S / (b (d - a)^2) [Pa]
    flexural_strength: float = math.nan
    #: the kinetic and elastic energy left at the end, the kinetic energy of the start (the elastic mode's) and the
    #: work of the Cundall damping [J] (part of the absorbed energy: `fracture_energy`)
    kinetic_energy: float = 0.0
    elastic_energy: float = 0.0
    initial_kinetic_energy: float = 0.0
    damping_work: float = 0.0
    final_damage: np.ndarray = field(repr=False, default=None)
    #: the test's solver at its end (the cracked beam's state: links, damage, positions) and its bearings
    solver: DEMSolver = field(repr=False, default=None)
    bearings: "_Bearings" = field(repr=False, default=None)


class _DampingWork:
    """The work of Cundall's local damping over the test: the solver's own books
    (`femdem.dem.simulation.DEMSolver.damping_work`, each dof's d |F| sign(v_old) (v_old + v_new) / 2 dt),
    counted from the test's start."""

    def __init__(self, solver: DEMSolver):
        self.solver = solver
        self._start = solver.damping_work()

    @property
    def work(self) -> float:
        return self.solver.damping_work() - self._start

    def run(self, n: int) -> None:
        self.solver.run(n)


class _Crosshead:
    """The load-point servo of `bending_test`'s "deflection" control, called after every step: a crosshead moving
    by `advance` [m] a step pulls the plate through a spring of stiffness `stiffness` [N/m] on the load's
    work-conjugate deflection, P = max(0, K (delta* - delta)) (it can only push); `work` is the spring's work on
    the beam, P held over each step."""

    def __init__(self, bearings: "_Bearings", z0: np.ndarray, advance: float, stiffness: float):
        self.bearings, self.z0, self.advance, self.stiffness = bearings, z0, advance, stiffness
        self.at = self.delta = self.load = self.work = 0.0

    def __call__(self, solver: DEMSolver) -> bool:
        delta = self.bearings.deflection(solver.state.particle_x[:, 2] - self.z0)
        self.work += self.load * (delta - self.delta)
        self.delta = delta
        self.at += self.advance
        self.load = max(0.0, self.stiffness * (self.at - delta))
        self.bearings.apply(solver, self.load)
        return False


class _Bearings:
    """The load P on the bearings: down on the plate's spheres, up on the supports' rows, each row's share such
    that the forces have no resultant and no moment (a free body: no bearing clamps the cracked halves, whose
    rotation a row held in z would resist). Within a row the spheres' shares are centred on the beam's mid-width
    (`triaxial.centred_shares`), so that the load does not twist the beam either."""

    def __init__(self, model: DEMModel, beam: NotchedBeam):
        from femdem.materials.triaxial import centred_shares

        x = model.particle_x0
        self.beam = beam
        self.left = beam.supports[x[beam.supports, 0] < 0]
        self.right = beam.supports[x[beam.supports, 0] > 0]
        mid = 0.5 * beam.width
        self.sets = [beam.load, self.left, self.right]
        self.shares = [centred_shares((x[s, 1] - mid)[:, None], np.ones(len(s))) for s in self.sets]
        xp, xl, xr = (float(w @ x[s, 0]) for s, w in zip(self.sets, self.shares))
        self.share_left = (xr - xp) / (xr - xl)            # R_L + R_R = P, R_L x_L + R_R x_R = P x_p
        self.share_right = 1.0 - self.share_left

    def apply(self, solver: DEMSolver, load: float) -> None:
        self.forces(solver.external_force, load)

    def forces(self, f: np.ndarray, load: float) -> None:
        """Write the bearings' z forces for the load P [N] into f (n, 3)."""
        for s, w, part in zip(self.sets, self.shares, (-1.0, self.share_left, self.share_right)):
            f[s, 2] = part * load * w

    def deflection(self, z: np.ndarray) -> float:
        """The plate's descent relative to the supports (the shares' means: the work-conjugate of P)."""
        zp, zl, zr = (float(w @ z[s]) for s, w in zip(self.sets, self.shares))
        return self.share_left * zl + self.share_right * zr - zp


def bending_test(model: DEMModel, beam: NotchedBeam, *, cmod_rate: float, damping: float = 0.4,
                 dt_safety: float = 0.8, stop_fraction: float = 0.02, max_cmod: float, servo_stiffness: float = 4.0,
                 tail_power: float = 1.0, control: str = "auto",
                 progress=None, max_steps: int = 5_000_000) -> FractureResult:
    """Three-point bending of the notched beam (module docstring): the load P on free bearings (`_Bearings`),
    servo-controlled so that the CMOD follows its programme, until P has dropped below `stop_fraction` of its
    peak (after the peak, at twice its CMOD) or the CMOD reaches `max_cmod` [m].

    Programme: the CMOD opens at `cmod_rate` [m/s] up to twice its value at the peak, then at a rate that grows
    with it, cmod_rate (c / (2 c_peak))^`tail_power`: the tail, where the crack's faces only separate, in a time
    that grows with log c instead of c (a power 2 would open it in finite time, faster than the halves follow).
    Servo (a lab's closed loop): every record P = K_s (c* - c), a stiff spring between the programme c* and the
    CMOD, K_s = `servo_stiffness` times the beam's elastic load per unit CMOD; the records are 1/50 of the beam's
    first flexural period (from its elastic stiffness and half its mass) apart, so that the loop's delay is short
    against what it controls. A CMOD ahead of its programme lowers P: the softening branch is followed as long as
    it is less steep than K_s. The test starts on the elastic mode at the rate the spring in series lets the CMOD
    open (cmod_rate K_s / (K_s + K_c)), so it is steady from the first step.

    `control` = "auto" (default): "deflection" where the moment transfer is bounded or off, else "cmod"
    (`default_control`). "deflection": the load point instead (RILEM TC-50's own control), through the same kind
    of spring between a crosshead moving at its programme and the load's work-conjugate deflection delta
    (`_Bearings`, `_Crosshead`),
    P = K_s k_el (delta* - delta) with K_s = `servo_stiffness` times the beam's elastic load per unit deflection,
    set at every step. The spring acts where it measures (the CMOD servo's sensor is at the mouth, its force at the
    plate and the supports: a feedback across the beam that can feed its vibrations), so the loop is a passive
    spring that only the crosshead feeds; the crosshead moves at cmod_rate / (dCMOD / d delta), the CMOD's elastic
    rate. The softening is followed while its P-delta slope is less steep than the spring's; past that the crack
    runs dynamically and the damping takes what it releases, all within the work. The crosshead keeps its rate to
    the end (a rate that grows, as the CMOD programme's tail, would load the halves with their own inertia); the
    test stops when the mean load over the last flexural period is below `stop_fraction` P_max (a trough of the
    halves' vibration does not stop it) or at `max_cmod`, the hinge's tail W_tail = P_end delta_end from that
    period's mean load in either case.

    G_F (`FractureResult.fracture_energy`) is the work of fracture over the ligament area (module docstring), the
    damping's work and the energy left at the end booked beside it."""
    if control not in CONTROLS:
        raise InputError(f"control = {control!r}: must be 'auto', 'cmod' or 'deflection'")
    if control == "auto":
        control = default_control(model.params)
    if not cmod_rate > 0:
        raise InputError(f"cmod_rate = {cmod_rate:g} m/s: must be > 0")
    if not max_cmod > 0:
        raise InputError(f"max_cmod = {max_cmod:g} m: must be > 0")
    solver = DEMSolver(model, damping=damping, dt_safety=dt_safety)
    s = solver.state
    bearings = _Bearings(model, beam)
    u_mode, k_el, ratio = beam_mode(model, beam, bearings)
    if not ratio > 0:
        raise SimulationError(f"notched beam: the elastic mode opens the crack mouth by {ratio:g} per unit deflection")
    k_c = k_el / ratio                                   # load per unit CMOD, elastic [N/m]
    by_deflection = control == "deflection"
    # the servo's spring in series with the beam: in the elastic range the controlled opening moves at its rate
    # K_s / (K_s + K_beam), the rate the test starts at (the mode is per unit downward deflection): steady from the
    # first step
    rate0 = cmod_rate / ratio if by_deflection else cmod_rate          # the programme's rate, delta or CMOD [m/s]
    start = cmod_rate * servo_stiffness / (servo_stiffness + 1.0) / ratio
    mass = model.particle_mass[:, None]
    v0 = start * u_mode[:, :3]
    s.particle_v[:] = v0 - (mass * v0).sum(axis=0) / mass.sum()      # no rigid drift of the free body
    s.particle_omega[:] = start * u_mode[:, 3:]
    kinetic0 = solver.kinetic_energy()
    dt = solver.dt
    period = 2.0 * math.pi * math.sqrt(0.5 * float(model.particle_mass.sum()) / k_el)
    every = max(1, int(period / dt / RECORDS_PER_PERIOD))
    x0 = s.particle_x.copy()
    z0 = x0[:, 2].copy()
    load = 0.0
    deflections, loads, cmods = [0.0], [0.0], [0.0]
    work, delta_prev, target = 0.0, 0.0, 0.0
    peak, peak_at, step = 0.0, 0, 0
    stopped = "cmod"
    books = _DampingWork(solver)
    crosshead = _Crosshead(bearings, z0, rate0 * dt, servo_stiffness * k_el)
    while step < max_steps:
        if by_deflection:              # the crosshead sets the load after every step
            solver.run(every, callback=crosshead)
        else:
            bearings.apply(solver, load)
            books.run(every)
        step += every
        disp = s.particle_x - x0
        delta = bearings.deflection(disp[:, 2])
        c = cmod(disp, beam)
        if by_deflection:
            work, load = crosshead.work, crosshead.load
        else:
            work += load * (delta - delta_prev)              # P constant over the record: its exact work
        delta_prev = delta
        deflections.append(delta)
        loads.append(load)
        cmods.append(c)
        if progress is not None:
            progress.advance(every, sim=f"cmod={1e6 * c:.1f}um")
        if load > peak:
            peak, peak_at = load, len(loads) - 1
        if by_deflection:
            past = peak > 0 and delta > 2 * deflections[peak_at]
            if past and np.mean(loads[-RECORDS_PER_PERIOD:]) < stop_fraction * peak:
                stopped = "load"
                break
        else:
            past = peak > 0 and c > 2 * cmods[peak_at]
            if past and load < stop_fraction * peak:
                stopped = "load"
                break
        if c >= max_cmod:
            break
        if not by_deflection:
            grow = (target / (2 * cmods[peak_at])) ** tail_power if past and len(loads) - 1 > peak_at else 1.0
            target += rate0 * max(grow, 1.0) * every * dt
            load = max(0.0, servo_stiffness * k_c * (target - c))
    d, P, w = np.array(deflections), np.array(loads), np.array(cmods)
    if by_deflection:              # the hinge's P ~ 1 / delta^2 beyond the end, from the last period's mean load
        tail = max(0.0, float(np.mean(P[-RECORDS_PER_PERIOD:])) * float(d[-1]))
    else:
        tail = max(0.0, float(P[-1] * d[-1])) if stopped == "load" else 0.0
    area = beam.ligament_area
    lig = beam.depth - beam.notch_depth
    kinetic, elastic = solver.kinetic_energy(), solver.elastic_energy()
    absorbed = work + tail + kinetic0 - kinetic - elastic
    return FractureResult(deflection=d, load=P, cmod=w, peak_load=peak, work=work, tail_work=tail,
                          fracture_energy=(work + tail) / area, absorbed_energy=absorbed / area,
                          ligament_area=area, cmod_rate=cmod_rate, elastic_stiffness=k_el, cmod_ratio=ratio, dt=dt,
                          steps=step, stopped_by=stopped, broken_links=int(np.count_nonzero(s.link_state)),
                          flexural_strength=1.5 * peak * beam.span / (beam.width * lig**2),
                          kinetic_energy=kinetic, elastic_energy=elastic, damping_work=books.work,
                          initial_kinetic_energy=kinetic0,
                          final_damage=solver.link_damage(), solver=solver, bearings=bearings)


#: the bending test's controls: the crack mouth opening, the load point, or the one the law allows
CONTROLS = ("auto", "cmod", "deflection")


def default_control(params) -> str:
    """The control of `bending_test`'s "auto": the load point ("deflection") where the moment transfer is bounded
    (``moment_limit``) or off (beta_r = 0); else the CMOD, because a beam whose links carry an elastic moment to
    rupture still carries a quarter of its peak load when cracked through (docs/fracture.md), so that the load-point
    test never ends, while the CMOD test stops where the load first falls to `stop_fraction`."""
    return "deflection" if params.moment_limit or params.rolling_stiffness <= 0 else "cmod"


def notched_beam_test(depth, width, params, density, *, radius, spread, seed=1, **kwargs):
    """Pack a notched beam (`fracture.beam_packing`), build its model for `params` and run `fracture.bending_test`;
    returns (the test's `FractureResult`, a summary dict of its figures)."""
    from femdem.dem.model import build_model, de_density
    from femdem.dem.surface import box_inside, free_surface_spheres

    x, r, lo, hi = beam_packing(depth, width, radius, spread, seed)
    beam = make_beam(x, r, lo, hi)
    surface = free_surface_spheres(x, r, box_inside(lo, hi)) if params.surface_factor != 1.0 else None
    model = build_model(x, r, params, density=de_density(density, r, float(np.prod(hi - lo))), surface=surface)
    res = bending_test(model, beam, **kwargs)
    peak = int(np.argmax(res.load))
    info = {"depth": depth, "width": width, "span": beam.span, "n_particles": model.n_particles,
            "peak_load": res.peak_load, "flexural_strength": res.flexural_strength,
            "fracture_energy": res.fracture_energy, "absorbed_energy": res.absorbed_energy, "work": res.work,
            "tail_work": res.tail_work, "damping_work": res.damping_work, "elastic_energy": res.elastic_energy,
            "initial_kinetic_energy": res.initial_kinetic_energy,
            "cmod_at_peak": float(res.cmod[peak]), "final_cmod": float(res.cmod[-1]), "stopped_by": res.stopped_by,
            "cmod_rate": res.cmod_rate, "steps": res.steps, "dt": res.dt, "broken_links": res.broken_links,
            "kinetic_energy": res.kinetic_energy}
    return res, info
