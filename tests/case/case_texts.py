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
