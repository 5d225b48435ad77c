"""``femdem demo``: the flagship case with built-in defaults.

Until the coupled slab impact lands, the demo is the quick uniaxial study of a DEM concrete specimen
(tension and compression, E, nu, f_t, f_c) written to ``./femdem-demo/``.
"""

from __future__ import annotations

import json
from pathlib import Path

from femdem.io.output import atomic_output_dir, write_summary


def run_demo(out: Path) -> int:
    from femdem.studies import uniaxial

    with atomic_output_dir(out) as tmp:
        summary = uniaxial.run(tmp, quick=True, options={"rate_check": "0"})
        summary["demo"] = "quick uniaxial study (femdem study uniaxial --quick)"
        write_summary(tmp, summary)
    keys = ("young_modulus", "poisson_ratio", "tensile_strength", "compressive_strength")
    print(json.dumps({k: summary[k] for k in keys}))
    print(f"results in {out}/: summary.json, stress_strain.png, tension.csv, compression.csv")
    print(f"open in ParaView: {out}/compression_particles.pvd (colour by 'damage'), {out}/compression_links.pvd")
    return 0
