r"""``femdem study penetration``: ogive-nose steel projectiles into plain-concrete targets, against the depths of
penetration Forrestal, Altman, Cargile & Hanchak (1994) measured (docs/validation.md).

The test (Forrestal et al., Int. J. Impact Eng. 15(4) 395-405, 1994; data as Leppaenen, Nordic Concrete Research
30 (2003) 84-103, §4.1 and Table 2, reproduces them): 26.9 mm diameter, 242.4 mm long projectiles with a CRH 2
ogive nose (ogive radius 53.8 mm), 0.904-0.912 kg, fired normally into concrete of density 2 370 kg/m^3 cast in
corrugated steel cylinders (1.37 m diameter x 0.76 m for 277 and 499 m/s; 1.22 m x 1.83 m for 642 and 800 m/s);
unconfined cylinder strengths 32.4-35.2 MPa per shot. Measured depth of penetration (DOP): ``SHOTS`` below.

The model of each shot (a `femdem run` of a coupled case, written into ``shot_V/``):

- **concrete**: the DEM calibrated (`femdem calibrate`, undamped, its links' strengths rising with their strain
  rate as MC2010's factors, ``rate_dependence``) on that shot's f_c, with E and f_t estimated from it by EN 1992-1-1
  Table 3.1 (`femdem.materials.concrete.eurocode2_estimates`; the source gives neither), nu = 0.2 (assumed), the
  intact links' friction ``friction_angle`` (default 0: the setting that follows Richart's triaxial tests best,
  docs/triaxial.md), the moment transfer bounded with ``moment_limit=true`` (docs/dem-law.md); the FE far field
  linear with the same E, nu and density;
- **target**: a square block of side the cylinder's diameter and of its length (the steel jacket is left out: its
  lateral confinement is assumed negligible), its rear face held axially; a DE core of spheres (mean radius
  ``radius``) under the impact point, ``core_width`` wide and ``core_depth`` (V_s / 277 m/s)^2 deep (a depth of
  penetration at a constant resistance grows with the kinetic energy), ``layers`` FE element layers of
  overlap, hex8 of ``elem_size`` around the core and its overlap, growing by ``growth`` per element away from
  it up to ``max_elem_factor`` x ``elem_size`` (exact multipliers, the FE on its own step: ``substeps = "auto"``);
- **projectile**: a rigid ogive (`femdem.contact.ogive`; Hertz contact, steel E 200 GPa, nu 0.3, friction
  ``friction``), its tip 1 mm above the front face at t = 0, flying along the axis;
- **duration**: until the projectile stops (``run.stop_when_impactor_stops``: its speed has fallen to
  ``stop_fraction`` x V_s, 3 % by default, when 99.9 % of its kinetic energy is spent), at most ``duration_factor`` x core
  depth / V_s (a projectile slowing uniformly to rest within the core takes 2 x depth / V_s); a projectile still moving down at the end, or whose tip came within ``core_margin`` of the
  core's bottom, means the core was too shallow: the shot is rerun with the core ``core_growth`` times deeper (up to
  the target's length less two elements, at most ``max_tries`` runs, 1 by default; each earlier try's run is kept as
  ``shot_V_tryN/``; a shot whose last try did not hold gives a lower bound). The measured DOP
  is not used to size anything.

Figures (summary.json): ``source``, ``measurements`` (one per shot: ``{quantity, unit, measured, simulated,
relative_difference}``, the DESIGN keys of an experiment study), and per shot the run's wall time, the core that
held it, the projectile's residual velocity, the largest FE stress over f_t, broken links. ``dop.png``: measured and
simulated DOP against V_s; ``shot_V/deceleration.png``: the tip's depth and velocity against time.
"""

from __future__ import annotations

import json
from pathlib import Path

from femdem.errors import InputError
from femdem.studies.experiment import calibrate_concrete, check_concrete_options
from femdem.studies.options import OPTION_TYPES, with_defaults

DESCRIPTION = ("ogive projectiles into plain concrete: depth of penetration against Forrestal et al. 1994's "
               "measurements")

SOURCE = {"authors": "M.J. Forrestal, B.S. Altman, J.D. Cargile, S.J. Hanchak",
          "title": "An empirical equation for penetration depth of ogive-nose projectiles into concrete targets",
          "journal": "International Journal of Impact Engineering 15(4) 395-405", "year": 1994,
          "table": "Leppaenen, Nordic Concrete Research 30 (2003), Table 2 (after Forrestal et al. 1994)"}

