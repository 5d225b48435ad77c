"""femdem vs YADE 2023 on the same packing, same thread count, in one run.

    python benchmarks/yade_side_by_side.py --pack P.txt [--gamma 1.5] [--steps 100] [--threads 2]
        [--rounds 2] [--out results.json]

Both codes get the same packing file, the same links (every pair within gamma (R_a + R_b) at t = 0), the same
sphere velocities and spins (`femdem.bench.dem.strain_field`, saved to .npy for YADE), the same time step and
the same concrete-like stiffness (E = 30 GPa on S_int = pi min(R)^2, K_s/K_n = 0.2). femdem runs
``femdem bench dem``; YADE runs ``benchmarks/yade_cpm_bench.py`` (CpmMat) headless with ``-j T``. The two
are run alternately ``--rounds`` times (each timing the best of ``--repeats`` batches in-process) and the best
of each is compared, so that load from other jobs on the machine hits both alike. Needs YADE
(``apt-get install yade``, Debian 12: 2023.02a); YADE is never a dependency of femdem or of its tests.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def femdem_run(args) -> dict:
    exe = shutil.which("femdem") or str(Path(sys.executable).with_name("femdem"))
    cmd = [exe, "bench", "dem", "--pack", args.pack, "--gamma", str(args.gamma), "--steps", str(args.steps),
           "--repeats", str(args.repeats), "--threads", str(args.threads), "--velocity", str(args.velocity),
           "--no-breakdown", "--order", "given"]     # the file's numbering, as YADE reads it: like for like
    env = dict(os.environ, NUMBA_NUM_THREADS=str(args.threads))
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
    return json.loads(out.strip().splitlines()[-1])


def yade_run(args, cfg_path: Path) -> dict:
    cmd = [args.yade, "-j", str(args.threads), "-n", "-x", str(HERE / "yade_cpm_bench.py"), str(cfg_path)]
    env = dict(os.environ, OMP_NUM_THREADS=str(args.threads))
    if args.yade_wait_policy != "default":
        env["OMP_WAIT_POLICY"] = args.yade_wait_policy
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    for line in proc.stdout.splitlines():
        if line.startswith("YADE_RESULT "):
            return json.loads(line[len("YADE_RESULT "):])
    raise RuntimeError(f"yade failed (status {proc.returncode}):\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pack", required=True)
    p.add_argument("--gamma", type=float, default=1.5)
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--rounds", type=int, default=2, help="alternate femdem/YADE runs (default 2)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--velocity", type=float, default=0.05)
    p.add_argument("--yade", default="yade", help="YADE executable (default yade)")
    p.add_argument("--yade-wait-policy", choices=["passive", "active", "default"], default="passive",
                   help="OMP_WAIT_POLICY for YADE (default passive: OpenMP threads that spin while waiting lose "
                        "badly on a machine shared with other jobs; femdem's bench sets the same for itself)")
    p.add_argument("--out", default=None, help="append the result as one JSON line to this file")
    args = p.parse_args(argv)

    from femdem.bench.dem import CONCRETE, DENSITY, strain_field
    from femdem.dem.packing_file import read_packing

    x, r = read_packing(args.pack)
    v, omega = strain_field(x, r, args.velocity, 0)
    fem_runs, yade_runs = [], []
    with tempfile.TemporaryDirectory(prefix="femdem-yade-") as tmp:
        np.save(Path(tmp) / "vel.npy", np.hstack([v, omega]))
        for k in range(args.rounds):
            fem_runs.append(femdem_run(args))
            cfg = {"pack": str(Path(args.pack).resolve()), "velocity": str(Path(tmp) / "vel.npy"),
                   "gamma": args.gamma, "dt": fem_runs[0]["dt"], "steps": args.steps, "repeats": args.repeats,
                   "young": CONCRETE["young_de"], "stiffness_ratio": CONCRETE["stiffness_ratio"],
                   "tensile_strength": CONCRETE["tensile_strength"], "density": DENSITY}
            cfg_path = Path(tmp) / "cfg.json"
            cfg_path.write_text(json.dumps(cfg))
            yade_runs.append(yade_run(args, cfg_path))
    fem = min(fem_runs, key=lambda d: d["ns_per_interaction_step"])
    yade = min(yade_runs, key=lambda d: d["ns_per_interaction_step"])
    result = {
        "pack": args.pack, "threads": args.threads, "gamma": args.gamma, "steps": args.steps,
        "spheres": fem["spheres"], "femdem_interactions": fem["interactions"], "yade_interactions": yade["interactions"],
        "femdem_ns": fem["ns_per_interaction_step"], "yade_ns": yade["ns_per_interaction_step"],
        "ratio": fem["ns_per_interaction_step"] / yade["ns_per_interaction_step"],
        "femdem_seconds_per_step": fem["seconds"] / args.steps, "yade_seconds_per_step": yade["seconds"] / args.steps,
        "femdem_rounds_ns": [d["ns_per_interaction_step"] for d in fem_runs],
        "yade_rounds_ns": [d["ns_per_interaction_step"] for d in yade_runs],
        "femdem_links_broken": fem["links_broken"], "yade_links_damaged": yade["links_damaged"],
        "yade_version": yade["version"], "threading_layer": fem["threading_layer"],
        "load_average": os.getloadavg()[0],
    }
    print(f"{Path(args.pack).name}: {result['spheres']} spheres, {args.threads} threads, {args.steps} steps")
    print(f"  femdem  {result['femdem_interactions']:>9d} interactions  {result['femdem_ns']:8.1f} ns/interaction-step")
    print(f"  YADE    {result['yade_interactions']:>9d} interactions  {result['yade_ns']:8.1f} ns/interaction-step")
    print(f"  femdem/YADE = {result['ratio']:.3f}   (load average {result['load_average']:.1f})")
    print(json.dumps(result))
    if args.out:
        with open(args.out, "a") as f:
            f.write(json.dumps(result) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
