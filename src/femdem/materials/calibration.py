"""Identification of the DEM micro parameters from macroscopic E, nu, f_t, f_c by simulated tests.

Order (Hentz 2004; Šmilauer's CPM procedure, physics-notes §1.5):

1. **Elastic.** nu depends on alpha = K_s/K_n alone and E is proportional to E_DE at fixed alpha (and packing,
   gamma). Each trial is one linear static solve of the link network (`virtual_tests.elastic_static`); alpha is
   found by Brent's method on nu(alpha) - nu*, then E_DE = E* E_DE,trial / E(alpha).
2. **Strengths.** With phi_i, phi_c and zeta fixed, f_t = t a(q) and f_c = t b(q) with q = C_0/t: the ratio
   f_c/f_t depends on q alone and both strengths scale with t. A secant iteration on log q matches f_c/f_t;
   each iterate rescales t to match f_t. Each trial is one quasi-static tension and one compression test
   (`virtual_tests.uniaxial_test`) with the same protocol as ``femdem study uniaxial``.
3. **Check.** The final parameters are run once more; the achieved values are returned beside the targets.
4. **Friction (optional, ``calibrate --friction-angle auto``).** The uniaxial tests leave phi_i free (steps 1-3
   hold it), yet it sets how much stronger the concrete is when its lateral expansion is resisted
   (`femdem study triaxial`). `calibrate_friction` identifies it on one more material test, equal biaxial
   compression (Kupfer, Hilsdorf & Ruesch 1969; `femdem.materials.triaxial.biaxial_test`): Brent's method on
   phi_i of f_c2c / f_c - target, each trial a full calibration of steps 1-3 at that phi_i.

If a target ratio f_c/f_t is beyond what the law reaches on this packing (b/a saturates when C_0 no longer
limits the links), the calibration says so, with the largest ratio found, instead of returning parameters that
miss the target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq

from femdem.dem.laws.hentz import HentzParams
from femdem.dem.model import DEMModel, with_params
from femdem.errors import InputError
from femdem.materials.concrete import Concrete
from femdem.materials.virtual_tests import Specimen, elastic_static, make_specimen, uniaxial_test

TENSION_RATE = 0.1       # [1/s] default quasi-static strain rates of the uniaxial protocol
COMPRESSION_RATE = 1.0


@dataclass
class CalibrationResult:
    params: HentzParams
    targets: Concrete
    achieved: dict
    history: list
    converged: bool
    #: the last iteration's (tension, compression) `virtual_tests.UniaxialResult`s: those of `params` when converged
    #: (else the parameters moved on after them)
    tests: tuple | None = None

    def table(self) -> list[tuple[str, float, float, float]]:
        """(name, target, achieved, relative error) rows."""
        t = self.targets
        rows = [("young_modulus", t.young), ("poisson_ratio", t.poisson), ("tensile_strength", t.tensile_strength),
                ("compressive_strength", t.compressive_strength)]
        return [(k, v, self.achieved[k], self.achieved[k] / v - 1.0) for k, v in rows]


def calibrate_elastic(model: DEMModel, spec: Specimen, young: float, poisson: float,
                      log=print, modulus: str = "platens") -> tuple[float, float]:
    """(E_DE, alpha) giving the target E and nu on this packing (static solves).

    E_DE is returned for the model's own E_DE scale: E is proportional to E_DE at fixed alpha.
    """
    p0 = model.params
    cache = {}

    def nu_of(alpha):
        if alpha not in cache:
            m = with_params(model, replace(p0, stiffness_ratio=alpha))
            cache[alpha] = elastic_static(m, spec, modulus)
        return cache[alpha][1]

    lo, hi = 0.0, 1.0
    nu_lo, nu_hi = nu_of(lo), nu_of(hi)
    if not nu_hi <= poisson <= nu_lo:
        raise InputError(f"--poisson = {poisson:g}: this packing and gamma give nu in [{nu_hi:.3f}, {nu_lo:.3f}] "
                         f"for alpha = K_s/K_n in [0, 1]")
    alpha = brentq(lambda a: nu_of(a) - poisson, lo, hi, xtol=1e-4, rtol=1e-6)
    young_trial, _ = cache[alpha] if alpha in cache else elastic_static(
        with_params(model, replace(p0, stiffness_ratio=alpha)), spec, modulus)
    young_de = p0.young_de * young / young_trial
    log(f"elastic: alpha = {alpha:.4f}, E_DE = {young_de:.4g} Pa ({len(cache)} static solves)")
    return young_de, alpha


def specimen_surface(x: np.ndarray, r: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The free-surface layer of a prismatic specimen along z: its lateral faces (the platens' layers are held)."""
    from femdem.dem.surface import box_inside, free_surface_spheres

    far = 1e3 * float(np.max(np.asarray(hi) - np.asarray(lo)))
    return free_surface_spheres(x, r, box_inside([lo[0], lo[1], lo[2] - far], [hi[0], hi[1], hi[2] + far]))