#: the measured shots: striking velocity [m/s], projectile mass [kg], the concrete's f_c [Pa], measured DOP [m],
#: the target cylinder's diameter and length [m]
SHOTS = {277: (0.906, 35.2e6, 0.173, 1.37, 0.76), 499: (0.912, 33.5e6, 0.480, 1.37, 0.76),
         642: (0.905, 34.7e6, 0.620, 1.22, 1.83), 800: (0.904, 32.4e6, 0.958, 1.22, 1.83)}
PROJECTILE = {"diameter": 0.0269, "length": 0.2424, "crh": 2.0, "young": 200e9, "poisson": 0.3}
DENSITY = 2370.0
#: the speed at which the first try's core is `core_depth` deep; at V_s it is core_depth (V_s / 277 m/s)^2 deep
REFERENCE_SPEED = 277.0

#: the full study: the 277 m/s shot (the others' cores cost more than the study's 30 minutes here: --set shots=...),
#: one try (a deeper core's rerun doubles the cost: --set max_tries=N), the core 0.45 m deep (a 0.3 m core let the
#: projectile reach within 0.05 m of its bottom, 2026-12-21)
FULL = {"shots": "277", "radius": 4e-3, "spread": 0.25, "seed": 1, "elem_size": 0.02, "core_width": 0.2,
        "core_depth": 0.45, "core_margin": 0.05, "core_growth": 1.6, "layers": 2, "friction": 0.1,
        "friction_angle": 0.0, "rate_dependence": "mc2010-low", "moment_limit": False, "duration_factor": 3.0,
        "params": "",
        "frames": 6, "scale": 1.0, "quick_calibration": False, "growth": 1.2, "max_elem_factor": 4.0,
        "max_tries": 1, "stop_fraction": 0.03}
#: the test version: the 277 m/s shot on a target and a projectile scaled by 0.25 (so the same model, smaller),
#: a quick calibration, a short duration
QUICK = dict(FULL, shots="277", radius=3e-3, elem_size=0.02, scale=0.25, core_depth=0.3,
             duration_factor=0.6, frames=2, quick_calibration=True)


def add_arguments(parser):
    pass


def run(outdir: Path, *, quick: bool, options: dict, args=None) -> dict:
    return penetration_study(Path(outdir), parse_options(options, quick))


def parse_options(options: dict, quick: bool) -> dict:
    out = with_defaults(options, QUICK if quick else FULL, OPTION_TYPES)
    try:
        out["shot_list"] = [int(s) for s in str(out["shots"]).split(",") if s.strip()]
    except ValueError:
        raise InputError(f"--set shots={out['shots']}: must be a comma-separated list of {sorted(SHOTS)}") from None
    bad = [s for s in out["shot_list"] if s not in SHOTS]
    if bad or not out["shot_list"]:
        raise InputError(f"--set shots={out['shots']}: the measured shots are {', '.join(map(str, SHOTS))} m/s")
    for key in ("radius", "elem_size", "core_width", "core_depth", "duration_factor", "scale"):
        if not out[key] > 0:
            raise InputError(f"--set {key}={out[key]}: must be > 0")
    if int(out["max_tries"]) < 1:
        raise InputError(f"--set max_tries={out['max_tries']}: must be >= 1")
    if not out["core_growth"] > 1:
        raise InputError(f"--set core_growth={out['core_growth']}: must be > 1")
    if not 0 <= out["stop_fraction"] < 1:
        raise InputError(f"--set stop_fraction={out['stop_fraction']}: must be in [0, 1)")
    if out["friction"] < 0 or out["core_margin"] < 0 or int(out["layers"]) < 1:
        raise InputError("--set friction, core_margin: must be >= 0; layers: >= 1")
    check_concrete_options(out)
    return out


