"""Where a DEM strip's bending stiffness sits over its depth, and its axial modulus (docs/bending.md).

    NUMBA_NUM_THREADS=1 python benchmarks/bending_profile.py --across 10 \
        --params builtin examples/params/c30_surface.toml examples/params/c30_surface_flexural.toml

For each parameter set, on `femdem study bending`'s 0.8 x 0.08 x 0.08 m strip (seed `--seed`):
- its flexural modulus E_b in four-point bending (the study's protocol), and its axial modulus, pulled by end
  forces on the spheres within 2 R of each end, the strain fitted over the middle half;
- the links' strain energy of the bending solve (normal, shear, moment parts) between the loads, binned by the
  depth of the link's midpoint, over the continuum's 1/2 E kappa^2 (z - T/2)^2 in that band at the calibrated
  E = 34 GPa: 1 where the network is as stiff as the continuum (bands near the neutral axis carry little energy:
  their ratio is noisy).
One JSON line per set, then one per depth band.
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def main(argv=None) -> int:
    from femdem.dem.model import with_params
    from femdem.dem.stiffness import link_frames
    from femdem.materials.builtin import DEFAULT_PARAMS
    from femdem.materials.params_file import read_params
    from femdem.materials.virtual_tests import network_stiffness, solve_network
    from femdem.studies import bending

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--across", type=int, default=10)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--params", nargs="+", required=True, help="PARAMS.toml files, or builtin")
    args = p.parse_args(argv)
    opts = bending.parse_options({"seed": args.seed}, False)
    L, W, T, E = opts["length"], opts["width"], opts["thickness"], 34e9
    x, r = bending.strip_packing(opts, args.across)
    base = bending.strip_model(opts, x, r)
    rm = float(r.mean())
    fixed = np.array([6 * q + k for q, comps in bending._pins(x, opts) for k in comps])
    fz, moment, zone = bending.four_point(x, x[:, 2] > T - 1.5 * rm, x[:, 2] < 1.5 * rm, opts, max(opts["band"], rm))
    bend = np.zeros(6 * len(x))
    bend[2::6] = fz
    a, b = base.link_pairs[:, 0], base.link_pairs[:, 1]
    n, la, lb = link_frames(x, r, base.link_pairs)
    midpoint = 0.5 * (x[a] + x[b])
    half = L / 4 - opts["zone_margin"] * T - 2 * rm
    inside = np.abs(midpoint[:, 0] - L / 2) <= half
    edges = np.unique(np.concatenate([np.arange(0, 3.01 * rm, 0.5 * rm), np.linspace(3 * rm, T - 3 * rm, 5),
                                      T - np.arange(0, 3.01 * rm, 0.5 * rm)]))

    def cross(v, w):    # the skew product of link_network_stiffness: S(n) w = w x n ... written out
        return np.stack([-v[:, 2] * w[:, 1] + v[:, 1] * w[:, 2], v[:, 2] * w[:, 0] - v[:, 0] * w[:, 2],
                         -v[:, 1] * w[:, 0] + v[:, 0] * w[:, 1]], axis=1)

    for path in args.params:
        params = DEFAULT_PARAMS if path == "builtin" else read_params(path)[0]
        m = with_params(base, params)
        K = network_stiffness(m).tocsr()
        axial = bending.dem_axial_modulus(opts, m, K)
        u = solve_network(K, fixed, np.zeros(len(fixed)), x, load=bend).reshape(-1, 6)
        xs = x[zone, 0] - L / 2
        (_, _, c), *_ = np.linalg.lstsq(np.stack([np.ones_like(xs), xs, xs * xs], axis=1), u[zone, 2], rcond=None)
        kappa = 2 * c
        e_b = moment / (kappa * W * T**3 / 12)
        d = -u[a, :3] + la[:, None] * cross(n, u[a, 3:]) + u[b, :3] + lb[:, None] * cross(n, u[b, 3:])
        dn = (d * n).sum(1)
        parts = {"normal": 0.5 * m.link_kn * dn**2, "shear": 0.5 * m.link_ks * ((d * d).sum(1) - dn**2),
                 "moment": 0.5 * m.link_kr * ((u[b, 3:] - u[a, 3:]) ** 2).sum(1)}
        print(json.dumps({"params": str(path), "across": args.across, "seed": args.seed, "spheres": len(x),
                          "flexural_modulus/E": e_b / E, "axial_modulus/E": axial / E}), flush=True)
        for lo, hi in zip(edges[:-1], edges[1:]):
            sel = inside & (midpoint[:, 2] >= lo) & (midpoint[:, 2] < hi)
            cont = 0.5 * E * kappa**2 * ((hi - T / 2) ** 3 - (lo - T / 2) ** 3) / 3 * W * 2 * half
            print(json.dumps({"depth_radii": [round(lo / rm, 2), round(hi / rm, 2)],
                              **{k: round(float(v[sel].sum() / cont), 3) for k, v in parts.items()}}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