def surface_factor_for_size_independence(params, x, r, lo, hi, *, seed: int = 1, log=print,
                                         bracket=(1.0, 8.0), modulus: str = "platens") -> tuple[float, dict]:
    """c (`HentzParams.surface_factor`) with which the static modulus of the specimen (x, r in [lo, hi]) equals that
    of a prism packed alike with half its width and depth (the same radii, height and `seed`): the one condition
    that the network's modulus does not depend on how many spheres a member has across (`femdem.dem.surface`).
    Returns (c, {"young_full", "young_half", "spheres_half"} at c)."""
    from femdem.dem.model import build_model
    from femdem.dem.packing import pack_region, radius_parameters
    from femdem.dem.regions import Box

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    size = hi - lo
    half_hi = lo + np.array([size[0] / 2, size[1] / 2, size[2]])
    pk = pack_region(Box(lo, half_hi), *radius_parameters(r), seed=seed)
    xh, rh = pk.particle_x, pk.particle_radius
    cases = [(x, r, lo, hi), (xh, rh, lo, half_hi)]
    models = [build_model(xi, ri, params, density=1.0, surface=specimen_surface(xi, ri, l, h))
              for xi, ri, l, h in cases]
    specs = [make_specimen(xi, ri, l, h) for xi, ri, l, h in cases]

    def moduli(c):
        p = replace(params, surface_factor=float(c))
        e = [elastic_static(with_params(m, p), s, modulus)[0] for m, s in zip(models, specs)]
        log(f"surface factor {c:.4g}: E = {e[0]:.4g} Pa ({len(x)} spheres), {e[1]:.4g} Pa "
            f"(half width, {len(xh)} spheres)")
        return e

    c, (e_full, e_half) = _surface_root(moduli, bracket, lambda b, e: (
        f"surface factor: the half-width prism stays softer up to c = {b:g} (E {e[1]:.4g} against "
        f"{e[0]:.4g} Pa); the packing's surface layer is not what femdem.dem.surface assumes"))
    return c, {"young_full": e_full, "young_half": e_half, "spheres_half": len(xh)}


def _surface_root(pair, bracket, too_soft) -> tuple[float, tuple]:
    """(c, pair(c)) for the c of `bracket` where pair(c) = (a, b) has b / a = 1 (b / a rising with c; each c
    evaluated once): the bracket's low end if b / a is already >= 1 there; `too_soft(c_high, pair(c_high))` is the
    error's text if it stays below 1 up to the high end."""
    seen = {}

    def value(c):
        if c not in seen:
            seen[c] = pair(c)
        return seen[c]

    def gap(c):
        a, b = value(c)
        return b / a - 1.0

    lo, hi = bracket
    if gap(lo) >= 0.0:
        return float(lo), value(lo)
    if gap(hi) <= 0.0:
        raise InputError(too_soft(hi, value(hi)))
    c = float(brentq(gap, lo, hi, xtol=1e-3, rtol=1e-4))
    return c, value(c)


