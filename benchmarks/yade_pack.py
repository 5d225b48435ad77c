"""YADE: a randomDensePack of a 0.097 m cube (mean radius 1 mm, rRelFuzz 0.25), written as `x y z r` lines in YADE's
own sphere order, for `femdem bench dem --order given|morton|shuffled` (docs/benchmarks.md, "Sphere order").

    yade -n -x benchmarks/yade_pack.py [OUT]        (default p122k_yade.txt; 110 611 spheres, ~30 s)
"""
import sys

from yade import pack

out = sys.argv[1] if len(sys.argv) > 1 else "p122k_yade.txt"
sp = pack.randomDensePack(pack.inAlignedBox((0, 0, 0), (0.097, 0.097, 0.097)), radius=0.001, rRelFuzz=0.25,
                          spheresInCell=2000, returnSpherePack=True, seed=1)
with open(out, "w") as f:
    f.write("# YADE randomDensePack inAlignedBox 0.097 m, radius 1 mm, rRelFuzz 0.25, spheresInCell 2000, seed 1; "
            "YADE order\n")
    for c, r in sp:
        f.write("%.9g %.9g %.9g %.9g\n" % (c[0], c[1], c[2], r))
print(len(sp))
