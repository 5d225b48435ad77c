"""``femdem calibrate``: identify the DEM micro parameters and write PARAMS.toml."""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace
from pathlib import Path


def main(argv: list[str]) -> int:
    """``femdem calibrate ARGV...`` from Python (a study's calibration): parse `argv` and run; the exit status."""
    import argparse

    parser = argparse.ArgumentParser(prog="femdem")
    register(parser.add_subparsers(dest="command"), lambda p: None)
    return run(parser.parse_args(["calibrate", *argv]))


def register(sub, add_common):
    p = sub.add_parser("calibrate", help="identify DEM micro parameters from macroscopic E, nu, f_t, f_c",
                       description="Identify E_DE, alpha = K_s/K_n, t and C_0 by simulated uniaxial tests on a "
                       "packing (elastic first, then strengths); print target vs achieved; write PARAMS.toml. "
                       "SI units (Pa).")
    p.add_argument("--young", type=float, required=True, metavar="E", help="Young's modulus [Pa]")
    p.add_argument("--poisson", type=float, required=True, metavar="NU", help="Poisson's ratio [-]")
    p.add_argument("--tensile-strength", type=float, required=True, metavar="FT", help="f_t [Pa]")
    p.add_argument("--compressive-strength", type=float, required=True, metavar="FC", help="f_c [Pa], positive")
    p.add_argument("--density", type=float, default=2400.0, help="concrete density [kg/m^3] (default 2400)")
    p.add_argument("--pack", default=None, help="specimen packing file, axis z (default: the uniaxial study's)")
    p.add_argument("--gamma", type=float, default=1.5, help="interaction range (default 1.5)")
    p.add_argument("--friction-angle", default="30", metavar="DEG|auto",
                   help="phi_i of intact links [deg] (default 30); 'auto' identifies it on an equal biaxial "
                   "compression test (the uniaxial tests leave it free, and it sets the strength under "
                   "confinement: femdem study triaxial)")
    p.add_argument("--biaxial-strength", type=float, default=None, metavar="FC2C",
                   help="with --friction-angle auto: the equal biaxial compressive strength [Pa, positive] to "
                   "match (default: fib MC2010's (1.2 - f_c/1000 MPa) f_c, ~1.16 f_c as Kupfer et al. 1969 "
                   "measured)")
    p.add_argument("--contact-friction-angle", type=float, default=30.0, help="phi_c [deg] (default 30)")
    p.add_argument("--softening", type=float, default=5.0, help="zeta, softening ductility (default 5; the start "
                   "of the search with --fracture-energy)")
    p.add_argument("--shear-softening", type=float, default=None, metavar="ZETA_S",
                   help="zeta_s, the shear branch's ductility (the cohesion is gone at a plastic slip zeta_s C_0 S_int "
                   "/ K_s); default: zeta_s = zeta")
    p.add_argument("--fracture-energy", nargs="?", const="mc2010", default=None, metavar="G_F",
                   help="identify zeta on a notched beam in three-point bending (femdem study fracture's 50 mm "
                   "beam) so that its fracture energy is G_F [N/m]; without a value the fib MC2010 estimate "
                   "73 f_c^0.18 (140 N/m at 38 MPa); each trial is a calibration and a beam test (minutes). "
                   "Without the option zeta stays at --softening")
    p.add_argument("--rolling-stiffness", type=float, default=0.2,
                   help="beta_r of the moment transfer of intact links, K_r = beta_r K_n R_a R_b (default 0.2; "
                   "0 frees the rotations, which saturates f_c/f_t near 8)")
    p.add_argument("--moment-limit", action="store_true",
                   help="bound the moment transfer by the bond section's bending strength with its normal force "
                        "(no moment at or past the tensile envelope; docs/dem-law.md)")
    p.add_argument("--surface-factor", default="1", metavar="C|auto|flexural",
                   help="c of the free-surface layer's links (femdem.dem.surface): 'auto' finds the c with which "
                   "the modulus does not depend on the specimen's size; 'flexural' the c with which the specimen "
                   "bends at its axial modulus, so that members with few spheres across (slabs, beams) bend at "
                   "the calibrated E (docs/bending.md); default 1 (off)")
    p.add_argument("--modulus", choices=("platens", "gauge"), default="platens",
                   help="how E is measured: 'platens' (the specimen's length change, default) or 'gauge' (the "
                   "axial strain of its middle, as an extensometer; the end zones at the platens do not enter)")
    p.add_argument("--damping", type=float, default=0.4,
                   help="Cundall damping of the calibration's uniaxial tests (default 0.4, the built-in set's); 0 "
                   "identifies the strengths an impact run (undamped) has: with 0.4 the damping carries about "
                   "13 %% of f_c (docs/rate.md)")
    p.add_argument("--rate-dependence", choices=("off", "mc2010", "mc2010-low"), default="off",
                   help="write this rate-dependent link strength into PARAMS.toml (docs/rate.md): the calibration "
                   "itself runs the rate-independent law, its tests standing for the static strengths; default off")
    p.add_argument("--report", action="store_true",
                   help="then test the calibrated concrete beyond uniaxial loading (triaxial compression at 0.1 "
                   "and 0.4 f_c, equal biaxial compression, undamped tension at 10 /s and compression at 100 /s; "
                   "~3 min on the default specimen), print it against Richart et al. 1928, the fib MC2010 "
                   "criterion and DIF, Kupfer et al. 1969, and write it into PARAMS.toml's [calibration] "
                   "(report_*)")
    p.add_argument("--quick", action="store_true", help="the small quick specimen (tests)")
    p.add_argument("--out", required=True, metavar="PARAMS.toml", help="output parameter file")
    add_common(p)
    p.set_defaults(handler=run)