def surface_factor_for_flexure(params, x, r, lo, hi, *, log=print, bracket=(1.0, 8.0),
                               modulus: str = "gauge") -> tuple[float, dict]:
    """c (`HentzParams.surface_factor`) with which the specimen (x, r in [lo, hi]) bends at its axial modulus:
    its static flexural modulus under platens rotated in pure bending equals its static E, both read as `modulus`
    says (`virtual_tests.flexural_modulus`, `elastic_static`). A homogeneous section has E_f = E; the missing band
    outside the first layer's centres lowers E_f more than E (the outer fibres carry bending), the layer's c-times
    links raise both. It fixes the stiffness where bending puts it, the faces, where the size-independence
    condition (`surface_factor_for_size_independence`) fixes the section's sum (docs/bending.md).
    Returns (c, {"young", "flexural_young"} at c)."""
    from femdem.dem.model import build_model
    from femdem.materials.virtual_tests import flexural_modulus, network_stiffness

    model = build_model(x, r, params, density=1.0, surface=specimen_surface(x, r, lo, hi))
    spec = make_specimen(x, r, lo, hi)

    def moduli(c):
        m = with_params(model, replace(params, surface_factor=float(c)))
        e = (elastic_static(m, spec, modulus)[0], flexural_modulus(m, spec, lo, hi, modulus,
                                                                   stiffness=network_stiffness(m)))
        log(f"surface factor {c:.4g}: E = {e[0]:.4g} Pa, flexural E = {e[1]:.4g} Pa ({modulus})")
        return e

    c, (young, flexural) = _surface_root(moduli, bracket, lambda b, e: (
        f"surface factor: the specimen still bends softer than it stretches at c = {b:g} (flexural E "
        f"{e[1]:.4g} against {e[0]:.4g} Pa); the packing's surface layer is not what femdem.dem.surface assumes"))
    return c, {"young": young, "flexural_young": flexural}


#: Cundall damping of the calibration's tests (the default): it keeps them quasi-static, and it carries part of
#: the compressive strength (undamped at the same rate the default specimen gives 0.87 f_c: docs/rate.md), which
#: an impact run (damping 0) does not have; ``calibrate --damping 0`` identifies C_0 without it
CALIBRATION_DAMPING = 0.4


def run_pair(model: DEMModel, spec: Specimen, *, tension_rate=TENSION_RATE, compression_rate=COMPRESSION_RATE,
             stop_drop: float = 0.8, progress=None, damping: float = CALIBRATION_DAMPING):
    """One tension and one compression test; returns (tension result, compression result)."""
    ten = uniaxial_test(model, spec, "tension", strain_rate=tension_rate, stop_drop=stop_drop, progress=progress,
                        damping=damping)
    com = uniaxial_test(model, spec, "compression", strain_rate=compression_rate, stop_drop=stop_drop,
                        progress=progress, damping=damping)
    return ten, com


