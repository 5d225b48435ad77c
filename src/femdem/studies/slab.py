r"""``femdem study slab``: a rock impact on a concrete slab, coupled FE/DE against pure DEM (seed §4.2).

A plain-concrete slab (length x width x thickness, the built-in C30/37 DEM calibration, `femdem.materials.builtin`)
simply supported on two strips along its short edges (the FE nodes of the bottom face within `support` of the
edge, and in the pure-DEM model the spheres there whose centre is within one mean radius of the bottom face,
held vertically), hit at its centre by a rigid sphere (Hertz contact, `femdem.contact`). Two models of the same
slab, run one after the other in this process for the same simulated time:

- **coupled**: a DE core under the impact point (the default of `[coupling]`: through the thickness, half-width
  `core_factor` x (impactor radius + thickness)), an overlap of `layers` FE element layers, hex8 FE elsewhere;
- **pure DEM**: the whole slab in spheres.

The spheres are one packing of the whole slab (`femdem.dem.packing.pack_region`, written as ``packing.txt``): the
pure-DEM model takes all of them, the coupled model those of the core and the overlap, so the two meet the
impactor with the same spheres. Monitored points (``[[output.monitors]]``): ``back``, the back face under the
impact (in the DE core of both), and ``half``, the back face half-way from the impact to a support (in the FE
zone of the coupled model). Figures (summary.json):

- ``speedup`` = ``dem_seconds`` / ``coupled_seconds`` (wall time of each run's step loop, same simulated time;
  the pure-DEM run goes first, so on a fresh install the shared kernels' compilation falls on it);
- ``displacement_difference`` = ||u_c - u_d|| / ||u_d|| over the vertical displacement histories of both points
  (coupled interpolated at the pure-DEM history times), and the same per point;
- ``impactor_velocity_difference`` = ||v_c - v_d|| / ||v_d|| over the impactor's vertical velocity history;
- ``fe_stress_ratio_max``: the largest principal stress of any FE element over the concrete tensile strength
  (above 1 the coupled run warns: the FE zone would crack, the DE core was too small).

Outputs: ``coupled/`` and ``dem/`` (each a complete `femdem run` folder: case.toml, history.csv, ParaView series,
summary.json), ``displacement.png`` (the histories of both models overlaid, like the seed's Fig. 3),
``damage.png`` (broken-link share of the spheres on the back face and on a cut through the impact axis, both
models), summary.json.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from femdem.errors import InputError
from femdem.studies.options import OPTION_TYPES, with_defaults

DESCRIPTION = "rock impact on a concrete slab: coupled FE/DE against pure DEM (seed §4.2), speedup and agreement"

#: the full study: a 2.0 x 1.4 x 0.08 m slab of about 450 000 spheres (r = 4 mm; 10 across the thickness), hit at
#: 5 m/s by a 0.72 kg rock of radius 40 mm, 1.5 ms of impact (contact and the first flexural response)
FULL = {"length": 2.0, "width": 1.4, "thickness": 0.08, "radius": 4e-3, "spread": 0.25, "seed": 1,
        "elem_size": 0.02, "impactor_radius": 0.04, "impactor_density": 2700.0, "speed": 5.0,
        "core_factor": 1.0, "layers": 2, "multiplier": "exact", "duration": 1.5e-3, "support": 0.02, "frames": 10,
        "substeps": 1, "params": "", "incompatible_modes": False}
#: the test version: a 0.4 x 0.2 x 0.04 m slab of about 17 000 spheres, 0.2 ms
QUICK = {"length": 0.4, "width": 0.2, "thickness": 0.04, "radius": 3e-3, "spread": 0.25, "seed": 1,
         "elem_size": 0.01, "impactor_radius": 0.015, "impactor_density": 2700.0, "speed": 8.0,
         "core_factor": 1.0, "layers": 2, "multiplier": "exact", "duration": 2e-4, "support": 0.01, "frames": 4,
         "substeps": 1, "params": "", "incompatible_modes": False}


def demo_case() -> dict:
    """The coupled model of the full study with the spheres generated in the DE core and the overlap only (the
    case of `femdem demo` and ``examples/slab_impact.toml``)."""
    case = slab_case(FULL, "coupled")
    case["output"]["frames"] = 15
    return case


def add_arguments(parser):
    pass


def parse_options(options: dict, quick: bool) -> dict:
    return check_options(with_defaults(options, QUICK if quick else FULL, OPTION_TYPES))


def check_options(out: dict) -> dict:
    """One-line errors for slab options out of range (also those of `femdem.studies.adaptive`)."""
    for key in ("length", "width", "thickness", "radius", "elem_size", "impactor_radius", "impactor_density",
                "speed", "core_factor", "duration", "support"):
        if not out[key] > 0:
            raise InputError(f"--set {key}={out[key]}: must be > 0")
    from femdem.coupling import MULTIPLIERS

    if out["multiplier"] not in MULTIPLIERS:
        raise InputError(f"--set multiplier={out['multiplier']}: must be one of {', '.join(MULTIPLIERS)}")
    if int(out["layers"]) < 0 or int(out["frames"]) < 1:
        raise InputError(f"--set layers={out['layers']} / frames={out['frames']}: layers must be >= 0, frames >= 1")
    if out["thickness"] < 4 * out["radius"]:
        raise InputError(f"--set thickness={out['thickness']:g}: must be >= 4 radius (two sphere layers)")
    if out["params"]:
        from femdem.materials.params_file import read_params

        path = Path(out["params"]).expanduser().resolve()
        read_params(path)                  # a missing or bad file: one line before any packing
        out["params"] = str(path)
    return out


def slab_case(opts: dict, kind: str, packing: str | None = None) -> dict:
    """The case of the slab as a dict (TOML layout): ``kind`` is ``coupled`` or ``dem``. `packing`: a packing
    file of the whole slab; without it the spheres are generated in the core and overlap only (coupled) or in
    the whole slab (dem)."""
    L, W, T = opts["length"], opts["width"], opts["thickness"]
    R, r = opts["impactor_radius"], opts["radius"]
    cx, cy = round(0.5 * L, 9), round(0.5 * W, 9)
    gap = 0.05 * r
    case: dict = {"dem": {"packing": {}}}
    if opts.get("params"):
        case["dem"]["params"] = opts["params"]      # both models' DEM micro parameters (PARAMS.toml)
    if packing is not None:
        case["dem"]["packing"]["file"] = packing
    else:
        if kind == "coupled":
            half = opts["core_factor"] * (R + T) + opts["layers"] * opts["elem_size"]
            lo, hi = [round(cx - half, 9), round(cy - half, 9), 0.0], [round(cx + half, 9), round(cy + half, 9), T]
        else:
            lo, hi = [0.0, 0.0, 0.0], [L, W, T]
        case["dem"]["packing"] = {"region": {"shape": "box", "lo": lo, "hi": hi}, "radius": r,
                                  "spread": opts["spread"], "seed": opts["seed"]}
    if kind == "coupled":
        case["fem"] = {"box": {"lo": [0.0, 0.0, 0.0], "hi": [L, W, T], "elem_size": opts["elem_size"]},
                       "young": 34e9, "poisson": 0.2, "density": 2400.0}
        if opts.get("incompatible_modes"):
            case["fem"]["incompatible_modes"] = True
        case["coupling"] = {"layers": opts["layers"], "multiplier": opts["multiplier"],
                            "core_factor": opts["core_factor"]}
        if opts.get("substeps", 1) != 1:
            case["coupling"]["substeps"] = opts["substeps"]
    case["impactor"] = {"radius": R, "density": opts["impactor_density"], "position": [cx, cy, round(T + R + gap, 9)],
                        "velocity": [0.0, 0.0, -opts["speed"]]}
    s = opts["support"]
    zs = 1.0 * r          # the spheres of the bottom layer; the FE nodes of the bottom face
    case["supports"] = [
        {"name": "left", "region": {"shape": "box", "lo": [-1.0, -1.0, -1.0], "hi": [s, W + 1.0, zs]},
         "fixed": ["z"]},
        {"name": "right", "region": {"shape": "box", "lo": [L - s, -1.0, -1.0], "hi": [L + 1.0, W + 1.0, zs]},
         "fixed": ["z"]}]
    case["output"] = {"frames": opts["frames"], "monitors": [
        {"name": "back", "point": [cx, cy, r]},
        {"name": "half", "point": [round(0.25 * L, 9), cy, r]}]}
    case["run"] = {"duration": opts["duration"]}
    return case


def run(outdir: Path, *, quick: bool, options: dict, args=None) -> dict:
    return slab_study(Path(outdir), parse_options(options, quick))


def _run(case: dict, folder: Path, name: str, header: str) -> dict:
    from femdem.case.load import load_case
    from femdem.case.resolved import to_toml
    from femdem.case.run import run_case

    path = folder / f"{name}.toml"
    path.write_text(to_toml(case, header=header))
    summary = run_case(load_case(path), folder / name)
    path.unlink()
    return summary


def pack_slab(outdir: Path, opts: dict):
    """One packing of the whole slab, written as ``outdir/packing.txt`` (the studies' models share it)."""
    from femdem.dem.packing import pack_region
    from femdem.dem.regions import Box
    from femdem.dem.packing_file import write_packing

    outdir.mkdir(parents=True, exist_ok=True)
    L, W, T = opts["length"], opts["width"], opts["thickness"]
    print(f"slab {L} x {W} x {T} m: packing the spheres")
    pk = pack_region(Box((0.0, 0.0, 0.0), (L, W, T)), opts["radius"], opts["spread"], seed=opts["seed"])
    write_packing(outdir / "packing.txt", pk.particle_x, pk.particle_radius,
                  header=f"slab {L} x {W} x {T} m, radius {opts['radius']}, spread {opts['spread']}, "
                         f"seed {opts['seed']}")
    return pk


def slab_study(outdir: Path, opts: dict) -> dict:
    from femdem.io.output import write_summary

    pk = pack_slab(outdir, opts)
    runs = {}
    # pure DEM first: on a fresh install the shared DEM kernels compile in its step loop (numba caches them
    # for later runs), which can only lower the reported speedup
    for kind in ("dem", "coupled"):
        print(f"{kind} model")
        runs[kind] = _run(slab_case(opts, kind, packing="packing.txt"), outdir, kind,
                          header=f"femdem study slab: the {kind} model")
    summary = compare(outdir, runs, opts)
    summary["spheres_total"] = len(pk.particle_radius)
    write_summary(outdir, summary)
    return summary


def _history(folder: Path) -> dict:
    import csv

    with open(folder / "history.csv") as fh:
        rows = list(csv.DictReader(row for row in fh if not row.startswith("#")))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def relative_l2(a: np.ndarray, b: np.ndarray) -> float:
    """||a - b|| / ||b||."""
    nb = float(np.linalg.norm(b))
    return float(np.linalg.norm(a - b) / nb) if nb > 0 else math.inf


def compare(outdir: Path, runs: dict, opts: dict) -> dict:
    """The figures of the study from the two run folders (see the module docstring); writes the plots."""
    hc, hd = _history(outdir / "coupled"), _history(outdir / "dem")
    t = hd["time"]

    def at_dem_times(key):
        return np.interp(t, hc["time"], hc[key])

    per_point = {}
    uc_all, ud_all = [], []
    for name in ("back", "half"):
        key = f"{name}_disp_z"
        uc, ud = at_dem_times(key), hd[key]
        per_point[name] = relative_l2(uc, ud)
        uc_all.append(uc)
        ud_all.append(ud)
    vc, vd = at_dem_times("impactor_vz"), hd["impactor_vz"]
    sc, sd = runs["coupled"], runs["dem"]
    cp = sc["coupled"]
    summary = {
        "speedup": sd["wall_seconds"] / sc["wall_seconds"],
        "coupled_seconds": sc["wall_seconds"], "dem_seconds": sd["wall_seconds"],
        "displacement_difference": relative_l2(np.concatenate(uc_all), np.concatenate(ud_all)),
        "displacement_difference_per_point": per_point,
        "impactor_velocity_difference": relative_l2(vc, vd),
        "peak_back_displacement": {"coupled": float(-uc_all[0].min()), "dem": float(-ud_all[0].min())},
        "peak_half_displacement": {"coupled": float(-uc_all[1].min()), "dem": float(-ud_all[1].min())},
        "impactor_final_velocity": {"coupled": float(vc[-1]), "dem": float(vd[-1])},
        "steps": {"coupled": sc["steps"], "dem": sd["steps"]}, "dt": {"coupled": sc["dt"], "dem": sd["dt"]},
        "spheres": {"coupled": cp["dem"]["n_particles"], "dem": sd["dem"]["n_particles"]},
        "links": {"coupled": cp["dem"]["n_links"], "dem": sd["dem"]["n_links"]},
        "fe_elements": cp["fem"]["n_elems"], "coupled_spheres": cp["coupling"]["coupled_spheres"],
        "substeps": cp["coupling"]["substeps"],
        "broken_links": {"coupled": cp["dem"]["broken_links"], "dem": sd["dem"]["broken_links"]},
        "fe_stress_ratio_max": cp["coupling"]["fe_stress_ratio_max"],
        "overlap_stress_ratio_max": cp["coupling"]["overlap_stress_ratio_max"],
        "warnings": cp.get("warnings", []),
        "duration": opts["duration"], "options": {k: v for k, v in opts.items()},
    }
    for w in summary["warnings"]:
        print(w)
    _plot_histories(outdir / "displacement.png", t, hc, hd, opts)
    plot_damage(outdir / "damage.png", [("pure DEM", outdir / "dem"), ("coupled (DE core + overlap)",
                                                                        outdir / "coupled")], opts)
    print(json.dumps({k: summary[k] for k in ("speedup", "coupled_seconds", "dem_seconds",
                                              "displacement_difference", "impactor_velocity_difference")}))
    return summary


def _plot_histories(path: Path, t, hc, hd, opts) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for ax, name, label in ((axes[0], "back", "back face under the impact (DE core)"),
                            (axes[1], "half", "half-way to the support (FE zone of the coupled model)")):
        ax.plot(hd["time"] * 1e3, hd[f"{name}_disp_z"] * 1e3, "k-", label="pure DEM")
        ax.plot(hc["time"] * 1e3, hc[f"{name}_disp_z"] * 1e3, "C3--", label="coupled FE/DE")
        ax.set(xlabel="time [ms]", ylabel="vertical displacement [mm]", title=label)
        ax.title.set_fontsize(9)
        ax.legend()
    axes[2].plot(hd["time"] * 1e3, hd["impactor_vz"], "k-", label="pure DEM")
    axes[2].plot(hc["time"] * 1e3, hc["impactor_vz"], "C3--", label="coupled FE/DE")
    axes[2].set(xlabel="time [ms]", ylabel="impactor velocity [m/s]", title="impactor")
    axes[2].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def last_particles(folder: Path):
    """Points (reference positions + displacement) and damage of the last particles frame of a run folder."""
    import xml.etree.ElementTree as ET

    import meshio

    files = [ds.get("file") for ds in ET.parse(folder / "particles.pvd").getroot().iter("DataSet")]
    m = meshio.read(folder / files[-1])
    x0 = m.points - m.point_data["displacement"]
    return x0, m.point_data["damage"], m.point_data["radius"]


def plot_damage(path: Path, runs, opts) -> None:
    """Share of broken links of the spheres at the end of each run (`runs`: (label, run folder) pairs), on the
    back face (centres within 1.5 mean radii of it) and on a cut through the impact axis (y = W/2)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    L, W, T, r = opts["length"], opts["width"], opts["thickness"], opts["radius"]
    n = len(runs)
    fig, axes = plt.subplots(2, n, figsize=(6 * n, 7.5), squeeze=False, gridspec_kw={"height_ratios": [3, 1]})
    for col, (label, folder) in enumerate(runs):
        x0, dmg, _ = last_particles(folder)
        back = x0[:, 2] < 1.5 * r
        cut = np.abs(x0[:, 1] - 0.5 * W) < 1.5 * r
        ax = axes[0, col]
        half = min(0.5 * L, 0.5 * W, 4.0 * (opts["impactor_radius"] + T))    # around the impact point
        sc = ax.scatter(x0[back, 0], x0[back, 1], c=dmg[back], s=4, cmap="inferno_r", vmin=0, vmax=1)
        ax.set(xlim=(0.5 * L - half, 0.5 * L + half), ylim=(0.5 * W - half, 0.5 * W + half), aspect="equal",
               xlabel="x [m]", ylabel="y [m]",
               title=f"{label}: back face, {int(np.count_nonzero(dmg > 0))} damaged spheres in all")
        ax.title.set_fontsize(9)
        ax = axes[1, col]
        ax.scatter(x0[cut, 0], x0[cut, 2], c=dmg[cut], s=3, cmap="inferno_r", vmin=0, vmax=1)
        ax.set(xlim=(0.5 * L - 3 * T, 0.5 * L + 3 * T), ylim=(0, T), aspect="equal", xlabel="x [m]",
               ylabel="z [m]", title="cut through the impact axis (y = W/2), 6 thicknesses around it")
        ax.title.set_fontsize(9)
    fig.colorbar(sc, ax=axes, shrink=0.6, label="share of broken links")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_run(path: Path, folder: Path) -> None:
    """The monitored displacements and the impactor velocity of one run folder."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = _history(folder)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for name, style in (("back", "C3-"), ("half", "C0-")):
        if f"{name}_disp_z" in h:
            axes[0].plot(h["time"] * 1e3, h[f"{name}_disp_z"] * 1e3, style, label=name)
    axes[0].set(xlabel="time [ms]", ylabel="vertical displacement [mm]", title="monitored points")
    axes[0].legend()
    axes[1].plot(h["time"] * 1e3, h["impactor_vz"], "k-")
    axes[1].set(xlabel="time [ms]", ylabel="impactor velocity [m/s]", title="impactor")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
