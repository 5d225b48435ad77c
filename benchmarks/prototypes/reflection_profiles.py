"""Prototype, not part of femdem: other shapes of the relaxation profile on the reflection bar.

femdem's ``linear`` profile is r_j = 1 + 2 (r - 1) (1 - alpha_j); this scan replaces it, in this process only,
with r_j = 1 + (p + 1) (r - 1) (1 - alpha_j)^p (p = 1: the linear profile; the mean over spheres spread evenly
across the overlap stays r), and runs ``relaxed_diagonal`` with it on the study's default bar (FCC lattice,
pulse 2 h, FE/DE size ratio 4, n = 3 / 6 / 9), r = relaxation_factor x the DE layers.

    NUMBA_NUM_THREADS=1 python benchmarks/prototypes/reflection_profiles.py CONFIGS

CONFIGS: JSON {"tag": [p, relaxation_factor]}. Prints the attenuation vs exact and the long-pulse loss per n.
Example (docs/coupling.md §9, ~5 s a configuration after the first, which compiles):

    NUMBA_NUM_THREADS=1 python benchmarks/prototypes/reflection_profiles.py '{"p2": [2, 1.0], "p1 r0.75": [1, 0.75]}'
"""

import json
import sys

import numpy as np

import femdem.studies.reflection as R
from femdem.coupling import solver

LINEAR = solver.relaxation_per_sphere
SHAPE = {}


def power_profile(r, alpha, profile="uniform"):
    """`relaxation_per_sphere` with ``linear`` replaced by the power profile of exponent SHAPE["p"]."""
    if profile != "linear":
        return LINEAR(r, alpha, profile)
    p = SHAPE["p"]
    a = np.clip(1.0 - np.asarray(alpha, dtype=float), 0.0, 1.0)
    return 1.0 + (p + 1.0) * (float(r) - 1.0) * a**p


def main():
    configs = json.loads(sys.argv[1])
    solver.relaxation_per_sphere = power_profile
    method, layers = "relaxed_diagonal_linear", [3, 6, 9]
    for tag, (p, rf) in configs.items():
        SHAPE["p"] = float(p)
        opts = dict(R.parse_options({}, False), layer_list=[0] + layers, relaxation_factor=float(rf))
        bar = R.Bar(opts)
        refl, _, _ = R.reflection_runs(bar, layers, ["exact", method], opts["pulse"], "high", [])
        _, loss, _ = R.reflection_runs(bar, layers, [method], opts["low_pulse"], "low", [])
        att = " / ".join(f"{100 * (1 - refl[method][n] / refl['exact'][n]):5.1f}" for n in layers)
        lo = " / ".join(f"{loss[method][n]:.3f}" for n in layers)
        print(f"{tag:12s} p = {p:<4} r x {rf:<5} attenuation {att} %   long-pulse loss {lo} %", flush=True)


if __name__ == "__main__":
    main()
