"""Cost of the multiplier step within a coupled step: ``python -m femdem.coupling.bench [--steps N]``.

Prints one JSON line per multiplier variant: spheres, coupled spheres, FE nodes, seconds per coupled step,
seconds per multiplier step (residual, solve, corrections: steps (3)-(5) of `femdem.coupling.solver`) and their
ratio ``multiplier_share``. The case is the reflection study's bar at its full size with a 6-layer overlap
(the widest overlap it runs is 9) and the patch block.
"""

from __future__ import annotations

import argparse
import json
import time


def measure(model, steps: int) -> dict:
    from femdem.coupling import CoupledSolver

    sol = CoupledSolver(model)
    sol.dem.state.particle_v[:] = 1e-3          # any motion; the cost does not depend on it
    for _ in range(20):                         # warm-up (compilation, caches)
        sol.step()
    sol.timing, sol.multiplier_seconds = True, 0.0
    t0 = time.perf_counter()
    for _ in range(steps):
        sol.step()
    total = time.perf_counter() - t0
    return {"multiplier": model.multiplier.name, "spheres": int(model.dem.n_particles),
            "coupled_spheres": int(model.n_coupled), "fe_nodes": int(model.fe.n_nodes),
            "step_seconds": total / steps, "multiplier_seconds": sol.multiplier_seconds / steps,
            "multiplier_share": sol.multiplier_seconds / total}


def main(argv=None) -> int:
    from femdem.coupling import couple
    from femdem.studies.patch import QUICK, build_block
    from femdem.studies.reflection import FULL, Bar

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--layers", type=int, default=6)
    args = p.parse_args(argv)
    bar = Bar(dict(FULL, layer_list=[0, 3, 6, 9]))
    for name in ("exact", "diagonal", "relaxed", "relaxed_diagonal"):
        print(json.dumps(dict(case=f"reflection bar, {args.layers} layers", **measure(bar.coupled(args.layers, name),
                                                                                         args.steps))))
    br, fe, dem, _ = build_block(dict(QUICK))
    for name in ("exact", "diagonal"):
        print(json.dumps(dict(case="patch block", **measure(couple(fe, dem, br, multiplier=name), args.steps))))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
