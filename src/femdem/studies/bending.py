"""``femdem study bending``: the flexural stiffness of a DEM strip against the continuum at the calibrated E.

Question: the coupled slab's FE far field has the calibrated E = 34 GPa; does the DEM slab it stands for bend like
it, with 5, 10, 20 spheres across its depth (40: ``--set across=40 length=0.4 width=0.04``, a strip of 170 000
spheres; the 0.8 m one would hold 690 000, beyond this machine's memory for the static solve)? And where does a
difference come from?

Set-up (static, linear: one solve of the intact link network per model, `femdem.dem.stiffness`): a strip
L x W x T = 0.8 x 0.08 x 0.08 m in four-point bending, free of supports that could concentrate stress: P/2 down
on the top face within `band` of L/4 and of 3L/4, reactions up on the bottom face within `support` of each end,
sized so that forces and moments balance exactly; the rigid motions are held by 3-2-1 pins at three bottom
corners, which carry no force. Between the loads the moment M is constant; the figure is the flexural modulus

    E_b = M / (kappa I),     kappa = 2 c of the least-squares fit u_z = a + b x + c x^2 over every point of the
                             section in the zone |x - L/2| <= L/4 - 1.25 T,   I = W T^3 / 12

which is E exactly for a linear elastic continuum (Saint-Venant's pure bending): hex8 at h = T/4, T/8, T/16 at the
calibrated E and nu, plain and with incompatible modes (`femdem.fem.incompatible`), checks the protocol against
that closed form, and the finest incompatible-mode mesh is the reference; the DEM strips are packed with radius
T / (2 N), N spheres across.

`stiffness_ratio` = E_b of the DEM / E_b of converged hex8 (1: the DEM bends like the continuum; < 1: softer), for
four parameter sets of `femdem.materials.builtin`: the built-in calibration (`DEFAULT_PARAMS`), the one
calibrated with the free-surface correction and E on a gauge over the specimen's middle (`SURFACE_PARAMS`,
`femdem calibrate --surface-factor auto --modulus gauge`: `surface_stiffness_ratio`) and with the correction and
E between the platens (`SURFACE_PLATENS_PARAMS`: `surface_platens_stiffness_ratio`), and with the correction's c
from the condition that the calibration specimen bends at its axial modulus, E on a gauge
(`SURFACE_FLEXURAL_PARAMS`, `femdem calibrate --surface-factor flexural --modulus gauge`:
`surface_flexural_stiffness_ratio`).

The causes, separated:
- *calibration specimen's size*: the static E of a T x T x 2T prism with the same N across, between the platens
  (`uniaxial_young`) and on a gauge over its middle (`uniaxial_young_gauge`: the end zones at the platens do not
  enter it), against the 34 GPa that calibration gave its 12-across specimen, and the strip's stiffness
  had the calibration been done on that prism (`deep_calibration_stiffness_ratio`: E_DE scaled by 34 GPa / E(N),
  exact since the static response is linear in E_DE);
- *surface layer's missing links*: the gauge E(N) fitted by E_inf (1 - a / N)^2 (a free face softer by a layer of a
  radii); the bending stiffness that layer alone predicts, (E_inf / E) (1 - a / N)^4 (the section with a layer
  of a R gone on every face), beside the measured one;
- *packing's wall effect*: the solid fraction against the distance from a face (`wall_profile`), and a strip
  whose sphere centres fill the body (cut from a packing of a larger box, spheres kept where their centre is
  inside: no wall-ordered layer, no missing band) (`cut_stiffness_ratio`).

Outputs: summary.json, bending.csv (one row per model), bending.png.
"""

from __future__ import annotations

import csv
import itertools
import math
import time
from pathlib import Path

import numpy as np

from femdem.errors import InputError
from femdem.studies.options import with_defaults

DESCRIPTION = "flexural stiffness of a DEM strip against hex8 FE at the calibrated E, 5 to 40 spheres across"
HEADLINE = ("surface_flexural_stiffness_ratio", "surface_stiffness_ratio", "uniaxial_young")

