"""Cost of the multiplier step within a coupled step: ``python -m femdem.coupling.bench [--steps N]``.

Prints one JSON line per multiplier variant: spheres, coupled spheres, FE nodes, overlap nodes and entries of
the Cholesky factor of ``exact``, seconds per coupled step, seconds per multiplier step (residual, solve,
corrections: steps (3)-(5) of `femdem.coupling.solver`) and their ratio ``multiplier_share``, from the fastest
of ``--batches`` batches, by thread CPU time unless ``--clock wall`` (the machine is shared: see `measure`); set-up (model
build and factorisation) is timed apart. The cases are the reflection study's random-packing bar at its full size with a
6-layer overlap (the widest overlap it runs is 9) and the patch block; ``--block N C`` instead runs a bigger
cube-in-cube block (N^3 hex8 of ``--elem-size``, the central C^3 elements DE-only, one overlap layer, spheres of
``--radius``), and ``--slab`` the coupled model of the slab impact (`slab`), thousands of coupled spheres.
"""

from __future__ import annotations

import argparse
import json
import time


def _clock_overhead(clock) -> float:
    """What one reading of `clock` adds to an interval (median of back-to-back pairs) [s]."""
    import numpy as np

    pairs = []
    for _ in range(2000):
        t0 = clock()
        pairs.append(clock() - t0)
    return float(np.median(pairs))


class _FusedHook:
    """Emulates the proposed solver hook for ``exact`` without editing `femdem.coupling.solver`: while active,
    the solver's residual kernel runs `Exact.step` (steps (3)-(5) in two passes), ``multiplier.solve`` returns
    its lambda and the two correction kernels do nothing (the work on the spheres is handed back)."""

    def __init__(self, sol):
        import dataclasses

        import femdem.coupling.solver as solver_module

        self.sol, self.mod, self.exact = sol, solver_module, sol.model.multiplier
        self.lam, self.work = None, 0.0
        hook = self

        class _Solve:
            name = hook.exact.name

            def solve(self, g):
                return hook.lam

        sol.model = dataclasses.replace(sol.model, multiplier=_Solve())

    def residual(self, nodes, N, dNdx, u, x, x0c, theta, coupled, g):
        ds, sol = self.sol.dem.state, self.sol
        self.lam, self.work = self.exact.step(u, x, theta, ds.particle_v, ds.particle_omega, coupled, x0c,
                                              sol._v_c0, sol._w_c0, g, sol._f_c)

    def __enter__(self):
        m = self.mod
        self.saved = (m.residual_structured, m.correct_fe_structured, m.correct_spheres)
        m.residual_structured = self.residual
        m.correct_fe_structured = lambda *a: None
        m.correct_spheres = lambda *a: self.work
        return self

    def __exit__(self, *exc):
        self.mod.residual_structured, self.mod.correct_fe_structured, self.mod.correct_spheres = self.saved


