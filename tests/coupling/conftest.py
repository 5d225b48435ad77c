import numpy as np
import pytest


@pytest.fixture(scope="module")
def block():
    """The patch-study block: 6^3 hex8 of 4 mm, 2^3 DE core, one overlap layer, ~480 spheres."""
    from femdem.studies.patch import QUICK, build_block

    return build_block(dict(QUICK))


@pytest.fixture
def compatible():
    return random_compatible


def random_compatible(sol, model, seed=0, amplitude=1.0):
    """Random FE and sphere velocities, the coupled spheres given the compatible K v, H v."""
    rng = np.random.default_rng(seed)
    sol.fe_state.node_v[:] = amplitude * rng.standard_normal(sol.fe_state.node_v.shape)
    sol.dem.state.particle_v[:] = amplitude * rng.standard_normal(sol.dem.state.particle_v.shape)
    c = model.coupled
    sol.dem.state.particle_v[c] = (model.K @ sol.fe_state.node_v.reshape(-1)).reshape(-1, 3)
    sol.dem.state.particle_omega[c] = (model.H @ sol.fe_state.node_v.reshape(-1)).reshape(-1, 3)
