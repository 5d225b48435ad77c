"""Free-free natural frequencies of a DEM block against hex8 of the same block: does the DEM vibrate like the
continuum of its calibrated E, ν, ρ (bending, torsion, axial)?

    NUMBA_NUM_THREADS=1 python benchmarks/strip_modes.py --size 0.4 0.08 0.08 --across 10 \
        --params examples/params/c30_surface_flexural.toml examples/params/c30_surface.toml

The FE: hex8 with incompatible modes at T/8, lumped mass, E = 34 GPa, ν = 0.2, ρ = 2400 kg/m³. The DEM: the
packing of `femdem study bending`'s strips (radius T / (2 across), spread 0.25, seed 1), its free-surface layer on
every face, the masses and rotational inertias of the case (ρ_DE from `de_density`). Both: the lowest modes by
shift-invert Lanczos (ARPACK) about a small negative shift, the six rigid modes dropped. Prints one JSON line per
model: frequencies [Hz] in ascending order and, for the DEM, their ratio to the FE's of the same rank; and the
DEM's mass moments over the continuum's (the spheres' centres lie inside the faces: a torsion or edge mode's
frequency rises by 1/sqrt of its ratio with no stiffness in it).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def lowest(K, mass_diag, k: int) -> np.ndarray:
    """The k lowest non-rigid natural frequencies [Hz] of (K, diag(mass_diag))."""
    sigma = -(2 * np.pi * 50.0) ** 2
    vals = spla.eigsh(K.tocsc(), k=k + 6, M=sp.diags(mass_diag).tocsc(), sigma=sigma, which="LM",
                      return_eigenvectors=False)
    return np.sqrt(np.clip(np.sort(vals), 0, None))[6:] / (2 * np.pi)


def main(argv=None) -> int:
    from femdem import fem
    from femdem.dem.model import de_density, with_params
    from femdem.dem.surface import box_inside, free_surface_spheres
    from femdem.fem.model import stiffness_matrix
    from femdem.materials.params_file import read_params
    from femdem.materials.virtual_tests import network_stiffness
    from femdem.studies import bending

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=float, nargs=3, default=[0.4, 0.08, 0.08], metavar=("L", "W", "T"))
    p.add_argument("--across", type=int, default=10, help="spheres across the depth T")
    p.add_argument("--modes", type=int, default=10)
    p.add_argument("--params", nargs="+", required=True, help="PARAMS.toml files of the DEM")
    p.add_argument("--unscaled-face-shear", action="store_true",
                   help="an experiment: the free-surface layer's links keep c times their normal stiffness but "
                        "their unscaled shear stiffness (docs/notes/bending-2026-12.md)")
    args = p.parse_args(argv)
    L, W, T = args.size
    t0 = time.perf_counter()
    mesh = fem.box_mesh([0, 0, 0], [L, W, T], T / 8)
    model = fem.build_model(mesh, fem.LinearElastic(34e9, 0.2, 2400.0), incompatible_modes=True)
    f_fe = lowest(stiffness_matrix(model), np.repeat(model.node_mass, 3), args.modes)
    print(json.dumps({"model": "hex8 incompatible T/8", "f": [round(v, 1) for v in f_fe],
                      "seconds": round(time.perf_counter() - t0, 1)}), flush=True)
    opts = bending.parse_options({"length": L, "width": W, "thickness": T, "zone_margin": 0.5}, True)
    x, r = bending.strip_packing(opts, args.across)
    base = bending.strip_model(opts, x, r)
    surface = free_surface_spheres(x, r, box_inside((0, 0, 0), (L, W, T)))
    scale = de_density(2400.0, r, L * W * T) / 2400.0       # strip_model's spheres are of density 2400
    mass, inertia = scale * base.particle_mass, scale * base.particle_inertia
    mass_diag = np.repeat(np.stack([mass, inertia], axis=1), 3, axis=1).ravel()
    # where the spheres' mass sits: their centres lie inside the faces, so the block's mass moments are smaller
    # than the continuum's of the same mass (a torsion or edge mode's frequency rises by 1/sqrt of the ratio)
    d = x - 0.5 * np.array([L, W, T])
    rho_v = 2400.0 * L * W * T
    print(json.dumps({"mass_moments_over_continuum": {
        "polar_x": float(((mass * (d[:, 1]**2 + d[:, 2]**2)).sum() + inertia.sum())
                         / (rho_v * (W**2 + T**2) / 12)),
        "second_x": float((mass * d[:, 0]**2).sum() / (rho_v * L**2 / 12)),
        "second_y": float((mass * d[:, 1]**2).sum() / (rho_v * W**2 / 12)),
        "second_z": float((mass * d[:, 2]**2).sum() / (rho_v * T**2 / 12))}}), flush=True)
    for path in args.params:
        t0 = time.perf_counter()
        params, _ = read_params(path)
        model = with_params(base, params)
        if args.unscaled_face_shear:
            face = surface[model.link_pairs[:, 0]] & surface[model.link_pairs[:, 1]]
            model.link_ks[face] /= params.surface_factor
        f_de = lowest(network_stiffness(model), mass_diag, args.modes)
        print(json.dumps({"model": str(path) + (" (face shear unscaled)" if args.unscaled_face_shear else ""),
                          "spheres": len(x), "f": [round(v, 1) for v in f_de],
                          "ratio": [round(a / b, 4) for a, b in zip(f_de, f_fe)],
                          "seconds": round(time.perf_counter() - t0, 1)}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
