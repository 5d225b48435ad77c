r"""``femdem study dropweight``: reinforced-concrete slabs struck by a falling weight, against the peak mid-point
deflections and support reactions T. D. Hrynyk measured (docs/validation.md).

The test (T. D. Hrynyk, *Behaviour and modelling of reinforced concrete slabs and shells under static and dynamic
loads*, PhD thesis, University of Toronto, 2013, TSpace 1807/35851; set-up from its Tables 3.1, 3.2, 3.5, 4.1,
4.2, results from its Tables 4.5-4.8, as the `emmettl/bombcad` repository transcribes them in
``Samples/Hrynyk2013/inputs/slabs.json`` and ``reveal/measured.json``): 1 800 x 1 800 x 130 mm slabs held up and
down at their four corners, 145 mm in from both edges (1 510 mm centre to centre), free to rotate; four layers of
bars (an orthogonal mat near each face, the same bars and spacing both ways and in both mats: outer layers 89 mm
apart centre to centre for #3 bars, 91 mm for 10M; inner layers 70 / 68 mm); struck at the centre by a 300 mm
square flat steel weight at 8.0 m/s (a 3.26 m drop). The first impact of each slab (150 kg, on the virgin slab):
``SLABS`` below, its measured peak and residual mid-point deflection (potentiometers under the bottom face) and
the peak of the four corner load cells' summed reaction.

The model of each slab (a `femdem run` of a coupled case, written into ``SLAB/``):

- **concrete**: the DEM calibrated (`femdem calibrate`, undamped, intact links frictionless as in `femdem study
  penetration`, the links' strengths rising with their strain rate as MC2010's, ``rate_dependence``; the moment
  transfer bounded with ``moment_limit=true``, docs/dem-law.md) on the slab's
  E_c (secant), f_c (at the test's age) and f_t (the thesis's f_t* from the modulus of rupture), nu = 0.2 and a
  density of 2 440 kg/m^3 (both assumed: the density is the mix design's mass per m^3); the FE far field linear
  with the same E, nu and density;
- **slab**: hex8 of ``elem_size``; a DE core of spheres (mean radius ``radius``) through the thickness under the
  weight, ``core_width`` wide, ``layers`` FE element layers of overlap (exact multipliers, the FE on its own
  step); optionally a core that grows with the damage (``adaptive``: `[coupling.adaptive]` against the flexural
  tensile strength, docs/adaptive.md; the packing then covers the whole slab);
- **supports**: at each corner the bottom-face nodes (and, once the core has grown there, the bottom layer's
  spheres) within ``bearing`` / 2 of the support point held vertically both ways (the bearing plates' size is not given: ``bearing`` = 100 mm is assumed); in plan, the pin at
  (145, 145) mm holds x and y, the one-way rollers at (1 655, 145) and (145, 1 655) mm hold y and x, the two-way
  roller at (1 655, 1 655) mm is free;
- **bars**: the four layers as straight bars (`[[reinforcement.layers]]`, the hooks left out), their ends
  ``cover`` from the slab's edges, the outer layers along x; steel elastic-plastic with the coupon tests' E_s, f_y
  and a linear hardening to f_u at the strain at f_u, where the bar ruptures (its rupture strain is not given);
  MC2010 bond on the slab's f_c;
- **weight**: a rigid box 300 x 300 x 300 mm of the event's mass (`femdem.contact.box`; Hertz on its flat face,
  steel E 200 GPa, nu 0.3, friction ``friction``) just above the top face at 8.0 m/s; no gravity (the measured
  deflections are those of the event, from the slab at rest);
- **duration**: ``duration`` (15 ms: past the first peak of the mid-point deflection; the slab has not come to
  rest, so the residual deflection is not simulated and is reported as such); a history row every
  ``history_interval`` (20 us: the reactions ring at the slab's high frequencies, and a coarser sampling of them
  would pick its peaks by chance).

Figures (summary.json): ``source``, ``measurements`` (per slab the peak mid-point deflection and the peak summed
upward corner reaction: ``{quantity, unit, measured, simulated, relative_difference}``, the DESIGN keys of an
experiment study; the residual deflection with ``simulated`` null), and per slab the time of the peak, the weight's
peak contact force and rebound velocity, broken links, the largest FE stress over f_t and the run's wall time.
``SLAB/response.png``: mid-point deflection and summed reaction against time.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from femdem.errors import InputError
from femdem.studies.experiment import calibrate_concrete, check_concrete_options
from femdem.studies.options import OPTION_TYPES, with_defaults

DESCRIPTION = ("RC slabs under a falling weight: peak deflection and support reaction against Hrynyk 2013's "
               "measurements")

SOURCE = {"authors": "T. D. Hrynyk",
          "title": "Behaviour and modelling of reinforced concrete slabs and shells under static and dynamic loads",
          "thesis": "PhD thesis, University of Toronto (TSpace 1807/35851)", "year": 2013,
          "table": "set-up: Tables 3.1, 3.2, 3.5, 4.1, 4.2; results: Tables 4.5-4.8 (first impacts)",
          "transcription": "github.com/emmettl/bombcad, Samples/Hrynyk2013/inputs/slabs.json and "
                           "reveal/measured.json"}

#: slab: the bars, their spacing [m], the concrete's secant E_c, f_c at the test's age, f_t* (the thesis's, from
#: f_r) [Pa]; the first impact's mass [kg] and measured peak and residual mid-point deflection [m] and peak summed
#: support reaction [N]
SLABS = {"TH2": {"bar": "#3", "spacing": 0.130, "young": 36.8e9, "fc": 69.4e6, "ft": 4.68e6, "mass": 150.0,
                 "peak": 13.2e-3, "residual": 2.7e-3, "reaction": 556e3},
         "TH6": {"bar": "#3", "spacing": 0.200, "young": 32.0e9, "fc": 59.0e6, "ft": 4.35e6, "mass": 150.0,
                 "peak": 18.3e-3, "residual": 6.2e-3, "reaction": 483e3},
         "TH7": {"bar": "10M", "spacing": 0.130, "young": 34.6e9, "fc": 60.3e6, "ft": 4.45e6, "mass": 150.0,
                 "peak": 12.8e-3, "residual": 2.6e-3, "reaction": 605e3}}
#: bars (Table 3.2): diameter [m], E_s, f_y, f_u [Pa], strain at f_u; the outer and inner layers' distances
#: centre to centre across the slab [m]
BARS = {"#3": {"diameter": 9.5e-3, "young": 193e9, "fy": 489e6, "fu": 597e6, "eps_u": 0.124,
               "outer": 0.089, "inner": 0.070},
        "10M": {"diameter": 11.3e-3, "young": 201.7e9, "fy": 439e6, "fu": 564e6, "eps_u": 0.158,
                "outer": 0.091, "inner": 0.068}}
PLAN, THICKNESS, SUPPORT_INSET, SPEED = 1.8, 0.13, 0.145, 8.0
WEIGHT = {"size": 0.3, "young": 200e9, "poisson": 0.3}
DENSITY = 2440.0

#: the full study: slab TH2 (the others: --set slabs=TH2,TH6,TH7)
FULL = {"slabs": "TH2", "radius": 7e-3, "spread": 0.25, "seed": 1, "elem_size": 0.03, "core_width": 0.7,
        "layers": 2, "bearing": 0.1, "cover": 0.02, "friction": 0.5, "friction_angle": 0.0,
        "rate_dependence": "mc2010-low", "duration": 15e-3, "frames": 6, "scale": 1.0, "params": "",
        "quick_calibration": False, "adaptive": False, "moment_limit": False, "softening": 25.0, "history_interval": 2e-5}
#: the test version: slab TH2 scaled by 0.25 (lengths; masses by its cube; the same speed and materials), a quick
#: calibration, 1 ms
QUICK = dict(FULL, radius=4e-3, elem_size=0.0125, scale=0.25, duration=1e-3, frames=2, quick_calibration=True)


def add_arguments(parser):
    pass


def run(outdir: Path, *, quick: bool, options: dict, args=None) -> dict:
    return dropweight_study(Path(outdir), parse_options(options, quick))


def parse_options(options: dict, quick: bool) -> dict:
    out = with_defaults(options, QUICK if quick else FULL, OPTION_TYPES)
    out["slab_list"] = [s.strip() for s in str(out["slabs"]).split(",") if s.strip()]
    bad = [s for s in out["slab_list"] if s not in SLABS]
    if bad or not out["slab_list"]:
        raise InputError(f"--set slabs={out['slabs']}: the measured slabs are {', '.join(SLABS)}")
    for key in ("radius", "elem_size", "core_width", "bearing", "cover", "duration", "scale", "softening",
                "history_interval"):
        if not out[key] > 0:
            raise InputError(f"--set {key}={out[key]}: must be > 0")
    if not out["core_width"] < PLAN - 2 * (int(out["layers"]) + 1) * out["elem_size"] / out["scale"]:
        raise InputError(f"--set core_width={out['core_width']}: must leave room for the overlap inside the "
                         f"{PLAN} m slab")
    if out["friction"] < 0 or int(out["layers"]) < 1:
        raise InputError("--set friction: must be >= 0; layers: >= 1")
    check_concrete_options(out)
    return out


def calibrate_slab(outdir: Path, name: str, opts: dict) -> str:
    """The slab's DEM parameters (a PARAMS.toml in `outdir`): `femdem calibrate` on its E_c, f_c and f_t* (or the
    `params` option's file)."""
    if opts["params"]:
        return opts["params"]
    s = SLABS[name]
    return calibrate_concrete(outdir / f"params_{name}_zeta{opts['softening']:g}.toml", young=s["young"],
                              tensile=s["ft"], compressive=s["fc"], density=DENSITY, opts=opts,
                              softening=opts["softening"],
                              what=f"{name}'s E_c {s['young'] / 1e9:.1f} GPa, f_c {s['fc'] / 1e6:.1f} MPa, f_t "
                                   f"{s['ft'] / 1e6:.2f} MPa")