FULL = {"length": 0.8, "width": 0.08, "thickness": 0.08, "across": "5,10,20", "prism_across": "5,10,20",
        "fe_divisions": "4,8,16", "spread": 0.25, "seed": 1, "young": 34e9, "poisson": 0.2, "load": 1000.0,
        "support": 0.02, "band": 0.01, "zone_margin": 1.25, "cut": True}
QUICK = dict(FULL, across="5,8", prism_across="5,8", fe_divisions="4,8")


def add_arguments(parser):
    pass


def _ints(raw: str, key: str) -> list[int]:
    try:
        out = [int(v) for v in str(raw).split(",") if v.strip()]
    except ValueError:
        raise InputError(f"--set {key}={raw}: must be comma-separated integers") from None
    if not out or min(out) < 3:
        raise InputError(f"--set {key}={raw}: must be integers >= 3 (three layers across at least)")
    return out


def parse_options(options: dict, quick: bool) -> dict:
    out = with_defaults(options, QUICK if quick else FULL)
    for key in ("length", "width", "thickness", "young", "load", "support", "band", "zone_margin"):
        if not out[key] > 0:
            raise InputError(f"--set {key}={out[key]}: must be > 0")
    if not 0 <= out["spread"] < 1:
        raise InputError(f"--set spread={out['spread']}: must be in [0, 1)")
    if not -1 < out["poisson"] < 0.5:
        raise InputError(f"--set poisson={out['poisson']}: must be in (-1, 0.5)")
    if not out["length"] > 4 * out["zone_margin"] * out["thickness"]:
        raise InputError(f"--set length={out['length']}: must be > 4 zone_margin thickness = "
                         f"{4 * out['zone_margin'] * out['thickness']:g} m (a constant-moment zone between the "
                         "loads)")
    out["across_list"] = _ints(out["across"], "across")
    out["prism_list"] = _ints(out["prism_across"], "prism_across")
    out["fe_list"] = _ints(out["fe_divisions"], "fe_divisions")
    return out


def run(outdir: Path, *, quick: bool, options: dict, args=None) -> dict:
    return bending_study(Path(outdir), parse_options(options, quick))


# ---------------------------------------------------------------------------------------------------- FE

def four_point(x: np.ndarray, top: np.ndarray, bottom: np.ndarray, opts: dict, band: float):
    """The four-point set-up on points `x` (nodes or sphere centres) with top/bottom face masks: (f_z per point,
    M at mid-span [N m], the points of the constant-moment zone). Loads P/2 down on the top face within `band` of
    L/4 and 3L/4; the reactions up on the bottom face within `support` of each end, sized so that the forces and
    their moment about y balance exactly (the loads' centroids of a packing are not symmetric)."""
    L, P, T = opts["length"], opts["load"], opts["thickness"]
    sets = {"ll": top & (np.abs(x[:, 0] - L / 4) < band), "lr": top & (np.abs(x[:, 0] - 3 * L / 4) < band),
            "sl": bottom & (x[:, 0] < opts["support"]), "sr": bottom & (x[:, 0] > L - opts["support"])}
    for name, m in sets.items():
        if not m.any():
            raise InputError(f"bending: no point under the {'load' if name[0] == 'l' else 'support'} "
                             f"({len(x)} points; widen band or support)")
    xc = {k: float(x[m, 0].mean()) for k, m in sets.items()}
    # R_l + R_r = P and R_l x_sl + R_r x_sr = P/2 (x_ll + x_lr)
    r_right = (0.5 * P * (xc["ll"] + xc["lr"]) - P * xc["sl"]) / (xc["sr"] - xc["sl"])
    r_left = P - r_right
    f = np.zeros(len(x))
    for name, force in (("ll", -0.5 * P), ("lr", -0.5 * P), ("sl", r_left), ("sr", r_right)):
        f[sets[name]] += force / sets[name].sum()
    moment = r_left * (L / 2 - xc["sl"]) - 0.5 * P * (L / 2 - xc["ll"])
    half = L / 4 - opts["zone_margin"] * T
    if half <= 0:
        raise InputError(f"bending: length {L:g} m leaves no constant-moment zone {opts['zone_margin']:g} T from "
                         "the loads (length >= 4 (1 + zone_margin) thickness)")
    zone = np.abs(x[:, 0] - L / 2) <= half
    return f, moment, zone


