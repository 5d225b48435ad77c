"""A case with dem.surface_factor: its free faces, and only those, are the layer (femdem.dem.surface)."""

from case_texts import COUPLED_CASE

from femdem.case.builder import build
from femdem.case.load import load_case

DEM_TEXT = """
[dem]
surface_factor = 2.0
[dem.packing]
region = { shape = "box", lo = [0.0, 0.0, 0.0], hi = [0.012, 0.012, 0.024] }
radius = 1.5e-3
[run]
duration = 1e-6
"""


def test_case_marks_the_free_faces(tmp_path):
    (tmp_path / "case.toml").write_text(DEM_TEXT)
    loaded = load_case(tmp_path / "case.toml")
    part = build(loaded).parts[0]
    dem = part.solver.model
    assert dem.params.surface_factor == 2.0 and dem.particle_surface is not None
    assert f"free-surface layer: {int(dem.particle_surface.sum())} spheres" in part.describe()
    assert 0.2 < dem.particle_surface.mean() < 0.95
    # coupled: the core's spheres next to the FE mesh are not on a free face, those at the slab's faces are
    text = COUPLED_CASE.replace("[dem]\n", "[dem]\nsurface_factor = 2.0\n", 1)
    (tmp_path / "coupled.toml").write_text(text)
    part = build(load_case(tmp_path / "coupled.toml")).parts[0]
    model = part.solver.dem.model
    x, r, s = model.particle_x0, model.particle_radius, model.particle_surface
    at_face = (x[:, 2] < 1.05 * r) | (x[:, 2] > 0.02 - 1.05 * r)
    inner = (x[:, 2] > 2.0 * r) & (x[:, 2] < 0.02 - 2.0 * r)
    assert s[at_face].all() and not s[inner].any()


def test_coupled_case_takes_the_incompatible_modes(tmp_path):
    """fem.incompatible_modes reaches the coupled model's FE part (its element stiffness is the condensed one)."""
    from femdem.fem.model import stiffness_matrix

    models = []
    for flag in ("false", "true"):
        path = tmp_path / f"c_{flag}.toml"
        path.write_text(COUPLED_CASE.replace("young = 34e9\n", f"young = 34e9\nincompatible_modes = {flag}\n", 1))
        models.append(build(load_case(path)).parts[0].solver.model.fe)
    plain, inc = (stiffness_matrix(m).tocsr() for m in models)
    assert plain.shape == inc.shape and abs(plain - inc).max() > 1e-3 * abs(plain).max()