def support_points(k: float = 1.0) -> dict:
    """The corner supports: name -> ((x, y) [m], the components held besides z)."""
    a, b = k * SUPPORT_INSET, k * (PLAN - SUPPORT_INSET)
    return {"pin": ((a, a), ["x", "y"]), "roller_x": ((b, a), ["y"]), "roller_y": ((a, b), ["x"]),
            "free": ((b, b), [])}


def slab_case(name: str, opts: dict, params: str) -> dict:
    """The coupled case of one slab's first impact (TOML layout)."""
    s, k = SLABS[name], opts["scale"]
    bar = BARS[s["bar"]]
    L, T = round(k * PLAN, 9), round(k * THICKNESS, 9)
    c, w, h, n = round(0.5 * L, 9), 0.5 * k * opts["core_width"], opts["elem_size"], int(opts["layers"])
    core_lo, core_hi = [round(c - w, 9), round(c - w, 9), 0.0], [round(c + w, 9), round(c + w, 9), T]
    if opts["adaptive"]:
        pack_lo, pack_hi = [0.0, 0.0, 0.0], [L, L, T]
    else:
        pad = n * h
        pack_lo, pack_hi = [round(core_lo[0] - pad, 9), round(core_lo[1] - pad, 9), 0.0], \
            [round(core_hi[0] + pad, 9), round(core_hi[1] + pad, 9), T]
    half = 0.5 * k * opts["bearing"]
    zs = opts["radius"]          # the FE nodes of the bottom face; the bottom layer's spheres once converted
    supports = [{"name": sname, "region": {"shape": "box", "lo": [round(x - half, 9), round(y - half, 9), -1.0],
                                           "hi": [round(x + half, 9), round(y + half, 9), zs]},
                 "fixed": ["z"] + held}
                for sname, ((x, y), held) in support_points(k).items()]
    mid = round(0.5 * T, 9)
    layers = []
    for where, sign in (("bottom", -1.0), ("top", 1.0)):
        for which, direction in (("outer", "x"), ("inner", "y")):
            layers.append({"name": f"{where} {which}", "direction": direction, "normal": "z",
                           "value": round(mid + sign * 0.5 * k * bar[which], 9),
                           "spacing": round(k * s["spacing"], 9), "diameter": round(k * bar["diameter"], 9),
                           "cover": round(k * opts["cover"], 9)})
    hardening = (bar["fu"] - bar["fy"]) / (bar["eps_u"] - bar["fu"] / bar["young"])
    weight = round(k * WEIGHT["size"], 9)
    coupling = {"region": {"shape": "box", "lo": core_lo, "hi": core_hi}, "layers": n, "multiplier": "exact",
                "substeps": "auto"}
    if opts["adaptive"]:
        coupling["adaptive"] = {"strength": "flexural", "threshold": 1.0, "lookahead": 1, "buffer": 1,
                                "interval": 20}
    return {
        "dem": {"params": params, "packing": {"region": {"shape": "box", "lo": pack_lo, "hi": pack_hi},
                                              "radius": opts["radius"], "spread": opts["spread"],
                                              "seed": opts["seed"]}},
        "fem": {"box": {"lo": [0.0, 0.0, 0.0], "hi": [L, L, T], "elem_size": h},
                "young": s["young"], "poisson": 0.2, "density": DENSITY},
        "coupling": coupling,
        "reinforcement": {"steel": {"young": bar["young"], "yield_strength": bar["fy"], "hardening": hardening,
                                    "rupture_strain": bar["eps_u"]},
                          "compressive_strength": s["fc"], "layers": layers},
        "impactor": {"shape": "box", "size": [weight] * 3, "mass": round(s["mass"] * k ** 3, 12),
                     "position": [c, c, round(T + 0.5 * weight + 0.05 * opts["radius"], 9)],
                     "velocity": [0.0, 0.0, -SPEED], "law": "hertz", "young": WEIGHT["young"],
                     "poisson": WEIGHT["poisson"], "friction": opts["friction"]},
        "supports": supports,
        "output": {"frames": opts["frames"], "history_interval": round(k * opts["history_interval"], 12),
                   "monitors": [{"name": "mid", "point": [c, c, opts["radius"]]}]},
        "run": {"duration": round(k * opts["duration"], 12)},
    }