def curvature_modulus(x: np.ndarray, u_z: np.ndarray, zone: np.ndarray, moment: float, opts: dict) -> float:
    """E_b = M / (kappa I): kappa = 2 c of the least-squares fit u_z = a + b x + c x^2 over the zone (every point of
    the section), I = W T^3 / 12. Rigid motions do not enter kappa; in pure bending E_b = E exactly."""
    xs = x[zone, 0] - opts["length"] / 2
    A = np.stack([np.ones_like(xs), xs, xs * xs], axis=1)
    (_, _, c), *_ = np.linalg.lstsq(A, u_z[zone], rcond=None)
    inertia = opts["width"] * opts["thickness"] ** 3 / 12.0
    return float(moment / (2.0 * c * inertia))


def _pins(x: np.ndarray, opts: dict) -> list[tuple[int, tuple[int, ...]]]:
    """3-2-1 pins on the bottom corners (x, y, z at (0, 0), y, z at (L, 0), z at (0, W)): the rigid motions."""
    L, W = opts["length"], opts["width"]
    out = []
    for corner, comps in (((0.0, 0.0, 0.0), (0, 1, 2)), ((L, 0.0, 0.0), (1, 2)), ((0.0, W, 0.0), (2,))):
        out.append((int(np.argmin(np.linalg.norm(x - np.array(corner), axis=1))), comps))
    return out


def fe_flexural_modulus(opts: dict, divisions: int, *, incompatible: bool = False) -> tuple[float, int]:
    """E_b of hex8 at h = T / divisions (with incompatible modes if asked), and its element count."""
    from femdem import fem
    from femdem.fem.model import stiffness_matrix

    L, W, T = opts["length"], opts["width"], opts["thickness"]
    mesh = fem.box_mesh([0, 0, 0], [L, W, T], T / divisions)
    x = mesh.node_x
    eps = 1e-9 * L
    fz, moment, zone = four_point(x, x[:, 2] > T - eps, x[:, 2] < eps, opts, opts["band"] + eps)
    K = stiffness_matrix(fem.build_model(mesh, fem.LinearElastic(opts["young"], opts["poisson"], 2400.0),
                                         incompatible_modes=incompatible)).tocsr()
    n = 3 * len(x)
    f = np.zeros(n)
    f[2::3] = fz
    fixed = np.zeros(n, bool)
    for node, comps in _pins(x, opts):
        fixed[[3 * node + c for c in comps]] = True
    free = np.flatnonzero(~fixed)
    u = np.zeros(n)
    u[free] = _solve_fe(K[free][:, free], f[free])
    return curvature_modulus(x, u[2::3], zone, moment, opts), len(mesh.elem_nodes)


def _solve_fe(Kff, b):
    """SuperLU below 60 000 dofs, else conjugate gradients with pyamg's smoothed aggregation."""
    import scipy.sparse.linalg as spla

    from femdem.materials.virtual_tests import amg_cg

    if Kff.shape[0] < 60_000:
        return spla.spsolve(Kff.tocsc(), b)
    return amg_cg(Kff.tocsr(), b, max_coarse=500, maxiter=3000, name="bending: the FE solve")


def richardson(fe: dict) -> float | None:
    """Richardson's extrapolation of the three finest of the hex8 series {divisions: E_b} when they converge
    monotonically (the order taken from them, h halved each time), else None."""
    d3 = sorted(fe)[-3:]
    if len(d3) < 3 or any(b != 2 * a for a, b in itertools.pairwise(d3)):
        return None
    w1, w2, w3 = (fe[d] for d in d3)
    if not ((w2 - w1) * (w3 - w2) > 0 and abs(w3 - w2) < abs(w2 - w1)):
        return None
    return float(w3 + (w3 - w2) / ((w2 - w1) / (w3 - w2) - 1.0))


