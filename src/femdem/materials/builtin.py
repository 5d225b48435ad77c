"""The built-in concrete: a C30/37-like concrete and the micro parameters calibrated on it.

`DEFAULT_PARAMS` is the output of

    femdem calibrate --young 34e9 --poisson 0.2 --tensile-strength 3.2e6 --compressive-strength 38e6 --out p.toml

on the calibration's full specimen (`femdem.materials.specimen`, see docs/calibration.md); they are inputs, not
results. A case without `[dem.material]` or `params` uses them, as do the studies.
"""

from __future__ import annotations

import math

from femdem.dem.laws.hentz import HentzParams

DEFAULT_PARAMS = HentzParams(young_de=29237792504.471684, stiffness_ratio=0.18877825430799478,
                             tensile_strength=2301467.6560427668, cohesion=5835437.886284853,
                             friction_angle=math.radians(30.0), contact_friction_angle=math.radians(30.0),
                             softening=5.0, gamma=1.5, rolling_stiffness=0.2)
#: macroscopic density of the built-in concrete [kg/m^3]
DEFAULT_DENSITY = 2400.0
#: the macroscopic targets of that calibration [Pa] and [-]
TARGET_YOUNG, TARGET_POISSON = 34e9, 0.2
TARGET_TENSILE_STRENGTH, TARGET_COMPRESSIVE_STRENGTH = 3.2e6, 38e6

#: the same targets calibrated with the free-surface correction (`femdem.dem.surface`) and E measured on a gauge
#: over the specimen's middle, the output of
#:     femdem calibrate --young 34e9 --poisson 0.2 --tensile-strength 3.2e6 --compressive-strength 38e6 \
#:         --surface-factor auto --modulus gauge --out p.toml
#: (c from the size-independence condition on the full specimen and its half-width twin; achieved E 34.0 GPa,
#: nu 0.1998, f_t 3.19 MPa, f_c 37.6 MPa): `examples/params/c30_surface.toml`, the set for members with few spheres
#: across (docs/bending.md).
SURFACE_PARAMS = HentzParams(young_de=22282622284.607708, stiffness_ratio=0.21665984555362983,
                             tensile_strength=2056155.3610193036, cohesion=5306565.838773338,
                             friction_angle=math.radians(30.0), contact_friction_angle=math.radians(30.0),
                             softening=5.0, gamma=1.5, rolling_stiffness=0.2, surface_factor=2.768080352265708)
#: the first free-surface set, E between the platens (`femdem calibrate ... --surface-factor auto`):
#: `examples/params/c30_surface_platens.toml`, with which the 8 m/s slab of docs/adaptive.md was run
SURFACE_PLATENS_PARAMS = HentzParams(young_de=24254616660.731213, stiffness_ratio=0.21363033369473922,
                                     tensile_strength=2079040.108901083, cohesion=5309857.586849559,
                                     friction_angle=math.radians(30.0), contact_friction_angle=math.radians(30.0),
                                     softening=5.0, gamma=1.5, rolling_stiffness=0.2,
                                     surface_factor=2.551816358185447)
#: the same targets with the free-surface correction that makes the calibration specimen bend at its axial
#: modulus (both on a gauge), the output of
#:     femdem calibrate --young 34e9 --poisson 0.2 --tensile-strength 3.2e6 --compressive-strength 38e6 \
#:         --surface-factor flexural --modulus gauge --out p.toml
#: (c 2.143 from the flexural condition on the full specimen; achieved E 34.0 GPa, nu 0.1998, f_t 3.19 MPa,
#: f_c 37.9 MPa): `examples/params/c30_surface_flexural.toml`, the set with which members with 10 spheres across
#: bend at the calibrated E (docs/bending.md)
SURFACE_FLEXURAL_PARAMS = HentzParams(young_de=23900616328.47359, stiffness_ratio=0.20763053235664586,
                                      tensile_strength=2129936.208857082, cohesion=5486688.819972427,
                                      friction_angle=math.radians(30.0), contact_friction_angle=math.radians(30.0),
                                      softening=5.0, gamma=1.5, rolling_stiffness=0.2,
                                      surface_factor=2.143310023147454)
