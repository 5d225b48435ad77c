"""YADE side of the femdem/YADE state comparison: ``yade -j 1 -n -x yade_cpm_state.py ARGS.json``.

The set-up of `yade_cpm_bench.py` (CpmMat links between every pair within gamma (R_a + R_b), the same sphere
velocities and spins, the same time step, no damping; ``avoid_ratcheting``: ScGeom's avoidGranularRatcheting,
default True), then ``steps`` steps; writes ``out`` (.npz): the sphere
positions, velocities and spins, and per link the two sphere ids, kn and ks. Written against YADE's documented
Python API; no YADE code is copied.
"""

import json
import sys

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
O.step()                                     # links: every pair within gamma (R_a + R_b); no motion yet
bo1.aabbEnlargeFactor = 1.0
ig2.interactionDetectionFactor = 1.0
vel = np.load(cfg["velocity"])
for b in O.bodies:
    b.state.vel = Vector3(*vel[b.id, :3])
    b.state.angVel = Vector3(*vel[b.id, 3:])
links = [(i.id1, i.id2, i.phys.kn, i.phys.ks) for i in O.interactions if i.isReal]
O.run(cfg["steps"], True)
pos = np.array([tuple(b.state.pos) for b in O.bodies])
v = np.array([tuple(b.state.vel) for b in O.bodies])
w = np.array([tuple(b.state.angVel) for b in O.bodies])
mass = np.array([b.state.mass for b in O.bodies])
inertia = np.array([b.state.inertia[0] for b in O.bodies])
ids = np.array([(a, b) for a, b, _, _ in links], dtype=np.int64)
k = np.array([(kn, ks) for _, _, kn, ks in links])
np.savez(cfg["out"], pos=pos, vel=v, angvel=w, mass=mass, inertia=inertia, link_ids=ids, link_k=k,
         damaged=np.array(sum(1 for i in O.interactions if i.isReal and i.phys.omega > 0.0)),
         iterations=np.array(O.iter))
print("YADE_STATE " + json.dumps({"version": version, "steps": cfg["steps"], "links": len(links)}), flush=True)