# ---------------------------------------------------------------------------------------------------- DEM

def strip_packing(opts: dict, across: int, *, cut: bool = False):
    """(x, r) of the strip with `across` spheres of the mean diameter across T; `cut`: spheres of a packing of a
    box 4 radii larger on every side, kept where their centre lies inside the strip."""
    from femdem.dem.packing import pack_region
    from femdem.dem.regions import Box

    L, W, T = opts["length"], opts["width"], opts["thickness"]
    radius = T / (2 * across)
    if not cut:
        pk = pack_region(Box((0, 0, 0), (L, W, T)), radius, opts["spread"], seed=opts["seed"])
        return pk.particle_x, pk.particle_radius
    m = 4 * radius
    pk = pack_region(Box((-m, -m, -m), (L + m, W + m, T + m)), radius, opts["spread"], seed=opts["seed"])
    x, r = pk.particle_x, pk.particle_radius
    keep = np.all((x >= 0) & (x <= [L, W, T]), axis=1)
    return x[keep], r[keep]


def strip_model(opts: dict, x, r):
    """The DEM model of the strip (x, r) with the built-in parameters and its free-surface layer (every face);
    `femdem.dem.model.with_params` gives it any other set on the same links."""
    from femdem.dem.model import build_model
    from femdem.dem.surface import box_inside, free_surface_spheres
    from femdem.materials.builtin import DEFAULT_PARAMS

    surface = free_surface_spheres(x, r, box_inside((0, 0, 0), (opts["length"], opts["width"], opts["thickness"])))
    return build_model(x, r, DEFAULT_PARAMS, density=2400.0, surface=surface)


def dem_flexural_modulus(opts: dict, m) -> float:
    """E_b of the DEM strip model `m` (`strip_model`), as `fe_flexural_modulus`."""
    from femdem.materials.virtual_tests import network_stiffness, solve_network

    x, r, T = m.particle_x0, m.particle_radius, opts["thickness"]
    K = network_stiffness(m).tocsr()
    rm = float(r.mean())
    layer = 1.5 * rm                  # the face layer: centres within 1.5 mean radii of the face
    fz, moment, zone = four_point(x, x[:, 2] > T - layer, x[:, 2] < layer, opts, max(opts["band"], rm))
    f = np.zeros(6 * len(x))
    f[2::6] = fz
    fixed = np.array([6 * p + c for p, comps in _pins(x, opts) for c in comps])
    u = solve_network(K, fixed, np.zeros(len(fixed)), x, load=f)
    return curvature_modulus(x, u[2::6], zone, moment, opts)


def dem_axial_modulus(opts: dict, m, K=None) -> float:
    """The axial modulus of the DEM strip model `m`: pulled by end forces on the spheres within 2 mean radii of
    each end, the strain fitted over its middle half (the pins of `dem_flexural_modulus`); `K` its
    `network_stiffness`, if the caller has it."""
    from femdem.materials.virtual_tests import network_stiffness, solve_network

    x, r, L = m.particle_x0, m.particle_radius, opts["length"]
    rm = float(r.mean())
    pull = np.zeros(6 * len(x))
    for end, sign in ((x[:, 0] < 2 * rm, -1.0), (x[:, 0] > L - 2 * rm, 1.0)):
        pull[6 * np.flatnonzero(end)] = sign / end.sum()
    fixed = np.array([6 * p + c for p, comps in _pins(x, opts) for c in comps])
    K = network_stiffness(m).tocsr() if K is None else K
    u = solve_network(K, fixed, np.zeros(len(fixed)), x, load=pull)
    mid = np.abs(x[:, 0] - L / 2) < L / 4
    strain = np.polyfit(x[mid, 0], u[6 * np.flatnonzero(mid)], 1)[0]
    return float(1.0 / (opts["width"] * opts["thickness"]) / strain)