def calibrate_shot(outdir: Path, fc: float, opts: dict) -> str:
    """The shot's DEM parameters (a PARAMS.toml in `outdir`): `femdem calibrate` on f_c with E and f_t from
    EN 1992-1-1 (or the `params` option's file)."""
    if opts["params"]:
        return opts["params"]
    from femdem.materials.concrete import eurocode2_estimates

    young, ft = eurocode2_estimates(fc)
    return calibrate_concrete(outdir / f"params_fc{fc / 1e6:.1f}.toml", young=young, tensile=ft, compressive=fc,
                              density=DENSITY, opts=opts,
                              what=f"f_c {fc / 1e6:.1f} MPa (E {young / 1e9:.1f} GPa, f_t {ft / 1e6:.2f} MPa from "
                                   "EN 1992-1-1 Table 3.1)")


def shot_case(speed: int, opts: dict, params: str, core_depth: float) -> dict:
    """The coupled case of one shot (TOML layout)."""
    from femdem.materials.concrete import eurocode2_estimates

    mass, fc, _, diameter, length = SHOTS[speed]
    k = opts["scale"]
    side, H = round(k * diameter, 9), round(k * length, 9)
    c = round(0.5 * side, 9)
    w, h, n = 0.5 * k * opts["core_width"], opts["elem_size"], int(opts["layers"])
    young, _ = eurocode2_estimates(fc)
    core_lo, core_hi = [round(c - w, 9), round(c - w, 9), round(H - core_depth, 9)], [round(c + w, 9),
                                                                                      round(c + w, 9), H]
    pad = n * h
    pack_lo = [round(core_lo[0] - pad, 9), round(core_lo[1] - pad, 9), round(max(0.0, core_lo[2] - pad), 9)]
    pack_hi = [round(core_hi[0] + pad, 9), round(core_hi[1] + pad, 9), H]
    proj = {key: (round(k * v, 9) if key in ("diameter", "length") else v) for key, v in PROJECTILE.items()}
    return {
        "dem": {"params": params, "packing": {"region": {"shape": "box", "lo": pack_lo, "hi": pack_hi},
                                              "radius": opts["radius"], "spread": opts["spread"],
                                              "seed": opts["seed"]}},
        "fem": {"box": {"lo": [0.0, 0.0, 0.0], "hi": [side, side, H], "elem_size": h,
                        "fine": {"lo": [max(0.0, round(v - (n + 2) * h, 9)) for v in core_lo],
                                 "hi": [min(side, round(v + (n + 2) * h, 9)) for v in core_hi[:2]] + [H]},
                        "growth": opts["growth"], "max_elem_size": round(opts["max_elem_factor"] * h, 9)},
                "young": young, "poisson": 0.2, "density": DENSITY},
        "coupling": {"region": {"shape": "box", "lo": core_lo, "hi": core_hi}, "layers": n, "multiplier": "exact",
                     "substeps": "auto"},
        "impactor": dict(shape="ogive", mass=round(mass * k ** 3, 12), position=[c, c, round(H + 1e-3 * k, 9)],
                         velocity=[0.0, 0.0, -float(speed)], law="hertz", friction=opts["friction"], **proj),
        "supports": [{"name": "rear", "region": {"shape": "box", "lo": [-1.0, -1.0, -1.0],
                                                 "hi": [side + 1.0, side + 1.0, 1e-6]}, "fixed": ["z"]}],
        "output": {"frames": opts["frames"]},
        "run": {"duration": opts["duration_factor"] * core_depth / speed, "stop_when_impactor_stops": True,
                "stop_speed": round(opts["stop_fraction"] * speed, 9)},
    }


