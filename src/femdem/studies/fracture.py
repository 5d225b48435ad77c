"""``femdem study fracture``: the fracture energy of the DEM concrete, notched beams in three-point bending.

For each beam depth (``--set depths=0.05,0.1``; width ``--set width``, span 4 d, notch d / 2; the spheres of the
calibration specimen, `femdem.materials.specimen`) the study runs the bending test of
`femdem.materials.fracture` and takes G_F from the work of fracture over the ligament area; ``--set control=``
``auto`` (default: the load point where the concrete's moment transfer is bounded or off, else the CMOD),
``deflection`` or ``cmod``. The concrete's f_c
and f_t come from the calibration's quasi-static tests on its specimen, and the target is the fib Model Code
2010's estimate 73 f_cm^0.18 N/m (`criteria.mc2010_fracture_energy` [R]) unless ``--set target=G_F`` [N/m]
gives one. The law's softening ζ is the concrete's (``--params``, else the built-in set) unless ``--set
softening=Z``.

Summary keys (DESIGN.md §5): ``fracture_energy`` (the first depth's) and ``target_fracture_energy`` [N/m],
``relative_error``; per depth ``beams`` (peak load, net flexural strength, G_F, the work and its tail, the CMOD at
the peak, steps); ``characteristic_length`` l_ch = E G_F / f_t^2 [m] (Hillerborg). Outputs: fracture.csv (the
curves: deflection, load, CMOD per depth), fracture.png (load against deflection and against CMOD).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path

from femdem.dem.packing import radius_parameters
from femdem.errors import InputError
from femdem.materials.calibration import FRACTURE_BEAM
from femdem.materials.criteria import mc2010_fracture_energy
from femdem.materials.fracture import CONTROLS, default_control, notched_beam_test
from femdem.studies.options import with_defaults
from femdem.studies.uniaxial import add_arguments as _specimen_arguments
from femdem.studies.uniaxial import params_and_specimen

DESCRIPTION = "fracture energy of notched beams in three-point bending (work of fracture) vs the fib MC2010 estimate"

#: cmod_rate [m/s] and max_cmod [m] are those of the calibration's beam (`calibration.FRACTURE_BEAM`, 50 mm deep);
#: both scale with the depth (the same rotation rate of the halves, the same opening relative to the ligament)
FULL = {"depths": "0.05,0.1", "width": FRACTURE_BEAM["width"], "cmod_rate": FRACTURE_BEAM["cmod_rate"],
        "max_cmod": FRACTURE_BEAM["max_cmod"], "stop_fraction": 0.02, "softening": 0.0, "target": 0.0, "seed": 1,
        "control": "auto"}
QUICK = {**FULL, "depths": "0.04", "width": 0.016, "cmod_rate": 0.02, "max_cmod": 3.0e-4}
REFERENCE_DEPTH = FRACTURE_BEAM["depth"]


def add_arguments(parser):
    _specimen_arguments(parser)       # --params (the concrete) and --pack (the specimen its f_c is measured on)


def parse_options(options: dict, quick: bool) -> dict:
    opts = with_defaults(options, QUICK if quick else FULL)
    try:
        depths = [float(v) for v in str(opts["depths"]).strip("[] ").split(",") if v.strip()]
    except ValueError:
        depths = []
    if not depths or not all(math.isfinite(d) and d > 0 for d in depths):
        raise InputError(f"--set depths={opts['depths']}: must be a list of beam depths > 0 [m], e.g. depths=0.05,0.1")
    opts["depths"] = list(dict.fromkeys(depths))
    for key in ("width", "cmod_rate", "max_cmod"):
        if not opts[key] > 0:
            raise InputError(f"--set {key}={opts[key]}: must be > 0")
    if not 0 < opts["stop_fraction"] < 1:
        raise InputError(f"--set stop_fraction={opts['stop_fraction']}: must be in (0, 1)")
    if opts["control"] not in CONTROLS:
        raise InputError(f"--set control={opts['control']}: must be auto, cmod (the crack mouth opening) or "
                         "deflection (the load point)")
    if opts["softening"] < 0 or opts["target"] < 0:
        raise InputError("--set softening / target: must be > 0 (0: the concrete's ζ / the MC2010 estimate)")
    return opts


def run(outdir: Path, *, quick: bool, options: dict, args=None) -> dict:
    from femdem.materials.calibration import run_pair
    from femdem.materials.virtual_tests import make_specimen
    from femdem.progress import progress_bar
    from femdem.studies.uniaxial import specimen_model

    opts = parse_options(options, quick)
    params, density, x, r, lo, hi = params_and_specimen(args, quick)
    if opts["softening"] > 0:
        params = replace(params, softening=opts["softening"])
    t0 = time.perf_counter()
    with progress_bar(0, "uniaxial tension and compression") as bar:
        ten, com = run_pair(specimen_model(x, r, lo, hi, params, density), make_specimen(x, r, lo, hi), progress=bar)
    target = opts["target"] or mc2010_fracture_energy(com.strength)
    radius, spread = radius_parameters(r)
    beams = []
    for depth in opts["depths"]:
        scale = depth / REFERENCE_DEPTH
        with progress_bar(0, f"notched beam d = {1e3 * depth:g} mm") as bar:
            res, info = notched_beam_test(depth, opts["width"], params, density, radius=radius,
                                          spread=spread, seed=opts["seed"], cmod_rate=opts["cmod_rate"] * scale,
                                          max_cmod=opts["max_cmod"] * scale, stop_fraction=opts["stop_fraction"],
                                          control=opts["control"], progress=bar)
        beams.append({**info, "curve": res})
    gf = beams[0]["fracture_energy"]
    summary = {"fracture_energy": gf, "target_fracture_energy": target, "relative_error": gf / target - 1.0,
               "reference": "fib Model Code 2010 §5.1.5.2 [R]: G_F = 73 f_cm^0.18" if not opts["target"] else
               "--set target", "softening": params.softening, "moment_limit": params.moment_limit,
               "control": default_control(params) if opts["control"] == "auto" else opts["control"],
               "tensile_strength": ten.strength,
               "compressive_strength": com.strength, "young_modulus": com.young_modulus,
               "characteristic_length": com.young_modulus * gf / ten.strength**2,
               "beams": [{k: v for k, v in b.items() if k != "curve"} for b in beams],
               "wall_seconds": time.perf_counter() - t0}
    _write(outdir / "fracture.csv", beams)
    _plot(outdir / "fracture.png", beams, target)
    return summary


def _write(path: Path, beams: list) -> None:
    lines = ["depth_m,deflection_m,load_N,cmod_m"]
    for b in beams:
        c = b["curve"]
        lines += [f"{b['depth']!r},{float(d)!r},{float(p)!r},{float(w)!r}"
                  for d, p, w in zip(c.deflection, c.load, c.cmod)]
    path.write_text("\n".join(lines) + "\n")


def _plot(path: Path, beams: list, target: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for b in beams:
        c = b["curve"]
        label = f"d = {1e3 * b['depth']:g} mm: G_F = {b['fracture_energy']:.0f} N/m"
        axes[0].plot(1e3 * c.deflection, c.load, label=label)
        axes[1].plot(1e3 * c.cmod, c.load, label=label)
    axes[0].set_xlabel("deflection [mm]")
    axes[1].set_xlabel("CMOD [mm]")
    for ax in axes:
        ax.set_ylabel("load [N]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, title=f"target G_F = {target:.0f} N/m", title_fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