def prism_moduli(opts: dict, across: int, sets: dict) -> tuple[dict, int]:
    """Static E of a T x T x 2T prism with `across` spheres across (its lateral faces its free-surface layer) for
    each parameter set of `sets`: {name: (E between the platens, E on a gauge over its middle)}
    (`virtual_tests.MODULI`), and its sphere count. One packing and its links for every set."""
    from femdem.dem.model import build_model, with_params
    from femdem.dem.packing import pack_region
    from femdem.dem.regions import Box
    from femdem.materials.builtin import DEFAULT_PARAMS
    from femdem.materials.calibration import specimen_surface
    from femdem.materials.virtual_tests import make_specimen, static_moduli

    T = opts["thickness"]
    lo, hi = np.zeros(3), np.array([T, T, 2 * T])
    pk = pack_region(Box(lo, hi), T / (2 * across), opts["spread"], seed=opts["seed"])
    x, r = pk.particle_x, pk.particle_radius
    base = build_model(x, r, DEFAULT_PARAMS, density=2400.0, surface=specimen_surface(x, r, lo, hi))
    spec = make_specimen(x, r, lo, hi)
    return {name: static_moduli(with_params(base, p), spec)[:2] for name, p in sets.items()}, len(x)


def wall_profile(opts: dict, x, r, across: int, bins: int = 8) -> dict:
    """Solid fraction of the strip's packing (x, r) in slices parallel to its two side faces y = 0 and y = W, by
    the distance from the face in mean radii (exact sphere-slice volumes), and the fraction at the middle."""
    L, W, T = opts["length"], opts["width"], opts["thickness"]
    rm = float(r.mean())
    edges = np.arange(bins + 1) * 0.5 * rm

    def slab_volume(c, rad, a, b):        # volume of the sphere (centre c, radius rad) between planes a < b
        lo, hi = np.clip(a - c, -rad, rad), np.clip(b - c, -rad, rad)
        return math.pi * (rad**2 * (hi - lo) - (hi**3 - lo**3) / 3.0)

    fractions = []
    for a, b in itertools.pairwise(edges):
        vol = slab_volume(x[:, 1], r, a, b) + slab_volume(x[:, 1], r, W - b, W - a)
        fractions.append(float(vol.sum() / (2 * (b - a) * L * T)))
    mid = slab_volume(x[:, 1], r, W / 2 - 2 * rm, W / 2 + 2 * rm).sum() / (4 * rm * L * T)
    return {"distance_radii": [float(0.5 * (a + b) / rm) for a, b in itertools.pairwise(edges)],
            "solid_fraction": fractions, "middle_solid_fraction": float(mid), "spheres_across": across}


def fit_wall_deficit(across: list[int], young: list[float]) -> tuple[float, float]:
    """(a, E_inf) of E(N) = E_inf (1 - a / N)^2 by least squares on sqrt(E) = sqrt(E_inf) (1 - a / N)."""
    n = np.asarray(across, float)
    s = np.sqrt(np.asarray(young, float))
    A = np.stack([np.ones_like(n), -1.0 / n], axis=1)
    (c0, c1), *_ = np.linalg.lstsq(A, s, rcond=None)
    return float(c1 / c0), float(c0**2)


# ---------------------------------------------------------------------------------------------------- study

