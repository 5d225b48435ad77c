"""femdem: combined finite/discrete element simulation of concrete under severe impact.

SI units everywhere (m, kg, s, N, Pa, J).
"""

__version__ = "0.1.0"
