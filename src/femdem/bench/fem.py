"""``femdem bench fem``: ns per element-step of the explicit hex8 FE step, for both internal-force kernels.

A box of hex8 elements (x-long bar, about --elements elements), linear elastic concrete-like material, the
left end clamped, a random initial displacement; the timed loop is `femdem.fem.explicit.step` (internal force,
central-difference update, BCs). Each kernel is timed in `--repeats` batches of `--steps` steps after a
warm-up that includes the Numba compilation; the minimum over batches is reported (the least disturbed by
other load on the machine) together with the median, and the time per step of the best batch. ``--distort`` moves the interior nodes randomly so that
no two elements share a shape (the general unstructured case).
"""

from __future__ import annotations

import time

import numpy as np

from femdem.errors import require

DESCRIPTION = "ns per element-step of the hex8 explicit FE step, element vs assembled kernel"


def add_arguments(p) -> None:
    p.add_argument("--elements", type=int, default=128_000, help="approximate number of hex8 (default 128000)")
    p.add_argument("--threads", type=int, default=2, help="Numba threads (default 2)")
    p.add_argument("--steps", type=int, default=20, help="steps per timed batch (default 20)")
    p.add_argument("--repeats", type=int, default=5, help="timed batches per kernel (default 5)")
    p.add_argument("--kernel", choices=["both", "element", "assembled"], default="both")
    p.add_argument("--distort", action="store_true", help="distort the mesh: every element its own shape")


def _mesh(n_target: int, distort: bool, seed: int = 0):
    from femdem.fem.mesh import Mesh, box_mesh

    # a 4:1:1 bar of 4 k^3 cubes
    k = max(1, round((n_target / 4.0) ** (1.0 / 3.0)))
    mesh = box_mesh([0.0, 0.0, 0.0], [4.0, 1.0, 1.0], counts=[4 * k, k, k])
    if distort:
        h = 1.0 / k
        x = mesh.node_x.copy()
        inner = np.all((x > 1e-9) & (x < np.array([4.0, 1.0, 1.0]) - 1e-9), axis=1)
        x[inner] += np.random.default_rng(seed).uniform(-0.15 * h, 0.15 * h, size=(int(inner.sum()), 3))
        mesh = Mesh(x, mesh.elem_nodes, mesh.elem_type, "bench (distorted)")
    return mesh


def time_kernel(mesh, kernel, steps: int, repeats: int) -> dict:
    from femdem.fem import Fixed, FEState, FEWork, LinearElastic, build_model, node_set, on_plane, step
    from femdem.fem.explicit import stable_time_step

    mat = LinearElastic(young=30e9, poisson=0.2, density=2400.0)
    t0 = time.perf_counter()
    model = build_model(mesh, mat, fixed=[Fixed(node_set(mesh, on_plane(0, 0.0)))], kernel=kernel)
    build_s = time.perf_counter() - t0
    state = FEState.zeros(model)
    state.node_u[:] = 1e-6 * np.random.default_rng(1).standard_normal(state.node_u.shape)
    work = FEWork.for_model(model)
    dt = stable_time_step(model)
    step(model, state, dt, work)                     # compile / warm up
    batches = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            step(model, state, dt, work)
        batches.append(time.perf_counter() - t0)
    require(bool(np.isfinite(state.node_u).all()), "bench fem: the run became unstable")
    n = model.n_elems
    per = np.array(batches) / (steps * n) * 1e9
    state_bytes = state.node_u.nbytes + state.node_v.nbytes
    return {
        "kernel": model.kernel.value,
        "seconds_per_step": float(min(batches) / steps),
        "ns_per_element_step": float(per.min()),
        "ns_per_element_step_median": float(np.median(per)),
        "bytes_per_element": (model.nbytes() + work.nbytes() + state_bytes) / n,
        "build_seconds": build_s,
        "distinct_shapes": int(model.shape_grad.shape[0]),
    }


def run(args) -> dict:
    import numba

    from femdem.fem.model import ForceKernel

    require(args.elements >= 16, f"--elements = {args.elements}: must be >= 16")
    require(args.steps >= 1 and args.repeats >= 1, "--steps and --repeats must be >= 1")
    require(1 <= args.threads <= numba.config.NUMBA_NUM_THREADS,
            f"--threads = {args.threads}: must be in 1..{numba.config.NUMBA_NUM_THREADS}")
    numba.set_num_threads(args.threads)
    mesh = _mesh(args.elements, args.distort)
    kernels = [ForceKernel.ELEMENT, ForceKernel.ASSEMBLED] if args.kernel == "both" else [ForceKernel(args.kernel)]
    out = {"elements": mesh.n_elems, "nodes": mesh.n_nodes, "element_type": "hex8", "threads": args.threads,
           "steps": args.steps * args.repeats, "distorted": bool(args.distort)}
    for kernel in kernels:
        r = time_kernel(mesh, kernel, args.steps, args.repeats)
        for key, value in r.items():
            if key != "kernel":
                out[f"{kernel.value}_{key}"] = value
    best = min(kernels, key=lambda k: out[f"{k.value}_ns_per_element_step"])
    out["fastest"] = best.value
    out["ns_per_element_step"] = out[f"{best.value}_ns_per_element_step"]
    out["seconds_per_step"] = out[f"{best.value}_seconds_per_step"]
    return out
