"""Small cases shared by the case tests (a few hundred spheres, a few hundred steps)."""

DEM_CASE = """
[dem]
gamma = 1.05

[dem.packing]
region = { shape = "box", lo = [0.0, 0.0, 0.0], hi = [0.012, 0.012, 0.024] }
radius = 1.2e-3

[[supports]]
name = "bottom"
region = { shape = "box", lo = [-1, -1, -1], hi = [1, 1, 0.0015] }
fixed = ["x", "y", "z"]

[[supports]]
name = "top"
region = { shape = "box", lo = [-1, -1, 0.0225], hi = [1, 1, 1] }
velocity = { x = 0.0, y = 0.0, z = -5.0 }

[output]
frames = 4
links = true

[run]
duration = 1.2e-4
checkpoint_every = 200
"""

FE_CASE = """
[fem]
box = { lo = [0.0, 0.0, 0.0], hi = [0.2, 0.02, 0.02], elem_size = 0.01 }

[[supports]]
name = "end"
region = { shape = "plane", axis = "x", value = 0.0 }
velocity = { x = 1.0 }
history = "smooth_step"
time = 2e-5

[output]
frames = 3

[run]
duration = 4e-5
"""

COUPLED_CASE = """
# a small slab: DE core under a rigid sphere, one overlap layer, FE around it
[dem]
[dem.packing]
region = { shape = "box", lo = [0.03, 0.01, 0.0], hi = [0.07, 0.05, 0.02] }
radius = 1.5e-3
seed = 2

[fem]
box = { lo = [0.0, 0.0, 0.0], hi = [0.1, 0.06, 0.02], elem_size = 0.005 }
young = 34e9

[coupling]
region = { shape = "box", lo = [0.035, 0.015, 0.0], hi = [0.065, 0.045, 0.02] }
layers = 1

[impactor]
radius = 0.008
density = 7800.0
position = [0.05, 0.03, 0.0282]
velocity = [0.0, 0.0, -20.0]

[[supports]]
name = "ends"
region = { shape = "box", lo = [-1.0, -1.0, -1.0], hi = [0.005, 1.0, 0.0] }
fixed = ["z"]

[[supports]]
name = "far"
region = { shape = "box", lo = [0.095, -1.0, -1.0], hi = [1.0, 1.0, 0.0] }
fixed = ["z"]

[[output.monitors]]
name = "back"
point = [0.05, 0.03, 0.0015]

[[output.monitors]]
name = "fe"
point = [0.02, 0.03, 0.0]

[output]
frames = 3

[run]
duration = 6e-5
checkpoint_every = 100
"""
