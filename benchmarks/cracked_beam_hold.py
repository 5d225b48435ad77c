"""Does a notched beam cracked through still carry load? The moment transfer with and without its bound.

The quick notched beam of `femdem study fracture --quick` (40 x 16 mm, span 160 mm, the built-in concrete) is
loaded under load-point control (`control="deflection"`) to a CMOD of 0.6 mm, far past its peak; then the load on
its bearings is held constant at fractions of the last flexural period's mean load and the deflection followed:
a beam that holds the load settles, one that cannot keeps opening. Three laws: the moment transfer elastic to
rupture (the built-in set), bounded by the bond section's strength (`moment_limit = true`), and off (beta_r = 0).

    NUMBA_NUM_THREADS=1 python benchmarks/cracked_beam_hold.py [--out results.json]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np

from femdem.dem.model import build_model, de_density
from femdem.materials.builtin import DEFAULT_DENSITY, DEFAULT_PARAMS
from femdem.materials.fracture import beam_packing, bending_test, make_beam

LAWS = {"elastic moment (built-in)": {}, "moment_limit = true": {"moment_limit": True},
        "no moment (beta_r = 0)": {"rolling_stiffness": 0.0}}
HOLD_STEPS, HOLD_RECORDS = 2000, 8


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None)
    ap.add_argument("--max-cmod", type=float, default=6e-4)
    args = ap.parse_args()
    x, r, lo, hi = beam_packing(0.04, 0.016, 2e-3, 0.3, seed=1)
    beam = make_beam(x, r, lo, hi)
    rows = []
    for name, change in LAWS.items():
        t0 = time.perf_counter()
        params = replace(DEFAULT_PARAMS, **change)
        model = build_model(x, r, params, density=de_density(DEFAULT_DENSITY, r, float(np.prod(hi - lo))))
        res = bending_test(model, beam, cmod_rate=0.016, max_cmod=args.max_cmod, control="deflection",
                           stop_fraction=1e-9)
        end_load = float(np.mean(res.load[-50:]))
        row = {"law": name, "peak_load": res.peak_load, "final_cmod": float(res.cmod[-1]),
               "final_deflection": float(res.deflection[-1]), "end_load": end_load,
               "fracture_energy": res.fracture_energy, "broken_links": res.broken_links, "holds": []}
        solver, bearings = res.solver, res.bearings
        z0 = model.particle_x0[:, 2]
        for fraction in (1.0, 0.5):
            load = fraction * end_load
            bearings.apply(solver, load)
            path = []
            for _ in range(HOLD_RECORDS):
                solver.run(HOLD_STEPS)
                path.append(bearings.deflection(solver.state.particle_x[:, 2] - z0))
            row["holds"].append({"load": load, "deflection": path, "growth_last_half":
                                 path[-1] - path[HOLD_RECORDS // 2 - 1]})
        row["wall_seconds"] = time.perf_counter() - t0
        rows.append(row)
        print(f"{name}: peak {res.peak_load:.1f} N, at CMOD {1e3 * row['final_cmod']:.2f} mm the load is "
              f"{end_load:.1f} N ({end_load / res.peak_load:.0%} of the peak), G_F {res.fracture_energy:.1f} N/m")
        for h in row["holds"]:
            print(f"    held at {h['load']:.1f} N for {HOLD_RECORDS * HOLD_STEPS} steps: deflection "
                  + " ".join(f"{1e6 * d:.0f}" for d in h["deflection"]) + " um"
                  + f" (last half {1e6 * h['growth_last_half']:+.0f} um)", flush=True)
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"benchmark": "cracked_beam_hold", "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
