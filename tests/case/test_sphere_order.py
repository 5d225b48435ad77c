"""The case numbers its spheres along the Morton curve (`dem.packing.order`): the outputs carry the user's ids, the
output's packing.txt reads like the input, and the physics is that of the file's order to round-off."""

import json

import meshio
import numpy as np
import pytest
from run_helpers import restart_halfway
from test_run import pvd_files

from femdem.cli import main
from femdem.dem.packing import pack_region
from femdem.dem.packing_file import read_packing, write_packing
from femdem.dem.regions import Box
from femdem.io.checkpoint import read_checkpoint

# a column squeezed by a platen started at 0.2 m/s (a few links break under it, the same in both numberings)
CASE = """
[dem]
gamma = 1.2

[dem.packing]
file = "packing.txt"
order = "{order}"

[[supports]]
name = "bottom"
region = {{ shape = "box", lo = [-1, -1, -1], hi = [1, 1, 0.0015] }}
fixed = ["x", "y", "z"]

[[supports]]
name = "top"
region = {{ shape = "box", lo = [-1, -1, 0.0225], hi = [1, 1, 1] }}
velocity = {{ x = 0.0, y = 0.0, z = -0.2 }}

[output]
frames = 2
links = true

[run]
duration = 6e-5
checkpoint_every = 150
"""


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The same shuffled packing file run numbered along the curve and as given."""
    folder = tmp_path_factory.mktemp("order")
    pk = pack_region(Box((0, 0, 0), (0.012, 0.012, 0.024)), 1.2e-3, 0.3, seed=1)
    perm = np.random.default_rng(5).permutation(len(pk.particle_x))
    write_packing(folder / "packing.txt", pk.particle_x[perm], pk.particle_radius[perm], header="shuffled")
    out = {}
    for order in ("morton", "given"):
        (folder / f"{order}.toml").write_text(CASE.format(order=order))
        out[order] = folder / order
        assert main(["run", str(folder / f"{order}.toml"), "--out", str(out[order]), "--quiet"]) == 0
    return folder, out


def frame(out, k, name="particles"):
    return meshio.read(out / pvd_files(out / f"{name}.pvd")[k][1])


def test_the_spheres_carry_the_rows_of_the_file(runs):
    folder, out = runs
    x, r = read_packing(folder / "packing.txt")
    first = frame(out["morton"], 0)
    ids = first.point_data["id"]
    assert np.array_equal(np.sort(ids), np.arange(len(x)))
    assert not np.array_equal(ids, np.arange(len(x)))            # the file was shuffled: the model renumbered it
    np.testing.assert_array_equal(first.points, x[ids])
    np.testing.assert_array_equal(first.point_data["radius"], r[ids])
    np.testing.assert_array_equal(frame(out["given"], 0).point_data["id"], np.arange(len(x)))
    # the output's packing.txt is the input's spheres in the input's order
    xo, ro = read_packing(out["morton"] / "packing.txt")
    np.testing.assert_array_equal(xo, x)
    np.testing.assert_array_equal(ro, r)
    np.testing.assert_array_equal(read_checkpoint(out["morton"] / "checkpoint.npz")["dem/model/particle_id"], ids)


def test_the_curve_brings_linked_spheres_together(runs):
    _, out = runs
    gap = {o: float(np.median(np.abs(np.diff(frame(out[o], -1, "links").cells_dict["line"], axis=1))))
           for o in out}
    assert gap["morton"] < 0.25 * gap["given"], gap       # ~200 spheres: 8 rows against 61


def test_both_numberings_give_the_same_motion(runs):
    _, out = runs
    a, b = frame(out["morton"], -1), frame(out["given"], -1)
    back = np.argsort(a.point_data["id"])
    disp = b.point_data["displacement"]
    assert np.abs(disp).max() > 1e-6                              # the column was squeezed
    np.testing.assert_allclose(a.point_data["displacement"][back], disp, rtol=0, atol=1e-9 * np.abs(disp).max())
    sa, sb = (json.loads((out[o] / "summary.json").read_text())["dem"] for o in ("morton", "given"))
    assert sa["n_links"] == sb["n_links"] and sa["broken_links"] == sb["broken_links"]
    assert sa["max_displacement"] == pytest.approx(sb["max_displacement"], rel=1e-9)


def test_a_renumbered_run_restarts_bitwise(runs, tmp_path):
    folder, out = runs
    mid, rest = restart_halfway(folder / "morton.toml", out["morton"], tmp_path, 6e-5 / 2)
    np.testing.assert_array_equal(frame(rest, -1).point_data["id"], frame(out["morton"], -1).point_data["id"])
