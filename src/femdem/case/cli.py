"""``femdem run CASE.toml``: run a case file (see docs/user-guide.md and docs/case-reference.md)."""

from __future__ import annotations

import sys
from pathlib import Path


def register(sub, add_common):
    p = sub.add_parser("run", help="run a case file (DEM, FE or coupled FE/DEM)",
                       description="Run a TOML case (docs/case-reference.md). Outputs go to --out (default "
                       "./<case name>/): summary.json, case.toml (resolved), history.csv, run.log, ParaView "
                       "series (*.pvd) and checkpoint.npz. SI units.")
    p.add_argument("case", metavar="CASE.toml", help="the case file")
    p.add_argument("--out", default=None, help="output folder (default ./<case file stem>)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a case value, e.g. --set dem.gamma=1.6 --set run.duration=2e-4 (TOML values)")
    p.add_argument("--restart", default=None, metavar="CHECKPOINT",
                   help="continue from a checkpoint.npz (the case may change [run] and [output] only)")
    add_common(p)
    p.set_defaults(handler=run, mpi=True)      # under mpiexec: a DEM-only case (femdem.case.ranks)


def run(args) -> int:
    from femdem.case.load import load_case
    from femdem.cli import parse_set
    from femdem.case.run import RunInterrupted, run_case
    from femdem.parallel.mpi import launched_rank

    loaded = load_case(args.case, parse_set(args.set))
    out = Path(args.out) if args.out else Path(Path(args.case).stem)
    try:
        summary = run_case(loaded, out, restart=args.restart)
    except RunInterrupted as exc:
        if launched_rank() == 0:
            print(f"femdem: {exc}", file=sys.stderr)
        return 130
    if launched_rank() != 0:            # under mpiexec rank 0 reports
        return 0
    names = [n for n in summary.get("frames", {})]
    print(f"done: {summary['steps']} steps to t = {summary['time']:.6g} s in {summary['wall_seconds']:.1f} s")
    print(f"results in {out}/: summary.json, history.csv, case.toml, run.log, checkpoint.npz")
    if names:
        print("open in ParaView: " + ", ".join(f"{out}/{n}.pvd" for n in names)
              + (" (spheres: Glyph filter, Sphere glyph, scale by 'radius', factor 2)" if "particles" in names else ""))
    return 0