def calibrate(model: DEMModel, spec: Specimen, targets: Concrete, *, tol: float = 0.02, max_iter: int = 8,
              log=print, progress=None, modulus: str = "platens", start: tuple | None = None,
              damping: float = CALIBRATION_DAMPING) -> CalibrationResult:
    """Identify E_DE, alpha, t and C_0 on `model`'s packing (phi_i, phi_c, zeta, gamma kept from model.params);
    E as `modulus` measures it (`virtual_tests.MODULI`); `start`: (t, C_0/t) to begin the strengths from;
    `damping`: the tests' Cundall damping (`CALIBRATION_DAMPING`)."""
    young_de, alpha = calibrate_elastic(model, spec, targets.young, targets.poisson, log=log, modulus=modulus)
    p = replace(model.params, young_de=young_de, stiffness_ratio=alpha)
    ratio_target = targets.compressive_strength / targets.tensile_strength
    # start from strengths proportional to the targets; q = C0/t starts at the target ratio
    q = ratio_target / 4.0
    t = 0.7 * targets.tensile_strength
    if start is not None:
        t, q = start
    history = []
    best_ratio = 0.0
    converged = False
    for it in range(max_iter):
        p = replace(p, tensile_strength=t, cohesion=q * t)
        ten, com = run_pair(with_params(model, p), spec, progress=progress, damping=damping)
        ratio = com.strength / ten.strength
        best_ratio = max(best_ratio, ratio)
        history.append({"iteration": it, "t": t, "q": q, "f_t": ten.strength, "f_c": com.strength, "ratio": ratio})
        log(f"strength iteration {it}: t = {t:.4g} Pa, C0/t = {q:.4g} -> f_t = {ten.strength:.4g} Pa, "
            f"f_c = {com.strength:.4g} Pa, f_c/f_t = {ratio:.3f} (target {ratio_target:.3f})")
        err_t = ten.strength / targets.tensile_strength - 1.0
        err_c = com.strength / targets.compressive_strength - 1.0
        young_test = com.young_modulus_gauge if modulus == "gauge" else com.young_modulus
        err_e = young_test / targets.young - 1.0
        err_nu = com.poisson_ratio / targets.poisson - 1.0
        log(f"  E = {young_test:.4g} Pa ({100 * err_e:+.2f} %), nu = {com.poisson_ratio:.4f} "
            f"({100 * err_nu:+.2f} %)")
        if abs(err_t) < tol and abs(err_c) < tol and abs(err_e) < tol and abs(err_nu) < tol:
            converged = True
            break
        if abs(err_e) >= tol or abs(err_nu) >= tol:
            # the quasi-static test measures slightly other elastic values than the static solve (finite strain
            # rate, measurement window): shift the static targets by the observed offsets and solve again
            e_static, nu_static = elastic_static(with_params(model, p), spec, modulus)
            young_aim = targets.young * e_static / young_test
            nu_aim = targets.poisson - (com.poisson_ratio - nu_static)
            young_de, alpha = calibrate_elastic(with_params(model, p), spec, young_aim, nu_aim, log=log,
                                                modulus=modulus)
            p = replace(p, young_de=young_de, stiffness_ratio=alpha)
        # f_t scales with t at fixed q
        t_new = t * targets.tensile_strength / ten.strength
        if len(history) >= 2 and abs(math.log(history[-1]["ratio"]) - math.log(history[-2]["ratio"])) > 1e-3:
            h1, h0 = history[-1], history[-2]
            slope = (math.log(h1["ratio"]) - math.log(h0["ratio"])) / (math.log(h1["q"]) - math.log(h0["q"]))
            slope = max(slope, 0.05)
        else:
            slope = 0.7   # d ln(f_c/f_t) / d ln(C0/t) measured on the default specimen with beta_r = 0.2
        q_new = q * math.exp(math.log(ratio_target / ratio) / slope)
        q_new = min(max(q_new, q / 8.0), q * 8.0)
        if q_new > 1e4:
            raise InputError(f"--compressive-strength = {targets.compressive_strength:g}: f_c/f_t = {ratio_target:.2f} "
                             f"is beyond this law on this packing (largest ratio reached {best_ratio:.2f}, with "
                             f"C0/t = {q:.3g}); raise the friction angle or use rolling resistance")
        t, q = t_new, q_new
    achieved = {"young_modulus": young_test, "poisson_ratio": com.poisson_ratio,
                "tensile_strength": ten.strength, "compressive_strength": com.strength}
    return CalibrationResult(params=p, targets=targets, achieved=achieved, history=history, converged=converged,
                             tests=(ten, com))