def run_shot(outdir: Path, speed: int, opts: dict, params: str) -> dict:
    """One shot, its core deepened until it holds the projectile (module docstring)."""
    from femdem.case.load import load_case
    from femdem.case.resolved import to_toml
    from femdem.case.run import run_case
    from femdem.io.history import read_history

    k = opts["scale"]
    H = k * SHOTS[speed][4]
    limit = H - 2.0 * opts["elem_size"]
    depth = min(k * opts["core_depth"] * (speed / REFERENCE_SPEED) ** 2, limit)
    tries = []
    folder = outdir / f"shot_{speed}"
    while True:
        case = shot_case(speed, opts, params, round(depth, 9))
        if folder.exists():          # the last try's run, kept beside: shot_V_try1, shot_V_try2, ...
            folder.rename(outdir / f"shot_{speed}_try{len(tries)}")
        path = outdir / f"shot_{speed}.toml"
        path.write_text(to_toml(case, header=f"femdem study penetration: the {speed} m/s shot"))
        print(f"shot {speed} m/s: DE core {depth:.3g} m deep")
        summary = run_case(load_case(path), folder)
        path.unlink()
        h = read_history(folder / "history.csv")
        tip = h["impactor_z"]
        vz = h["impactor_vz"]
        dop = float(H - tip.min())
        bottom_gap = float(tip.min() - (H - depth))
        stopped = bool(-vz[-1] <= opts["stop_fraction"] * speed + 1e-12)
        tries.append({"core_depth": depth, "dop": dop, "stopped": stopped, "tip_above_core_bottom": bottom_gap,
                      "wall_seconds": summary["wall_seconds"]})
        held = stopped and bottom_gap >= k * opts["core_margin"]
        if held or depth >= limit - 1e-12 or len(tries) >= opts["max_tries"]:
            break
        depth = min(depth * opts["core_growth"], limit)
    _plot_shot(folder / "deceleration.png", h, H, speed, measured=k * SHOTS[speed][2])
    cp = summary["coupled"]
    return {"speed": speed, "dop": dop, "held": held, "stopped": stopped, "core_depth": depth, "tries": tries,
            "residual_velocity": float(vz[-1]), "min_velocity": float(vz.min()),
            "wall_seconds": summary["wall_seconds"], "steps": summary["steps"], "dt": summary["dt"],
            "spheres": cp["dem"]["n_particles"], "fe_elements": cp["fem"]["n_elems"],
            "broken_links": cp["dem"]["broken_links"], "substeps": cp["coupling"]["substeps"],
            "fe_stress_ratio_max": cp["coupling"]["fe_stress_ratio_max"],
            "overlap_stress_ratio_max": cp["coupling"]["overlap_stress_ratio_max"],
            "max_contact_force": cp["impactor"]["max_contact_force"],
            "final_velocity": cp["impactor"]["velocity"],
            "warnings": cp.get("warnings", [])}


def penetration_study(outdir: Path, opts: dict) -> dict:
    from femdem.io.output import write_summary

    outdir.mkdir(parents=True, exist_ok=True)
    shots, measurements = {}, []
    k = opts["scale"]
    for speed in opts["shot_list"]:
        mass, fc, measured, _, _ = SHOTS[speed]
        params = calibrate_shot(outdir, fc, opts)
        shots[str(speed)] = shot = run_shot(outdir, speed, opts, params)
        shot["params"] = Path(params).name if not opts["params"] else params
        simulated = shot["dop"] / k
        measurements.append({"quantity": f"depth of penetration at {speed} m/s", "unit": "m",
                             "measured": measured, "simulated": simulated,
                             "relative_difference": (simulated - measured) / measured,
                             "bound": None if shot["held"] else "lower (the projectile was not stopped in the core)"})
        print(json.dumps(measurements[-1]))
    summary = {"source": SOURCE, "measurements": measurements, "shots": shots,
               "max_abs_relative_difference": max(abs(m["relative_difference"]) for m in measurements),
               "options": {key: v for key, v in opts.items() if key != "shot_list"}}
    _plot_dop(outdir / "dop.png", measurements)
    write_summary(outdir, summary)
    return summary


def _plot_shot(path: Path, h: dict, H: float, speed: int, measured: float | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
    t = h["time"] * 1e3
    ax[0].plot(t, (H - h["impactor_z"]) * 1e3, label="femdem")
    if measured is not None:
        ax[0].axhline(measured * 1e3, color="k", ls="--", label="measured DOP (Forrestal et al. 1994)")
        ax[0].legend(loc="lower right")
    ax[0].set(xlabel="time [ms]", ylabel="tip depth below the front face [mm]", title=f"{speed} m/s")
    ax[1].plot(t, -h["impactor_vz"])
    ax[1].set(xlabel="time [ms]", ylabel="projectile velocity [m/s]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_dop(path: Path, measurements: list) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    v = [int(m["quantity"].split()[-2]) for m in measurements]
    fig, ax = plt.subplots(figsize=(5, 3.8))
    ax.plot(v, [m["measured"] for m in measurements], "ko", label="measured (Forrestal et al. 1994)")
    ax.plot(v, [m["simulated"] for m in measurements], "rs", label="femdem")
    ax.set(xlabel="striking velocity [m/s]", ylabel="depth of penetration [m]", xlim=(0, 900), ylim=(0, None))
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