def bending_study(outdir: Path, opts: dict) -> dict:
    from femdem.dem.model import with_params
    from femdem.materials.builtin import (
        DEFAULT_PARAMS,
        SURFACE_FLEXURAL_PARAMS,
        SURFACE_PARAMS,
        SURFACE_PLATENS_PARAMS,
        TARGET_YOUNG,
    )
    from femdem.progress import progress_bar

    t0 = time.perf_counter()
    rows = []
    fe = {}
    sets = {"builtin": DEFAULT_PARAMS, "surface": SURFACE_PARAMS, "surface_platens": SURFACE_PLATENS_PARAMS,
            "surface_flexural": SURFACE_FLEXURAL_PARAMS}
    n_tasks = 2 * len(opts["fe_list"]) + len(opts["across_list"]) * (len(sets) + bool(opts["cut"])) \
        + len(opts["prism_list"]) * len(sets)
    fe_inc = {}
    with progress_bar(n_tasks, "bending", unit="models") as bar:
        for d in opts["fe_list"]:
            for table, inc in ((fe, False), (fe_inc, True)):
                e, ne = fe_flexural_modulus(opts, d, incompatible=inc)
                table[d] = e
                rows.append({"model": "fe_incompatible" if inc else "fe", "params": "", "across": d, "count": ne,
                             "flexural_modulus": e, "stiffness_ratio": ""})
                bar.advance()
        # the reference: hex8 with incompatible modes, exact in pure bending (E to 1e-6 at any mesh); plain hex8's
        # Richardson extrapolation beside it checks the protocol
        fe_ref = fe_inc[max(fe_inc)]
        extrapolated = richardson(fe)
        stiffness = {k: [] for k in sets}
        cut = []
        profile_across = opts["across_list"][min(1, len(opts["across_list"]) - 1)]
        for n_across in opts["across_list"]:
            x, r = strip_packing(opts, n_across)
            if n_across == profile_across:
                profile = wall_profile(opts, x, r, n_across)
            base = strip_model(opts, x, r)
            for name, params in sets.items():
                e = dem_flexural_modulus(opts, with_params(base, params))
                stiffness[name].append(e / fe_ref)
                rows.append({"model": "dem", "params": name, "across": n_across, "count": len(x),
                             "flexural_modulus": e, "stiffness_ratio": e / fe_ref})
                bar.advance()
            del x, r, base
            if opts["cut"]:
                xc, rc = strip_packing(opts, n_across, cut=True)
                e = dem_flexural_modulus(opts, strip_model(opts, xc, rc))
                cut.append(e / fe_ref)
                rows.append({"model": "dem_cut", "params": "builtin", "across": n_across, "count": len(xc),
                             "flexural_modulus": e, "stiffness_ratio": e / fe_ref})
                bar.advance()
                del xc, rc
        young = {k: [] for k in sets}
        gauge = {k: [] for k in sets}
        for n_across in opts["prism_list"]:
            moduli, count = prism_moduli(opts, n_across, sets)
            for name, (e, eg) in moduli.items():
                young[name].append(e)
                gauge[name].append(eg)
                rows.append({"model": "prism", "params": name, "across": n_across, "count": count,
                             "flexural_modulus": eg, "stiffness_ratio": e / TARGET_YOUNG})
                bar.advance()
    a, e_inf = fit_wall_deficit(opts["prism_list"], gauge["builtin"]) if len(opts["prism_list"]) >= 2 else \
        (float("nan"), float("nan"))
    # calibrating on a prism as deep as the strip: E_DE scaled by E* / E_prism(N); the static response is linear
    # in E_DE at fixed alpha, so the strip's stiffness scales alike (exact)
    deep = [stiffness["builtin"][i] * TARGET_YOUNG / young["builtin"][opts["prism_list"].index(n)]
            if n in opts["prism_list"] else None for i, n in enumerate(opts["across_list"])]
    predicted = [e_inf / TARGET_YOUNG * (1.0 - a / n) ** 4 for n in opts["across_list"]]
    with (outdir / "bending.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    _plot(outdir / "bending.png", opts, stiffness, cut, predicted, gauge, deep)
    seconds = time.perf_counter() - t0
    summary = {
        "spheres_across": list(opts["across_list"]),
        "stiffness_ratio": stiffness["builtin"],
        "surface_stiffness_ratio": stiffness["surface"],
        "surface_platens_stiffness_ratio": stiffness["surface_platens"],
        "surface_flexural_stiffness_ratio": stiffness["surface_flexural"],
        "cut_stiffness_ratio": cut,
        "deep_calibration_stiffness_ratio": deep,
        "wall_deficit_stiffness_ratio": predicted,
        "fe_flexural_modulus": {str(d): e for d, e in fe.items()},
        "fe_incompatible_flexural_modulus": {str(d): e for d, e in fe_inc.items()},
        "fe_reference_flexural_modulus": fe_ref,
        "fe_extrapolated_flexural_modulus": extrapolated,
        "dem_flexural_modulus": {k: [v * fe_ref for v in vals] for k, vals in stiffness.items()},
        "prism_spheres_across": list(opts["prism_list"]),
        "uniaxial_young": {k: v for k, v in young.items()},
        "uniaxial_young_gauge": {k: v for k, v in gauge.items()},
        "calibrated_young": TARGET_YOUNG,
        "wall_deficit_radii": a,
        "wall_deficit_young_infinite": e_inf,
        "wall_profile": profile,
        "surface_factor": SURFACE_PARAMS.surface_factor,
        "surface_flexural_factor": SURFACE_FLEXURAL_PARAMS.surface_factor,
        "seconds": seconds,
        "options": {k: v for k, v in opts.items() if not k.endswith("_list")},
    }
    (outdir / "case.toml").write_text("# femdem study bending: fully resolved input\n[study]\nname = \"bending\"\n"
                                      + "".join(f"{k} = {v!r}\n" for k, v in summary["options"].items()))
    return summary


def _plot(path, opts, stiffness, cut, predicted, gauge, deep):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from femdem.materials.builtin import TARGET_YOUNG

    n = opts["across_list"]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4))
    ax.plot(n, stiffness["builtin"], "o-", label="built-in calibration")
    ax.plot(n, stiffness["surface"], "s-", label="surface factor, E on a gauge")
    ax.plot(n, stiffness["surface_platens"], "d:", label="surface factor, E between the platens")
    ax.plot(n, stiffness["surface_flexural"], "*-", label="surface factor from the flexural condition, gauge")
    if cut:
        ax.plot(n, cut, "^--", label="centres filling the strip (built-in)")
    ax.plot(n, predicted, ":", color="grey", label="surface-layer deficit alone")
    nd = [(k, d) for k, d in zip(n, deep) if d is not None]
    if nd:
        ax.plot(*zip(*nd), "v-.", label="built-in, calibrated on a prism as deep")
    ax.axhspan(0.95, 1.05, color="green", alpha=0.1)
    ax.set_xscale("log")
    ax.minorticks_off()
    ax.set_xticks(n, [str(v) for v in n])
    ax.set_xlabel("spheres across the depth")
    ax.set_ylabel("flexural modulus DEM / converged hex8 (= E)")
    ax.legend(fontsize=8)
    bx.plot(opts["prism_list"], np.array(gauge["builtin"]) / 1e9, "o-", label="built-in calibration")
    bx.plot(opts["prism_list"], np.array(gauge["surface"]) / 1e9, "s-", label="surface factor, E on a gauge")
    bx.plot(opts["prism_list"], np.array(gauge["surface_platens"]) / 1e9, "d:", label="surface factor, platens")
    bx.plot(opts["prism_list"], np.array(gauge["surface_flexural"]) / 1e9, "*-", label="surface factor, flexural")
    bx.axhline(TARGET_YOUNG / 1e9, color="grey", ls=":", label="calibrated E")
    bx.set_xscale("log")
    bx.minorticks_off()
    bx.set_xticks(opts["prism_list"], [str(v) for v in opts["prism_list"]])
    bx.set_xlabel("spheres across the prism")
    bx.set_ylabel("static E of a T x T x 2T prism, on a gauge [GPa]")
    bx.legend(fontsize=8)
    fig.suptitle(f"four-point bending of a {opts['length']:g} x {opts['width']:g} x {opts['thickness']:g} m strip")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