def _trial_calibration(model: DEMModel, spec: Specimen, targets: Concrete, last: list, change: dict,
                       **kwargs) -> CalibrationResult:
    """One trial of a search over a parameter the uniaxial tests leave free (phi_i, zeta): a full `calibrate` with
    `change` applied to the model's parameters, from the last trial's t and C_0/t (`last`, appended to)."""
    start = None
    if last:
        p = last[-1].params
        start = (p.tensile_strength, p.cohesion / p.tensile_strength)
    res = calibrate(with_params(model, replace(model.params, **change)), spec, targets, start=start, **kwargs)
    last.append(res)
    return res


#: the fib Model Code 2010's equal biaxial compressive strength f_c2c = (1.2 - f_cm / 1000) f_cm (f_cm in MPa) [R],
#: the fit of Kupfer, Hilsdorf & Ruesch (1969)'s tests (1.16 f_c for an ordinary concrete)
def mc2010_biaxial_strength(fcm: float) -> float:
    return (1.2 - fcm / 1e9) * fcm


def calibrate_friction(model: DEMModel, spec: Specimen, targets: Concrete, biaxial_strength: float, lo, hi, *,
                       bracket=(0.0, 30.0), tol: float = 0.015, max_iter: int = 8, log=print, progress=None,
                       modulus: str = "platens",
                       damping: float = CALIBRATION_DAMPING) -> tuple[CalibrationResult, dict]:
    """phi_i (and with it E_DE, alpha, t, C_0 by `calibrate`) such that the equal biaxial compressive strength of
    the calibrated specimen (the box [lo, hi]) over its uniaxial f_c is `biaxial_strength` / f_c (step 4 of the
    module docstring).

    Each trial phi_i is a full calibration at that phi_i (from the last trial's t and C_0/t) and one biaxial
    compression of the result: the ratio depends on phi_i and on the C_0/t that f_c then needs, so a trial
    without the recalibration misleads. Illinois regula falsi in the `bracket` [deg], to `tol` on the ratio.
    Returns the calibration at the chosen phi_i and {"friction_angle_deg", "biaxial_strength", "biaxial_ratio",
    "target_biaxial_strength", "trials": [(phi_deg, ratio), ...]}."""
    from femdem.materials.triaxial import biaxial_test, lateral_faces

    target = biaxial_strength / targets.compressive_strength
    faces = lateral_faces(model.particle_x0, model.particle_radius, lo, hi)
    seen: dict = {}
    last: list = []

    def trial(phi_deg: float) -> float:
        res = _trial_calibration(model, spec, targets, last, {"friction_angle": math.radians(phi_deg)}, log=log,
                                 progress=progress, modulus=modulus, damping=damping)
        fc = res.achieved["compressive_strength"]
        com_strain = res.history[-1]["f_c"] / res.params.young_de      # only to space the records
        bi = biaxial_test(with_params(model, res.params), spec, faces, strain_rate=COMPRESSION_RATE, stop_drop=0.8,
                          max_strain=0.03, expected_peak_strain=max(com_strain, 1e-3), progress=progress,
                          damping=damping)
        seen[float(phi_deg)] = (res, bi.strength / fc, bi.strength)
        log(f"friction phi_i = {phi_deg:.4g} deg: f_c2c / f_c = {bi.strength / fc:.4f} (target {target:.4f})")
        return bi.strength / fc - target

    a, b = bracket
    ga = trial(a)
    if ga >= 0:
        raise InputError(f"--biaxial-strength = {biaxial_strength:g}: f_c2c / f_c = {target:.3f} is below what the "
                         f"law reaches on this packing ({ga + target:.3f} at phi_i = {a:g} deg, more above); "
                         f"the closest is --friction-angle {a:g}")
    gb = trial(b)
    if gb <= 0:
        raise InputError(f"--biaxial-strength = {biaxial_strength:g}: f_c2c / f_c = {target:.3f} is above what "
                         f"phi_i <= {b:g} deg gives ({gb + target:.3f})")
    side = 0
    phi, gp = (a, ga) if abs(ga) < abs(gb) else (b, gb)
    for _ in range(max_iter):
        if abs(gp) <= tol * target:
            break
        phi = (a * gb - b * ga) / (gb - ga)
        gp = trial(phi)
        if gp < 0:
            a, ga = phi, gp
            gb = 0.5 * gb if side == -1 else gb
            side = -1
        else:
            b, gb = phi, gp
            ga = 0.5 * ga if side == 1 else ga
            side = 1
    # the trial nearest the target among those whose uniaxial calibration converged (a trial that did not mixes the
    # last iterate's parameters with the previous one's achieved values)
    pool = [k for k in seen if seen[k][0].converged] or list(seen)
    best = min(pool, key=lambda k: abs(seen[k][1] - target))
    res, ratio, strength = seen[best]
    info = {"friction_angle_deg": best, "biaxial_strength": strength, "biaxial_ratio": ratio,
            "target_biaxial_strength": biaxial_strength, "trials": sorted((k, v[1]) for k, v in seen.items())}
    return res, info