def upward_reaction(h: dict) -> np.ndarray:
    """The summed upward reaction of the corner supports at each history row [N] (the load cells under the
    slab carry compression only; uplift goes to the bearings above)."""
    cols = [f"{name}_{region}_force_z" for name in support_points() for region in ("fem", "dem")]
    return sum(np.maximum(h[c], 0.0) for c in cols if c in h)


def run_slab(outdir: Path, name: str, opts: dict, params: str) -> dict:
    from femdem.case.load import load_case
    from femdem.case.resolved import to_toml
    from femdem.case.run import run_case
    from femdem.io.history import read_history

    case = slab_case(name, opts, params)
    path = outdir / f"{name}.toml"
    path.write_text(to_toml(case, header=f"femdem study dropweight: slab {name}, first impact"))
    folder = outdir / name
    print(f"{name}: the first impact ({SLABS[name]['mass']:g} kg at {SPEED:g} m/s)")
    summary = run_case(load_case(path), folder)
    path.unlink()
    h = read_history(folder / "history.csv")
    k = opts["scale"]
    deflection = -h["mid_disp_z"] / k
    reaction = upward_reaction(h) / k ** 2
    i = int(np.argmax(deflection))
    cp = summary["coupled"]
    _plot_response(folder / "response.png", h["time"] / k, deflection, reaction, name)
    return {"peak_deflection": float(deflection[i]), "peak_time": float(h["time"][i] / k),
            "peaked": bool(i < len(deflection) - 1), "final_deflection": float(deflection[-1]),
            "peak_reaction": float(reaction.max()),
            "weight_velocity": float(h["impactor_vz"][-1]),
            "max_contact_force": cp["impactor"]["max_contact_force"] / k ** 2,
            "wall_seconds": summary["wall_seconds"], "steps": summary["steps"], "dt": summary["dt"],
            "spheres": cp["dem"]["n_particles"], "fe_elements": cp["fem"]["n_elems"],
            "broken_links": cp["dem"]["broken_links"], "substeps": cp["coupling"]["substeps"],
            "fe_stress_ratio_max": cp["coupling"]["fe_stress_ratio_max"],
            "overlap_stress_ratio_max": cp["coupling"]["overlap_stress_ratio_max"],
            "warnings": cp.get("warnings", summary.get("warnings", []))}


