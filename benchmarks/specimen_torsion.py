"""The calibration specimen's static shear modulus in torsion against E / 2(1 + nu) of its own axial solve.

    NUMBA_NUM_THREADS=1 python benchmarks/specimen_torsion.py --params examples/params/c30_surface_flexural.toml

The default full specimen (femdem.materials.specimen, its lateral faces its free-surface layer): its platens are
turned about the axis, u_x = -phi (y - y_c), u_y = phi (x - x_c) with phi = z - z_mid (a unit twist rate; free
along z, so the section may warp); the torque of the platens' reactions over the twist rate read on the gauge (the
interior's rotation gradient) and Saint-Venant's J = 0.1406 a^4 of the square section is G. Printed against
G = E / 2(1 + nu) from the axial solve's gauge E and nu, with `--face-shear C_S` an experiment: the face layer's
links keep c times their normal stiffness but c_s times their unscaled shear stiffness.
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def main(argv=None) -> int:
    from dataclasses import replace

    from femdem.dem.model import build_model, with_params
    from femdem.materials.builtin import DEFAULT_PARAMS
    from femdem.materials.calibration import specimen_surface
    from femdem.materials.params_file import read_params
    from femdem.materials.specimen import default_specimen
    from femdem.materials.virtual_tests import make_specimen, network_stiffness, solve_network, static_moduli

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--params", nargs="+", required=True, help="PARAMS.toml files, or builtin")
    p.add_argument("--face-shear", type=float, help="c_s of the face layer's shear stiffness (an experiment)")
    args = p.parse_args(argv)
    x, r, lo, hi = default_specimen(False)
    spec = make_specimen(x, r, lo, hi)
    surface = specimen_surface(x, r, lo, hi)
    base = build_model(x, r, DEFAULT_PARAMS, density=1.0, surface=surface)
    face = surface[base.link_pairs[:, 0]] & surface[base.link_pairs[:, 1]]
    xc, yc = 0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])
    zmid = 0.5 * (x[spec.top, 2].mean() + x[spec.bottom, 2].mean())
    platens = np.concatenate([spec.bottom, spec.top])
    phi = x[platens, 2] - zmid
    fixed = np.concatenate([6 * platens, 6 * platens + 1])
    twist = np.concatenate([-phi * (x[platens, 1] - yc), phi * (x[platens, 0] - xc)])
    xi = x[spec.interior]
    for path in args.params:
        params = DEFAULT_PARAMS if path == "builtin" else read_params(path)[0]
        model = with_params(base, replace(params))
        if args.face_shear is not None:
            model.link_ks[face] *= args.face_shear / params.surface_factor
        K = network_stiffness(model)
        _, young, nu = static_moduli(model, spec)
        u = solve_network(K, fixed, twist, x)
        f = K @ u
        top, bot = spec.top, spec.bottom
        torque = 0.5 * (((x[top, 0] - xc) * f[6 * top + 1] - (x[top, 1] - yc) * f[6 * top]).sum()
                        - ((x[bot, 0] - xc) * f[6 * bot + 1] - (x[bot, 1] - yc) * f[6 * bot]).sum())
        u = u.reshape(-1, 6)[spec.interior]
        rates = []
        for k, arm, sign in ((1, xi[:, 0] - xc, 1.0), (0, xi[:, 1] - yc, -1.0)):
            A = np.stack([np.ones(len(xi)), xi[:, 2], arm, arm * xi[:, 2]], axis=1)
            coef, *_ = np.linalg.lstsq(A, u[:, k], rcond=None)
            rates.append(sign * coef[3])
        shear = torque / (np.mean(rates) * 0.1406 * (hi[0] - lo[0]) ** 4)
        print(json.dumps({"params": str(path), "face_shear": args.face_shear, "young_gauge": young, "poisson": nu,
                          "shear_modulus": shear, "shear/(E/2(1+nu))": shear * 2 * (1 + nu) / young}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
