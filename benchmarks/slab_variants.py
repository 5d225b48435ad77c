"""Which part of the slab set-up moves how far the coupled and pure-DEM histories differ: the coupled model of a finished
`femdem study adaptive` (its fixed core) rerun with one thing changed, against the study's own pure-DEM run, and
both models rerun on line supports.

    NUMBA_NUM_THREADS=1 python benchmarks/slab_variants.py STUDY --speed 8 --variant fe_support_edge core2
    NUMBA_NUM_THREADS=1 python benchmarks/slab_variants.py STUDY --speed 8 --variant line_supports

Variants (the study's options otherwise, its packing and parameter set):
- ``fe_support_edge``: the coupled model's supports hold only the FE node row at each edge (x = 0, L) instead of
  the nodes within `support` of it (x = 0 and 0.02 m: a 20 mm element's bottom held, which clamps the slab's end);
- ``core2``: the DE core twice as wide (`core_factor` 2);
- ``line_supports``: both models on line supports at x = support and L - support, the FE node row on the line and
  the DEM's bottom-layer spheres within one mean radius of it (runs pure DEM again: ~20 min).
One JSON line per variant: the displacement difference as the study computes it, per monitored point, and the
peak back-face displacements.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np


def _edge_only(o, case):
    for sup, x in zip(case["supports"], (0.0, o["length"])):
        sup["region"]["lo"][0], sup["region"]["hi"][0] = x - 1e-6, x + 1e-6


def _line(o, case, kind):
    s, L, w = o["support"], o["length"], (o["radius"] if kind == "dem" else 1e-6)
    for sup, x in zip(case["supports"], (s, L - s)):
        sup["region"]["lo"][0], sup["region"]["hi"][0] = x - w, x + w


def main(argv=None) -> int:
    from femdem.studies.adaptive import _displacement_difference, _history
    from femdem.studies.slab import _run, relative_l2, slab_case

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("study", type=Path, help="folder of a finished `femdem study adaptive`")
    p.add_argument("--speed", type=float, required=True)
    p.add_argument("--variant", nargs="+", required=True, choices=("fe_support_edge", "core2", "line_supports"))
    p.add_argument("--params", help="the study's parameter file, if it has moved since the study ran")
    args = p.parse_args(argv)
    opts = dict(json.loads((args.study / "summary.json").read_text())["options"], speed=args.speed)
    if args.params:
        opts["params"] = str(Path(args.params).resolve())
    folder = args.study / f"v{args.speed:g}"
    packing = str((args.study / "packing.txt").resolve())
    for name in args.variant:
        work = folder / "variants" / name
        if work.exists():
            shutil.rmtree(work)
        work.mkdir(parents=True)
        o = dict(opts, core_factor=2.0) if name == "core2" else opts
        kinds = ("dem", "coupled") if name == "line_supports" else ("coupled",)
        t0 = time.perf_counter()
        for kind in kinds:
            case = slab_case(o, kind, packing=packing)
            if name == "fe_support_edge":
                _edge_only(o, case)
            elif name == "line_supports":
                _line(o, case, kind)
            _run(case, work, kind, header=f"slab variant {name}: {kind}")
        hd = _history(work / "dem" if "dem" in kinds else folder / "dem")
        hc = _history(work / "coupled")
        t = hd["time"]
        print(json.dumps({
            "variant": name, "speed": args.speed, "displacement_difference": _displacement_difference(hc, hd),
            "per_point": {n: relative_l2(np.interp(t, hc["time"], hc[f"{n}_disp_z"]), hd[f"{n}_disp_z"])
                          for n in ("back", "half")},
            "peak_back": {"dem": float(-hd["back_disp_z"].min()), "coupled": float(-hc["back_disp_z"].min())},
            "seconds": round(time.perf_counter() - t0, 1)}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