def measure(model, steps: int, setup_seconds: float = float("nan"), batches: int = 5, clock: str = "cpu",
            fused: bool = False) -> dict:
    """Time `steps` coupled steps in `batches` batches after 20 warm-up steps.

    ``clock="cpu"`` times by this thread's CPU time (`time.thread_time`, also for the solver's own timing of
    steps (3)-(5), less the clock's own cost per reading): on the shared 2-core machine the wall clock counts
    the time other jobs hold the core, CPU time does not (it still pays for their cache pollution).
    ``clock="wall"``: `time.perf_counter`. ``step_seconds`` and ``multiplier_seconds`` are per step in the
    fastest batch, ``multiplier_share`` their ratio; ``multiplier_share_median`` is the median of the batches'
    shares and ``step_seconds_mean`` the mean over all batches. ``fused`` (``exact`` only): run the solver with
    `Exact.step` in place of its four kernels (`_FusedHook`), as the proposed solver hook would."""
    import contextlib

    import types

    import numpy as np

    import femdem.coupling.solver as solver_module
    from femdem.coupling import CoupledSolver

    tick = {"cpu": time.thread_time, "wall": time.perf_counter}[clock]
    sol = CoupledSolver(model)
    hook = contextlib.nullcontext()
    if fused:
        if not getattr(model.multiplier, "fused", False):
            raise SystemExit(f"--fused: {model.multiplier.name} has no fused step (exact only)")
        hook = _FusedHook(sol)
    sol.dem.state.particle_v[:] = 1e-3          # any motion; the cost does not depend on it
    with hook:
        for _ in range(20):                     # warm-up (compilation, caches)
            sol.step()
    overhead = _clock_overhead(tick)
    sol.timing = True
    per_batch = max(1, steps // batches)
    totals, mults = [], []
    saved = solver_module.time
    solver_module.time = types.SimpleNamespace(perf_counter=tick)   # the solver's timer reads our clock
    hook_ctx = hook
    try:
        hook_ctx.__enter__()
        for _ in range(batches):
            sol.multiplier_seconds = 0.0
            t0 = tick()
            for _ in range(per_batch):
                sol.step()
            totals.append((tick() - t0) / per_batch)
            mults.append(max(0.0, sol.multiplier_seconds / per_batch - overhead))
    finally:
        hook_ctx.__exit__(None, None, None)
        solver_module.time = saved
    totals, mults = np.array(totals), np.array(mults)
    best = int(np.argmin(totals))
    extra = {} if fused else fused_cost(sol)
    if extra:
        rest = totals[best] - mults[best]
        extra["fused_share"] = float(extra["fused_seconds"] / (rest + extra["fused_seconds"]))
    m = model.multiplier
    inner = getattr(m, "inner", m)
    factor = getattr(inner, "factor", None)
    return {"multiplier": m.name + (" (fused step)" if fused else ""), "spheres": int(model.dem.n_particles),
            "coupled_spheres": int(model.n_coupled), "fe_nodes": int(model.fe.n_nodes),
            "fe_elements": int(model.fe.n_elems),
            "overlap_nodes": getattr(inner, "n_overlap_nodes", None),
            "factor_entries": None if factor is None else factor.nnz,
            "setup_seconds": setup_seconds, "steps": per_batch * batches, "batches": batches, "clock": clock,
            "clock_overhead_seconds": overhead,
            "step_seconds": float(totals[best]), "multiplier_seconds": float(mults[best]),
            "multiplier_share": float(mults[best] / totals[best]),
            "multiplier_share_median": float(np.median(mults / totals)),
            "step_seconds_mean": float(totals.mean()), **extra}


def slab(seed: int = 1):
    """The flagship slab's coupled model without impactor and supports (the sizes of the slab case being set up:
    FE 0.8 x 0.6 x 0.08 m in 20 mm hex8, spheres of R = 4 mm (spread 0.25) packed in the central
    0.32 x 0.32 m through the thickness, the DE core that box less 2 overlap layers): ~17 000 spheres, ~7 400
    coupled."""
    from femdem import fem
    from femdem.coupling import bridging_domain, build_parts
    from femdem.dem.packing import pack_region
    from femdem.dem.regions import Box
    from femdem.studies.patch import elastic_params

    h = 0.02
    mesh = fem.box_mesh([0.0, 0.0, 0.0], [0.8, 0.6, 0.08], counts=(40, 30, 4))
    pk = pack_region(Box((0.24, 0.14, 0.0), (0.56, 0.46, 0.08)), 4e-3, 0.25, seed=seed)
    core = Box((0.24 + 2 * h, 0.14 + 2 * h, 0.0), (0.56 - 2 * h, 0.46 - 2 * h, 0.08))
    br = bridging_domain(core, mesh, pk.particle_x, pk.particle_radius, 2)
    fe, dem = build_parts(br, fem.LinearElastic(34e9, 0.2, 2400.0), elastic_params(), density=2400.0 / 0.6)
    return br, fe, dem


def fused_cost(sol, reps: int = 20) -> dict:
    """Steps (3)-(5) timed apart on the solver's current state (min over `reps`, thread CPU time): as the solver
    runs them (four kernels) and as `Exact.step` (two passes), each on copies of the state. With the fused step
    wired into the solver, ``fused_share`` would be the multiplier share (estimated from the measured step)."""
    import numpy as np

    from femdem.coupling.kernels import correct_fe_structured, correct_spheres, residual_structured

    model, ds = sol.model, sol.dem.state
    m, ops, c, dt = model.multiplier, model.ops, model.coupled, model.dt
    inner = getattr(m, "inner", m)
    if not getattr(inner, "fused", False) or inner is not m:
        return {}
    inv_m = 1.0 / model.fe.node_mass
    base = [sol.fe_work.u_trial, ds.particle_x, ds.particle_theta, ds.particle_v, ds.particle_omega]

    def fresh():
        return [a.copy() for a in base]

    def four(u, x, th, v, w):
        residual_structured(ops.nodes, ops.N, ops.dNdx, u, x, sol._x0c, th, c, sol.g)
        lam = m.solve(sol.g)
        correct_fe_structured(ops.nodes, ops.N, ops.dNdx, lam, inv_m, dt * dt, u, sol._f_c)
        correct_spheres(c, model.de_inv_mass, lam, dt, x, v, th, w, sol._v_c0, sol._w_c0)

    def two(u, x, th, v, w):
        m.step(u, x, th, v, w, c, sol._x0c, sol._v_c0, sol._w_c0, sol.g, sol._f_c)

    out = {}
    for key, fn in (("four_kernels_seconds", four), ("fused_seconds", two)):
        best = np.inf
        for _ in range(reps):
            arrays = fresh()
            t0 = time.thread_time()
            fn(*arrays)
            best = min(best, time.thread_time() - t0)
        out[key] = float(best)
    return out


def cube_block(n_elem: int, core: int, elem_size: float, radius: float, seed: int = 1):
    """Cube-in-cube block: n_elem^3 hex8, the central core^3 DE-only, one overlap layer packed with spheres."""
    from femdem import fem
    from femdem.coupling import bridging_domain, build_parts
    from femdem.dem.packing import pack_region
    from femdem.dem.regions import Box
    from femdem.studies.patch import elastic_params

    if not (n_elem >= core + 2 and core >= 1 and (n_elem - core) % 2 == 0):
        raise SystemExit(f"--block {n_elem} {core}: need N >= C + 2, C >= 1 and N - C even")
    h = elem_size
    lo = (n_elem - core) // 2 * h
    mesh = fem.box_mesh([0, 0, 0], [n_elem * h] * 3, counts=(n_elem,) * 3)
    core_box = Box((lo,) * 3, (lo + core * h,) * 3)
    pk = pack_region(Box((lo - h,) * 3, (lo + (core + 1) * h,) * 3), radius, 0.3, seed=seed)
    br = bridging_domain(core_box, mesh, pk.particle_x, pk.particle_radius, 1)
    fe, dem = build_parts(br, fem.LinearElastic(34e9, 0.2, 2400.0), elastic_params(), density=2400.0 / 0.6)
    return br, fe, dem


def main(argv=None) -> int:
    from femdem.coupling import couple
    from femdem.studies.patch import QUICK, build_block
    from femdem.studies.reflection import FULL, Bar

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--layers", type=int, default=6)
    p.add_argument("--batches", type=int, default=5, help="timed batches; the fastest is reported")
    p.add_argument("--clock", choices=["cpu", "wall"], default="cpu", help="thread CPU time (default) or wall time")
    p.add_argument("--block", type=int, nargs=2, metavar=("N", "C"), default=None,
                   help="run the N^3 block with a C^3 DE core instead of the bar and the patch block")
    p.add_argument("--slab", action="store_true", help="run the slab's coupled model (~7 400 coupled spheres)")
    p.add_argument("--elem-size", type=float, default=5e-3)
    p.add_argument("--radius", type=float, default=1e-3)
    p.add_argument("--variants", default="exact,diagonal,relaxed_diagonal", help="with --block / --slab")
    p.add_argument("--fused", action="store_true", help="also time exact with its fused step (`_FusedHook`)")
    args = p.parse_args(argv)
    if args.block is not None or args.slab:
        t0 = time.perf_counter()
        if args.slab:
            br, fe, dem = slab()
            case = "slab 0.8 x 0.6 x 0.08 m, 20 mm hex8, R 4 mm, 2 layers"
        else:
            n, c = args.block
            br, fe, dem = cube_block(n, c, args.elem_size, args.radius)
            case = f"block {n}^3 hex8 of {args.elem_size * 1e3:g} mm, {c}^3 core, R {args.radius * 1e3:g} mm"
        build = time.perf_counter() - t0
        print(json.dumps({"case": case, "build_seconds": build}))
        for name in args.variants.split(","):
            t0 = time.perf_counter()
            model = couple(fe, dem, br, multiplier=name)
            r = measure(model, args.steps, time.perf_counter() - t0, args.batches, args.clock)
            print(json.dumps(dict(case=case, **r)), flush=True)
            if args.fused and name == "exact":
                r = measure(model, args.steps, float("nan"), args.batches, args.clock, fused=True)
                print(json.dumps(dict(case=case, **r)), flush=True)
        return 0
    bar = Bar(dict(FULL, packing="random", layer_list=[0, 3, 6, 9]))   # the bar of docs/benchmarks.md
    for name in ("exact", "diagonal", "relaxed", "relaxed_diagonal"):
        model = bar.coupled(args.layers, name)
        r = measure(model, args.steps, batches=args.batches, clock=args.clock)
        print(json.dumps(dict(case=f"reflection bar, {args.layers} layers", **r)), flush=True)
        if args.fused and name == "exact":
            r = measure(model, args.steps, batches=args.batches, clock=args.clock, fused=True)
            print(json.dumps(dict(case=f"reflection bar, {args.layers} layers", **r)), flush=True)
    br, fe, dem, _ = build_block(dict(QUICK))
    for name in ("exact", "diagonal"):
        model = couple(fe, dem, br, multiplier=name)
        r = measure(model, args.steps, batches=args.batches, clock=args.clock)
        print(json.dumps(dict(case="patch block", **r)), flush=True)
        if args.fused and name == "exact":
            r = measure(model, args.steps, batches=args.batches, clock=args.clock, fused=True)
            print(json.dumps(dict(case="patch block", **r)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