def run(args) -> int:
    from femdem.dem.laws.hentz import HentzParams
    from femdem.dem.model import build_model, de_density
    from femdem.dem.packing import radius_parameters
    from femdem.errors import InputError
    from femdem.materials.calibration import (
        FRACTURE_BEAM,
        FRACTURE_BEAM_QUICK,
        calibrate,
        calibrate_fracture,
        calibrate_friction,
        mc2010_biaxial_strength,
        specimen_surface,
        surface_factor_for_flexure,
        surface_factor_for_size_independence,
    )
    from femdem.materials.concrete import Concrete
    from femdem.materials.criteria import mc2010_fracture_energy
    from femdem.materials.params_file import write_params
    from femdem.materials.specimen import default_specimen, load_specimen
    from femdem.materials.virtual_tests import make_specimen

    targets = Concrete(young=args.young, poisson=args.poisson, tensile_strength=args.tensile_strength,
                       compressive_strength=args.compressive_strength, density=args.density)
    out = Path(args.out)
    if out.is_dir():
        raise InputError(f"--out {out}: is a folder, expected a file name")
    if not out.parent.exists():
        raise InputError(f"--out {out}: folder {out.parent} does not exist")
    if args.gamma < 1.0:
        raise InputError(f"--gamma = {args.gamma:g}: must be >= 1")
    friction_auto = args.friction_angle == "auto"
    try:
        friction = 30.0 if friction_auto else float(args.friction_angle)
    except ValueError:
        raise InputError(f"--friction-angle = {args.friction_angle!r}: must be an angle in degrees or 'auto'") from None
    if not 0.0 <= friction < 90.0:
        raise InputError(f"--friction-angle = {args.friction_angle}: must be in [0, 90) degrees")
    if not 0.0 <= args.damping < 1.0:
        raise InputError(f"--damping = {args.damping:g}: must be in [0, 1)")
    biaxial = args.biaxial_strength
    if biaxial is not None and not friction_auto:
        raise InputError("--biaxial-strength: only with --friction-angle auto (it is what identifies phi_i)")
    if friction_auto:
        if biaxial is None:
            biaxial = mc2010_biaxial_strength(targets.compressive_strength)
        if not (targets.compressive_strength < biaxial < 2.0 * targets.compressive_strength):
            raise InputError(f"--biaxial-strength = {biaxial:g}: must lie between f_c and 2 f_c (concrete: "
                             "1.1-1.3 f_c)")
    fracture_energy = _fracture_energy(args.fracture_energy, targets.compressive_strength)
    if fracture_energy is not None and friction_auto:
        raise InputError("--fracture-energy with --friction-angle auto: one identification at a time (identify "
                         "phi_i first, then zeta with --friction-angle set to it)")
    if fracture_energy is not None and args.rolling_stiffness > 0 and not args.moment_limit:
        raise InputError("--fracture-energy: with the moment transfer elastic to rupture a notched beam cracked "
                         "through still carries a quarter of its peak load (docs/fracture.md), so its work is no "
                         "fracture energy: add --moment-limit (or --rolling-stiffness 0)")
    start = HentzParams(young_de=targets.young, stiffness_ratio=0.2, tensile_strength=targets.tensile_strength,
                        cohesion=targets.compressive_strength, friction_angle=math.radians(friction),
                        contact_friction_angle=math.radians(args.contact_friction_angle), softening=args.softening,
                        gamma=args.gamma, rolling_stiffness=args.rolling_stiffness,
                        shear_softening=args.shear_softening, moment_limit=args.moment_limit)
    # the conditions that find c: (search, what it makes hold, the name written beside it)
    conditions = {"auto": (surface_factor_for_size_independence, "the half-width prism's modulus is that of the "
                           "specimen", "size"),
                  "flexural": (surface_factor_for_flexure, f"the specimen bends at its axial modulus "
                               f"({args.modulus})", "flexural")}
    condition = conditions.get(args.surface_factor)
    if condition is None:
        try:
            factor = float(args.surface_factor)
        except ValueError:
            raise InputError(f"--surface-factor = {args.surface_factor!r}: must be a number >= 1, 'auto' or "
                             "'flexural'") from None
        if not (factor >= 1.0 and math.isfinite(factor)):
            raise InputError(f"--surface-factor = {args.surface_factor}: must be >= 1, 'auto' or 'flexural'")
        start = replace(start, surface_factor=factor)
    t0 = time.perf_counter()
    x, r, lo, hi = load_specimen(args.pack) if args.pack else default_specimen(args.quick)
    surface = specimen_surface(x, r, lo, hi)
    surface_info = {}
    if condition is not None:
        search, holds, name = condition
        factor, surface_info = search(start, x, r, lo, hi, modulus=args.modulus, log=lambda s: print(s, flush=True))
        surface_info["condition"] = name
        start = replace(start, surface_factor=factor)
        print(f"surface factor c = {factor:.4g}: {holds}")
    model = build_model(x, r, start, density=de_density(targets.density, r, float((hi - lo).prod())),
                        surface=surface)
    spec = make_specimen(x, r, lo, hi)
    print(f"specimen: {model.n_particles} spheres, {model.n_links} links (gamma = {args.gamma:g}, "
          f"coordination {model.coordination:.2f}; {int(surface.sum())} in the free-surface layer, "
          f"surface factor {start.surface_factor:.4g})")
    log = lambda s: print(s, flush=True)  # noqa: E731
    beam = FRACTURE_BEAM_QUICK if args.quick else FRACTURE_BEAM
    friction_info = {}
    fracture_info = {}
    if friction_auto:
        print(f"friction angle: phi_i from the equal biaxial strength {biaxial:.4g} Pa "
              f"({biaxial / targets.compressive_strength:.3f} f_c)" + (" (fib MC2010, Kupfer et al. 1969)"
                                                                      if args.biaxial_strength is None else ""))
        result, friction_info = calibrate_friction(model, spec, targets, biaxial, lo, hi, log=log,
                                                   modulus=args.modulus, damping=args.damping)
    elif fracture_energy is not None:
        print(f"fracture energy: zeta from a notched beam's G_F = {fracture_energy:.4g} N/m"
              + (" (fib MC2010: 73 f_c^0.18)" if args.fracture_energy == "mc2010" else ""))
        radius, spread = radius_parameters(r)
        result, fracture_info = calibrate_fracture(model, spec, targets, fracture_energy, radius=radius,
                                                   spread=spread, log=log, modulus=args.modulus,
                                                   damping=args.damping, beam=beam)
    else:
        result = calibrate(model, spec, targets, log=log, modulus=args.modulus, damping=args.damping)
    seconds = time.perf_counter() - t0
    print(f"{'':22s}{'target':>14s}{'achieved':>14s}{'error':>9s}")
    for name, target, achieved, err in result.table():
        print(f"{name:22s}{target:14.5g}{achieved:14.5g}{100 * err:8.2f}%")
    if friction_auto:
        fb = friction_info["biaxial_strength"]
        print(f"{'biaxial_strength':22s}{biaxial:14.5g}{fb:14.5g}{100 * (fb / biaxial - 1):8.2f}%   "
              f"(phi_i = {friction_info['friction_angle_deg']:.3g} deg; f_c2c over the achieved f_c: "
              f"{friction_info['biaxial_ratio']:.4f})")
    if fracture_info:
        gf = fracture_info["fracture_energy"]
        print(f"{'fracture_energy':22s}{fracture_energy:14.5g}{gf:14.5g}{100 * (gf / fracture_energy - 1):8.2f}%   "
              f"(zeta = {fracture_info['softening']:.4g}, {len(fracture_info['trials'])} trials; N/m)")
    else:
        print(f"softening zeta = {result.params.softening:g} (not identified: --fracture-energy identifies it for "
              f"the fib MC2010 estimate {mc2010_fracture_energy(targets.compressive_strength):.0f} N/m or a G_F)")
    print(f"calibration: {seconds:.1f} s, {len(result.history)} tension/compression pairs")
    if not result.converged:
        print(f"warning: not within 2 % of every target after {len(result.history)} iterations; the values "
              "above are the last iterate", file=sys.stderr)
    info = {f"target_{k}": v for k, v, _, _ in result.table()}
    info.update({f"achieved_{k}": a for k, _, a, _ in result.table()})
    info.update({"n_particles": model.n_particles, "seconds": seconds, "converged": result.converged,
                 "pack": str(args.pack) if args.pack else ("default quick" if args.quick else "default")})
    info.update({f"surface_{k}": v for k, v in surface_info.items()})
    info["modulus"] = args.modulus
    info["damping"] = args.damping
    if friction_auto:
        info.update({"target_biaxial_strength": biaxial, "achieved_biaxial_strength": friction_info["biaxial_strength"],
                     "biaxial_ratio": friction_info["biaxial_ratio"],
                     "friction_trials": len(friction_info["trials"])})
    if fracture_info:
        info.update({"target_fracture_energy": fracture_energy, "achieved_fracture_energy": gf,
                     "fracture_trial_softening": [z for z, _ in fracture_info["trials"]],
                     "fracture_trial_energy": [v for _, v in fracture_info["trials"]],
                     "fracture_beam_depth": beam["depth"],
                     "fracture_beam_width": beam["width"]})
    params = replace(result.params, rate_dependence=args.rate_dependence)
    if args.rate_dependence != "off":
        print(f"rate_dependence = {args.rate_dependence}: t and C_0 above are the static strengths; a run raises "
              "them with each link's strain rate (docs/rate.md)")
    if args.report:
        info.update(_report(build_model(x, r, result.params, density=de_density(targets.density, r,
                                                                              float((hi - lo).prod())),
                                        surface=surface), spec, lo, hi, damping=args.damping,
                            tests=result.tests if result.converged else None, density=targets.density,
                            fracture=fracture_info.get("beam"), beam=beam, rate_dependence=args.rate_dependence))
    write_params(out, params, targets.density, calibration=info,
                 comment="femdem micro parameters (femdem calibrate); SI units, angles in degrees")
    print(f"wrote {out}")
    return 0