#: the notched beam of the fracture-energy calibration (`femdem.materials.fracture`): depth, width [m], the CMOD
#: rate [m/s] (under load-point control the crosshead's rate is the CMOD's elastic rate), the largest CMOD [m] and
#: the control (`fracture.default_control`: the load point for a bounded moment transfer; `femdem study
#: fracture`'s 50 mm beam); and with ``--quick`` (the tests)
FRACTURE_BEAM = {"depth": 0.05, "width": 0.025, "cmod_rate": 0.01, "max_cmod": 1.0e-3, "control": "auto"}
FRACTURE_BEAM_QUICK = {"depth": 0.04, "width": 0.016, "cmod_rate": 0.016, "max_cmod": 2.4e-4, "control": "auto"}
#: the softening zeta the fracture-energy search may use (the reachable G_F lies between these two's)
SOFTENING_RANGE = (1.0, 200.0)


def beam_fracture_test(beam: dict, params: HentzParams, density: float, *, radius: float, spread: float,
                       seed: int = 1, damping: float = CALIBRATION_DAMPING, progress=None) -> dict:
    """The figures of the notched-beam test `beam` (`FRACTURE_BEAM`'s keys) on the concrete `params`
    (`femdem.materials.fracture.notched_beam_test`)."""
    from femdem.materials import fracture

    _, info = fracture.notched_beam_test(beam["depth"], beam["width"], params, density, radius=radius, spread=spread,
                                         seed=seed, cmod_rate=beam["cmod_rate"], max_cmod=beam["max_cmod"],
                                         control=beam.get("control", "auto"), damping=damping, progress=progress)
    return info


def _next_softening(seen: dict, target: float, zeta: float, g: float) -> float:
    """The next trial zeta of `calibrate_fracture`: G_F ~ (1 + zeta)^s, so log G_F is taken linear in log(1 + zeta).
    Once trials lie on both sides of the target, the interpolation between the highest G_F below it and the lowest
    above it (the beam's scatter, ~5 %, makes G_F(zeta) not quite monotonic: a secant through the last two trials
    can step away); before, a secant step from the last trial with the slope of the last two (first 1.4), at most
    a factor 4 on 1 + zeta."""
    pts = [(math.log1p(z), math.log(v[1]["fracture_energy"])) for z, v in seen.items()]
    below = [p for p in pts if p[1] < math.log(target)]
    above = [p for p in pts if p[1] >= math.log(target)]
    if below and above:
        (x0, y0), (x1, y1) = max(below, key=lambda p: p[1]), min(above, key=lambda p: p[1])
        return math.expm1(x0 + (math.log(target) - y0) * (x1 - x0) / (y1 - y0))
    slope = 1.4
    if len(pts) >= 2:
        (x0, y0), (x1, y1) = sorted(pts)[-2:] if g < target else sorted(pts)[:2]
        if x1 != x0 and y1 > y0:
            slope = max(0.3, (y1 - y0) / (x1 - x0))
    step = max(-math.log(4.0), min(math.log(4.0), math.log(target / g) / slope))
    return math.expm1(math.log1p(zeta) + step)


