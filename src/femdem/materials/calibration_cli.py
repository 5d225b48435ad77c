"""``femdem calibrate``: identify the DEM micro parameters and write PARAMS.toml."""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace
from pathlib import Path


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
    p.add_argument("--friction-angle", type=float, default=30.0, help="phi_i of intact links [deg] (default 30)")
    p.add_argument("--contact-friction-angle", type=float, default=30.0, help="phi_c [deg] (default 30)")
    p.add_argument("--softening", type=float, default=5.0, help="zeta, softening ductility (default 5)")
    p.add_argument("--rolling-stiffness", type=float, default=0.2,
                   help="beta_r of the moment transfer of intact links, K_r = beta_r K_n R_a R_b (default 0.2; "
                   "0 frees the rotations, which saturates f_c/f_t near 8)")
    p.add_argument("--surface-factor", default="1", metavar="C|auto",
                   help="c of the free-surface layer's links (femdem.dem.surface): 'auto' finds the c with which "
                   "the modulus does not depend on the specimen's size, so that members with few spheres across "
                   "(slabs in bending) have the calibrated E; default 1 (off)")
    p.add_argument("--modulus", choices=("platens", "gauge"), default="platens",
                   help="how E is measured: 'platens' (the specimen's length change, default) or 'gauge' (the "
                   "axial strain of its middle, as an extensometer; the end zones at the platens do not enter)")
    p.add_argument("--quick", action="store_true", help="the small quick specimen (tests)")
    p.add_argument("--out", required=True, metavar="PARAMS.toml", help="output parameter file")
    add_common(p)
    p.set_defaults(handler=run)


def run(args) -> int:
    from femdem.dem.laws.hentz import HentzParams
    from femdem.dem.model import build_model, de_density
    from femdem.errors import InputError
    from femdem.materials.calibration import (
        calibrate,
        specimen_surface,
        surface_factor_for_size_independence,
    )
    from femdem.materials.concrete import Concrete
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
    start = HentzParams(young_de=targets.young, stiffness_ratio=0.2, tensile_strength=targets.tensile_strength,
                        cohesion=targets.compressive_strength, friction_angle=math.radians(args.friction_angle),
                        contact_friction_angle=math.radians(args.contact_friction_angle), softening=args.softening,
                        gamma=args.gamma, rolling_stiffness=args.rolling_stiffness)
    surface_auto = args.surface_factor == "auto"
    if not surface_auto:
        try:
            factor = float(args.surface_factor)
        except ValueError:
            raise InputError(f"--surface-factor = {args.surface_factor!r}: must be a number >= 1 or 'auto'") from None
        if not (factor >= 1.0 and math.isfinite(factor)):
            raise InputError(f"--surface-factor = {args.surface_factor}: must be >= 1 or 'auto'")
        start = replace(start, surface_factor=factor)
    t0 = time.perf_counter()
    x, r, lo, hi = load_specimen(args.pack) if args.pack else default_specimen(args.quick)
    surface = specimen_surface(x, r, lo, hi)
    surface_info = {}
    if surface_auto:
        factor, surface_info = surface_factor_for_size_independence(start, x, r, lo, hi, modulus=args.modulus,
                                                                    log=lambda s: print(s, flush=True))
        start = replace(start, surface_factor=factor)
        print(f"surface factor c = {factor:.4g}: the half-width prism's modulus is that of the specimen")
    model = build_model(x, r, start, density=de_density(targets.density, r, float((hi - lo).prod())),
                        surface=surface)
    spec = make_specimen(x, r, lo, hi)
    print(f"specimen: {model.n_particles} spheres, {model.n_links} links (gamma = {args.gamma:g}, "
          f"coordination {model.coordination:.2f}; {int(surface.sum())} in the free-surface layer, "
          f"surface factor {start.surface_factor:.4g})")
    result = calibrate(model, spec, targets, log=lambda s: print(s, flush=True), modulus=args.modulus)
    seconds = time.perf_counter() - t0
    print(f"{'':22s}{'target':>14s}{'achieved':>14s}{'error':>9s}")
    for name, target, achieved, err in result.table():
        print(f"{name:22s}{target:14.5g}{achieved:14.5g}{100 * err:8.2f}%")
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
    write_params(out, result.params, targets.density, calibration=info,
                 comment="femdem micro parameters (femdem calibrate); SI units, angles in degrees")
    print(f"wrote {out}")
    return 0