#: the confinements p / f_c and the strain rates (tension, compression) [1/s] of ``calibrate --report``
REPORT_CONFINEMENTS = (0.1, 0.4)
REPORT_RATES = (10.0, 100.0)


def _fracture_energy(raw, fc: float):
    """--fracture-energy: None (not given), the fib MC2010 estimate ('mc2010', or no value) or a G_F > 0 [N/m]."""
    from femdem.errors import InputError
    from femdem.materials.criteria import mc2010_fracture_energy

    if raw is None:
        return None
    if raw == "mc2010":
        return mc2010_fracture_energy(fc)
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not (value > 0 and math.isfinite(value)):
        raise InputError(f"--fracture-energy = {raw}: must be a fracture energy > 0 [N/m] or 'mc2010'")
    return value


def _report(model, spec, lo, hi, *, damping: float, beam: dict, tests=None, density: float = 2400.0,
            fracture=None, rate_dependence: str = "off") -> dict:
    """The calibrated concrete beyond uniaxial loading (`femdem study triaxial` and `rate` in short): printed, and
    returned as the report_* entries of PARAMS.toml's [calibration]. The references f_t, f_c are the calibration's
    own last tension and compression (`tests`, when it converged on them), else the same tests run again with the
    calibration's `damping`. `model` has the rate-independent law of the calibration; the strain-rate tests take
    `rate_dependence`."""
    from femdem.dem.model import with_params
    from femdem.errors import InputError
    from femdem.materials.calibration import COMPRESSION_RATE, mc2010_biaxial_strength, run_pair
    from femdem.materials.criteria import (
        mc2010_dif_compression,
        mc2010_dif_tension,
        mc2010_fracture_energy,
        mc2010_parameters,
        richart_strength,
    )
    from femdem.materials.triaxial import (
        biaxial_test,
        hydrostatic_mode,
        lateral_faces,
        triaxial_series,
    )
    from femdem.materials.virtual_tests import uniaxial_test

    faces = lateral_faces(model.particle_x0, model.particle_radius, lo, hi)
    mode = hydrostatic_mode(model, spec, faces)
    ten, com = tests if tests is not None else run_pair(model, spec, damping=damping)
    fc, ft = com.strength, ten.strength
    ratios = [r for r in REPORT_CONFINEMENTS if r * fc < mode.capacity]
    tri = triaxial_series(model, spec, faces, mode, fc, ratios, strain_rate=COMPRESSION_RATE,
                          unconfined_peak_strain=com.peak_strain, stop_drop=0.8, max_strain=0.03, damping=damping)
    bi = biaxial_test(model, spec, faces, strain_rate=COMPRESSION_RATE, stop_drop=0.8, max_strain=0.03,
                      expected_peak_strain=1.5 * com.peak_strain, damping=damping)
    try:
        mc = mc2010_parameters(fc, ft)
    except InputError as exc:     # beyond the MC2010 fit's range: report the rest
        print(f"fib MC2010 criterion: not evaluated ({exc})")
        mc = None
    peaks = [res.strength / fc for res in tri]
    richart = [richart_strength(fc, r * fc) / fc for r in ratios]
    mc_peaks = [mc.triaxial_strength(r * fc) / fc if mc is not None else math.nan for r in ratios]
    print("beyond uniaxial loading (peak axial stress / f_c; femdem study triaxial for the whole curves):")
    print(f"{'':26s}{'DEM':>9s}{'Richart 1928':>14s}{'fib MC2010':>12s}")
    for r, s, a, b in zip(ratios, peaks, richart, mc_peaks):
        print(f"{'triaxial, p = ' + format(r, 'g') + ' f_c':26s}{s:9.3f}{a:14.3f}{b:12.3f}")
    fc2c = mc2010_biaxial_strength(fc) / fc
    print(f"{'equal biaxial':26s}{bi.strength / fc:9.3f}{'':14s}{fc2c:12.3f}   (Kupfer et al. 1969: ~1.16)")
    # strain rate (femdem study rate in short): undamped tests, with the rate-dependent strength if asked for
    rated = with_params(model, replace(model.params, rate_dependence=rate_dependence))
    dif_t = uniaxial_test(rated, spec, "tension", strain_rate=REPORT_RATES[0], damping=0.0,
                          expected_peak_strain=ten.peak_strain).strength / ft
    dif_c = uniaxial_test(rated, spec, "compression", strain_rate=REPORT_RATES[1], damping=0.0,
                          expected_peak_strain=com.peak_strain).strength / fc
    how = ("inertia alone: the law is rate independent" if rate_dependence == "off"
           else f"rate_dependence {rate_dependence}")
    print(f"{'DIF, tension at ' + format(REPORT_RATES[0], 'g') + ' /s':26s}{dif_t:9.3f}{'':14s}"
          f"{mc2010_dif_tension(REPORT_RATES[0]):12.3f}   ({how})")
    print(f"{'DIF, compression at ' + format(REPORT_RATES[1], 'g') + ' /s':26s}{dif_c:9.3f}{'':14s}"
          f"{mc2010_dif_compression(REPORT_RATES[1]):12.3f}")
    if fracture is None:          # the notched beam of the fracture-energy calibration, on these parameters
        from femdem.dem.packing import radius_parameters
        from femdem.materials.calibration import beam_fracture_test

        radius, spread = radius_parameters(model.particle_radius)
        fracture = beam_fracture_test(beam, model.params, density, radius=radius, spread=spread, damping=damping)
    gf_ref = mc2010_fracture_energy(fc)
    print(f"{'fracture energy [N/m]':26s}{fracture['fracture_energy']:9.1f}{'':14s}{gf_ref:12.1f}   (notched beam "
          f"d = {1e3 * fracture['depth']:g} mm; femdem study fracture)")
    return {"report_fracture_energy": fracture["fracture_energy"], "report_mc2010_fracture_energy": gf_ref,
            "report_reference_compressive_strength": fc,
            "report_confinement_ratios": list(ratios), "report_triaxial_peak_ratio": peaks,
            "report_richart_peak_ratio": richart, "report_mc2010_peak_ratio": mc_peaks,
            "report_biaxial_ratio": bi.strength / fc, "report_mc2010_biaxial_ratio": fc2c,
            "report_rates": list(REPORT_RATES), "report_dif": [dif_t, dif_c],
            "report_mc2010_dif": [mc2010_dif_tension(REPORT_RATES[0]), mc2010_dif_compression(REPORT_RATES[1])]}