def dropweight_study(outdir: Path, opts: dict) -> dict:
    from femdem.io.output import write_summary

    outdir.mkdir(parents=True, exist_ok=True)
    slabs, measurements = {}, []
    for name in opts["slab_list"]:
        params = calibrate_slab(outdir, name, opts)
        slabs[name] = res = run_slab(outdir, name, opts, params)
        res["params"] = Path(params).name if not opts["params"] else params
        s = SLABS[name]
        rows = [(f"{name}-1 peak mid-point deflection", "m", s["peak"], res["peak_deflection"]),
                (f"{name}-1 peak summed support reaction", "N", s["reaction"], res["peak_reaction"]),
                (f"{name}-1 residual mid-point deflection", "m", s["residual"], None)]
        for quantity, unit, measured, simulated in rows:
            measurements.append({"quantity": quantity, "unit": unit, "measured": measured, "simulated": simulated,
                                 "relative_difference": None if simulated is None else
                                 (simulated - measured) / measured})
            if simulated is None:
                measurements[-1]["note"] = (f"not simulated: the run ends at {opts['duration'] * 1e3:g} ms, "
                                            "before the slab comes to rest")
            print(json.dumps(measurements[-1]))
    compared = [abs(m["relative_difference"]) for m in measurements if m["relative_difference"] is not None]
    summary = {"source": SOURCE, "measurements": measurements, "slabs": slabs,
               "max_abs_relative_difference": max(compared),
               "options": {key: v for key, v in opts.items() if key != "slab_list"}}
    write_summary(outdir, summary)
    return summary


def _plot_response(path: Path, t, deflection, reaction, name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = SLABS[name]
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
    ax[0].plot(t * 1e3, deflection * 1e3, label="femdem")
    ax[0].axhline(s["peak"] * 1e3, color="k", ls="--", label="measured peak (Hrynyk 2013)")
    ax[0].set(xlabel="time [ms]", ylabel="mid-point deflection [mm]", title=f"{name}, first impact")
    ax[0].legend(loc="lower right")
    ax[1].plot(t * 1e3, reaction / 1e3, label="femdem")
    ax[1].axhline(s["reaction"] / 1e3, color="k", ls="--", label="measured peak")
    ax[1].set(xlabel="time [ms]", ylabel="summed upward corner reaction [kN]")
    ax[1].legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