def calibrate_fracture(model: DEMModel, spec: Specimen, targets: Concrete, fracture_energy: float, *,
                       radius: float, spread: float, seed: int = 1, tol: float = 0.08, max_iter: int = 6, log=print,
                       progress=None, modulus: str = "platens", damping: float = CALIBRATION_DAMPING,
                       beam: dict | None = None) -> tuple[CalibrationResult, dict]:
    """zeta (and with it E_DE, alpha, t, C_0 by `calibrate`) such that the notched beam `FRACTURE_BEAM`, packed
    with the specimen's sphere sizes (`radius`, `spread`, `seed`), has the fracture energy `fracture_energy`
    [N/m] (step 5 of the module docstring).

    Each trial zeta is a full calibration at that zeta (from the last trial's t and C_0/t: zeta moves f_t and
    f_c) and one beam test of the result (`femdem.materials.fracture.notched_beam_test`); the next trial is
    `_next_softening`'s, within `SOFTENING_RANGE`, to `tol` on G_F (8 %: the beam's scatter is ~5 %, the goal
    10 %). Returns the calibration at the chosen zeta and {"softening", "fracture_energy", "target_fracture_energy",
    "trials": [(zeta, G_F), ...], "beam": the beam test's figures}."""
    if not (fracture_energy > 0 and math.isfinite(fracture_energy)):
        raise InputError(f"--fracture-energy = {fracture_energy:g} N/m: must be > 0")
    beam = dict(FRACTURE_BEAM if beam is None else beam)
    seen: dict = {}
    last: list = []

    def trial(zeta: float) -> float:
        res = _trial_calibration(model, spec, targets, last, {"softening": zeta}, log=log, progress=progress,
                                 modulus=modulus, damping=damping)
        info = beam_fracture_test(beam, res.params, targets.density, radius=radius, spread=spread, seed=seed,
                                  damping=damping, progress=progress)
        seen[float(zeta)] = (res, info)
        log(f"softening zeta = {zeta:.4g}: G_F = {info['fracture_energy']:.4g} N/m (target {fracture_energy:.4g}; "
            f"peak load {info['peak_load']:.4g} N, {info['steps']} steps)")
        return info["fracture_energy"]

    lo, hi = SOFTENING_RANGE
    zeta = min(max(model.params.softening, lo), hi)
    g = trial(zeta)
    for _ in range(max_iter - 1):
        if abs(g / fracture_energy - 1.0) <= tol:
            break
        new = _next_softening(seen, fracture_energy, zeta, g)
        new = min(max(new, lo), hi)
        if new == zeta or new in seen:
            if lo < new < hi:
                break                     # the bracket has closed on a trial: its scatter is the tolerance
            above = g < fracture_energy
            z_end, (_, info) = (max if above else min)(seen.items(), key=lambda kv: kv[1][1]["fracture_energy"])
            raise InputError(f"--fracture-energy = {fracture_energy:g} N/m: {'above' if above else 'below'} what "
                             f"this law reaches on this packing's beam with f_t and f_c held (the "
                             f"{'most' if above else 'least'} {info['fracture_energy']:.4g} N/m, at zeta = "
                             f"{z_end:.4g}; trials up to zeta = {zeta:g}, the search's range {lo:g}-{hi:g})")
        zeta = new
        g = trial(zeta)
    pool = [k for k in seen if seen[k][0].converged] or list(seen)
    best = min(pool, key=lambda k: abs(math.log(seen[k][1]["fracture_energy"] / fracture_energy)))
    res, info = seen[best]
    return res, {"softening": best, "fracture_energy": info["fracture_energy"],
                 "target_fracture_energy": fracture_energy, "trials": sorted((k, v[1]["fracture_energy"])
                                                                             for k, v in seen.items()),
                 "beam": info}
