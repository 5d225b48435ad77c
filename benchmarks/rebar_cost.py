"""What the reinforcement costs per coupled step of the reinforced example slab.

Builds ``examples/slab_impact_rc.toml`` (34 bars, 6 830 segments, 840 bonds), runs 30 steps into the impact, then
alternates `rounds` times: 20 full coupled steps (timed), and 20 calls of the bars' own work
(`Reinforcement.forces` + `advance`, timed apart on copies of their state, which is restored afterwards).

    NUMBA_NUM_THREADS=2 python benchmarks/rebar_cost.py [--rounds 5]

prints one JSON line: the median step and bar times [s] and their ratio.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

CASE = Path(__file__).resolve().parents[1] / "examples" / "slab_impact_rc.toml"


def main(argv=None) -> int:
    from numba import get_num_threads

    from femdem.case.builder import build
    from femdem.case.load import load_case

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args(argv)
    part = build(load_case(CASE)).parts[0]
    for _ in range(30):
        part.step(False)
    sol, rb = part.solver, part.rebar.rebar
    f_u, f_s = np.zeros_like(sol.fe_state.node_u), np.zeros_like(sol.dem.force)
    names = ("node_x", "node_v", "seg_state", "seg_eps_p", "seg_q", "seg_stress", "bond_state", "bond_slip",
             "bond_kappa", "bond_slip_sum")
    step_s, rebar_s = [], []
    for _ in range(args.rounds):
        t0 = time.perf_counter()
        for _ in range(20):
            part.step(False)
        step_s.append((time.perf_counter() - t0) / 20)
        saved = {n: getattr(rb, n).copy() for n in names}
        works = (rb.plastic_work, rb.slip_work, rb.rupture_energy, rb.break_energy)
        t0 = time.perf_counter()
        for _ in range(20):
            rb.forces(sol.dem.state.particle_x, f_s, sol.fe_state.node_u, f_u)
            rb.advance(sol.dt)
        rebar_s.append((time.perf_counter() - t0) / 20)
        for n, a in saved.items():
            getattr(rb, n)[...] = a
        rb.plastic_work, rb.slip_work, rb.rupture_energy, rb.break_energy = works
    step, bars = float(np.median(step_s)), float(np.median(rebar_s))
    print(json.dumps({"case": CASE.name, "threads": get_num_threads(), "segments": len(rb.seg_nodes),
                      "bonds": len(rb.bond_sphere), "embedded_nodes": len(rb.emb_ids), "step_seconds": step,
                      "rebar_seconds": bars, "rebar_share": bars / step, "step_rounds": step_s,
                      "rebar_rounds": rebar_s}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
