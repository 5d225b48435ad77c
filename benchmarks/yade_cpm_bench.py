"""YADE side of the DEM benchmark: run inside YADE, ``yade -j T -n -x yade_cpm_bench.py ARGS.json``.

Written against the documented YADE Python API (CpmMat / Law2_ScGeom_CpmPhys_Cpm, the setup of YADE's
concrete examples); no YADE code is copied. ARGS.json holds: pack (x y z r file), velocity (.npy with the
sphere velocities and spins, (n, 6), the same field femdem uses), gamma, dt, steps, repeats, young,
stiffness_ratio, tensile_strength, density. Prints one JSON line prefixed ``YADE_RESULT ``.

Setup: one CpmMat, spheres from ``ymport.text``; the collider's AABB enlargement and Ig2's
interactionDetectionFactor are gamma for the first step (every pair within gamma (R_a + R_b) becomes a cohesive
CPM link) and then reset to 1, as in YADE's uniaxial concrete example; NewtonIntegrator without damping; the
same time step as femdem. The step loop (``O.run(steps, True)``) is timed in-process, best of ``repeats``.

With ``out`` in ARGS.json (`yade_compare_state.py`) it runs ``steps`` steps once instead, untimed, and writes
``out`` (.npz): the sphere positions, velocities and spins, masses and inertias, and per link the two sphere ids,
kn and ks; ``avoid_ratcheting`` sets ScGeom's avoidGranularRatcheting (YADE's default True).
"""

import json
import sys
import time

import numpy as np
from yade import ymport  # noqa: F401  (YADE provides O, the engines and materials as builtins)

cfg = json.load(open(sys.argv[1]))
gamma = cfg["gamma"]
mat = O.materials.append(CpmMat(young=cfg["young"], poisson=cfg["stiffness_ratio"], sigmaT=cfg["tensile_strength"],
                                epsCrackOnset=cfg["tensile_strength"] / cfg["young"], relDuctility=30.0,
                                frictionAngle=0.5236, density=cfg["density"]))
O.bodies.append(ymport.text(cfg["pack"], material=mat))
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=gamma, label="bo1")]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(interactionDetectionFactor=gamma, label="ig2",
                                              avoidGranularRatcheting=cfg.get("avoid_ratcheting", True))],
                    [Ip2_CpmMat_CpmMat_CpmPhys()],
                    [Law2_ScGeom_CpmPhys_Cpm()]),
    NewtonIntegrator(damping=0.0),
]
O.dt = cfg["dt"]
t0 = time.perf_counter()
O.step()                                     # links: every pair within gamma (R_a + R_b)
link_s = time.perf_counter() - t0
bo1.aabbEnlargeFactor = 1.0
ig2.interactionDetectionFactor = 1.0
vel = np.load(cfg["velocity"])
for b in O.bodies:
    b.state.vel = Vector3(*vel[b.id, :3])
    b.state.angVel = Vector3(*vel[b.id, 3:])
if "out" in cfg:                             # state mode: the trajectory, for yade_compare_state.py
    links = [(i.id1, i.id2, i.phys.kn, i.phys.ks) for i in O.interactions if i.isReal]
    O.run(cfg["steps"], True)
    bodies = list(O.bodies)
    np.savez(cfg["out"], pos=np.array([tuple(b.state.pos) for b in bodies]),
             vel=np.array([tuple(b.state.vel) for b in bodies]), angvel=np.array([tuple(b.state.angVel) for b in bodies]),
             mass=np.array([b.state.mass for b in bodies]), inertia=np.array([b.state.inertia[0] for b in bodies]),
             link_ids=np.array([(a, b) for a, b, _, _ in links], dtype=np.int64),
             link_k=np.array([(kn, ks) for _, _, kn, ks in links]),
             damaged=np.array(sum(1 for i in O.interactions if i.isReal and i.phys.omega > 0.0)),
             iterations=np.array(O.iter))
    print("YADE_STATE " + json.dumps({"version": version, "steps": cfg["steps"], "links": len(links)}), flush=True)
    sys.exit(0)
O.run(1, True)                               # first step after the reset, outside the timing
links = O.interactions.countReal()
batches = []
for _ in range(cfg["repeats"]):
    t0 = time.perf_counter()
    O.run(cfg["steps"], True)
    batches.append(time.perf_counter() - t0)
interactions = O.interactions.countReal()
broken = sum(1 for i in O.interactions if i.isReal and i.phys.omega > 0.0)
best = min(batches)
print("YADE_RESULT " + json.dumps({
    "code": "yade", "version": version, "threads": O.numThreads, "spheres": len(O.bodies),
    "links": links, "interactions": interactions, "steps": cfg["steps"], "seconds": best,
    "seconds_batches": batches, "ns_per_interaction_step": best / (cfg["steps"] * interactions) * 1e9,
    "ns_per_interaction_step_median": float(np.median(batches)) / (cfg["steps"] * interactions) * 1e9,
    "link_step_seconds": link_s, "links_damaged": broken, "dt": O.dt}), flush=True)
