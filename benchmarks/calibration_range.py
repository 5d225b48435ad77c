"""Calibrate the corners of the 'sensible concrete' range and check them with the uniaxial study.

For each target (E, nu, f_t, f_c) this runs ``femdem calibrate`` and then ``femdem study uniaxial --params``
on the same specimen, and on a specimen packed with another seed (how well parameters carry over to another
random packing of the same size), and prints a markdown table of the relative errors.

    NUMBA_NUM_THREADS=2 python benchmarks/calibration_range.py [--quick]
"""

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CONCRETES = [  # E [Pa], nu, f_t [Pa], f_c [Pa]
    (25e9, 0.15, 3.1e6, 25e6),    # f_c/f_t = 8
    (25e9, 0.25, 2.1e6, 25e6),    # 12
    (34e9, 0.20, 3.2e6, 38e6),    # C30/37-like, 11.9
    (45e9, 0.15, 10.0e6, 80e6),   # 8
    (45e9, 0.25, 6.7e6, 80e6),    # 12
]
KEYS = ("young_modulus", "poisson_ratio", "tensile_strength", "compressive_strength")


def femdem(*args):
    return subprocess.run([sys.executable, "-m", "femdem.cli", *args], check=True, capture_output=True, text=True)


def main():
    quick = "--quick" in sys.argv
    q = ["--quick"] if quick else []
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for k, (E, nu, ft, fc) in enumerate(CONCRETES):
            params = tmp / f"p{k}.toml"
            t0 = time.perf_counter()
            femdem("calibrate", "--young", f"{E:g}", "--poisson", f"{nu:g}", "--tensile-strength", f"{ft:g}",
                   "--compressive-strength", f"{fc:g}", "--quiet", "--out", str(params), *q)
            seconds = time.perf_counter() - t0
            errs = []
            for seed in (1, 2):
                out = tmp / f"s{k}_{seed}"
                femdem("study", "uniaxial", "--params", str(params), "--quiet", "--out", str(out),
                       "--set", f"seed={seed}", "--set", "rate_check=0", *q)
                s = json.loads((out / "summary.json").read_text())
                errs.append([s[key] / t - 1.0 for key, t in zip(KEYS, (E, nu, ft, fc))])
            rows.append(((E, nu, ft, fc), seconds, errs))
            print(f"done {k + 1}/{len(CONCRETES)}", file=sys.stderr, flush=True)
    print(f"specimen: {'quick' if quick else 'default'}; errors in % (same packing | packing seed 2)")
    print("| E [GPa] | nu | f_t [MPa] | f_c [MPa] | f_c/f_t | calibration [s] | E | nu | f_t | f_c |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for (E, nu, ft, fc), sec, (same, other) in rows:
        cells = " | ".join(f"{100 * a:+.1f} / {100 * b:+.1f}" for a, b in zip(same, other))
        print(f"| {E / 1e9:g} | {nu:g} | {ft / 1e6:g} | {fc / 1e6:g} | {fc / ft:.1f} | {sec:.0f} | {cells} |")


if __name__ == "__main__":
    main()
