"""femdem.dem.order: the Morton numbering of a packing (keys against a bit-by-bit interleave, a permutation,
neighbours close in memory, the same whatever the input order)."""

import re

import numpy as np
import pytest

from femdem.dem.links import create_links
from femdem.dem.order import locality, morton_keys, morton_order
from femdem.dem.packing import pack_region
from femdem.dem.regions import Box
from femdem.errors import InputError


def interleave(i: int, j: int, k: int) -> int:
    """The Morton key of cell (i, j, k), one bit at a time (bit b of i to 3 b, of j to 3 b + 1, of k to 3 b + 2)."""
    key = 0
    for b in range(21):
        key |= ((i >> b) & 1) << (3 * b) | ((j >> b) & 1) << (3 * b + 1) | ((k >> b) & 1) << (3 * b + 2)
    return key


def test_keys_interleave_the_cell_indices_bit_by_bit():
    rng = np.random.default_rng(3)
    ijk = np.vstack([[0, 0, 0], rng.integers(0, 2**21, (200, 3)), [2**21 - 1] * 3])
    x = (ijk + 0.5) * 1e-3                          # cell centres of a 1 mm grid
    x[0] = 0.0                                      # and a point at its corner, the grid's anchor
    keys = morton_keys(x, 1e-3)
    expect = [interleave(*(int(v) for v in row)) for row in ijk]
    np.testing.assert_array_equal(keys, np.array(expect, np.uint64))


def test_the_curve_visits_the_eight_octants_of_a_cube_in_z_order():
    x = np.array([[i, j, k] for k in (0, 1) for j in (0, 1) for i in (0, 1)], float)[::-1] + 0.5
    order = morton_order(x, 1.0)
    np.testing.assert_array_equal(x[order], [[i + 0.5, j + 0.5, k + 0.5] for k in (0, 1) for j in (0, 1)
                                             for i in (0, 1)])


@pytest.fixture(scope="module")
def packing():
    pk = pack_region(Box((0, 0, 0), (0.02, 0.02, 0.02)), 1e-3, 0.25, seed=4)
    return pk.particle_x, pk.particle_radius


def test_the_order_is_a_permutation_that_brings_linked_spheres_together(packing):
    x, r = packing
    rng = np.random.default_rng(0)
    shuffle = rng.permutation(len(x))
    xs, rs = x[shuffle], r[shuffle]
    order = morton_order(xs, radius=rs)
    assert np.array_equal(np.sort(order), np.arange(len(x)))
    shuffled_links, _ = create_links(xs, rs, 1.5)
    sorted_links, _ = create_links(xs[order], rs[order], 1.5)
    assert len(sorted_links) == len(shuffled_links)
    # a shuffled numbering puts a link's spheres ~ n/3 rows apart; along the curve a few dozen
    assert locality(shuffled_links) > 0.2 * len(x)
    assert locality(sorted_links) < 0.05 * len(x)


def test_the_order_depends_on_the_positions_only(packing):
    """Two numberings of the same spheres come out of the curve as the same sequence of spheres."""
    x, r = packing
    perm = np.random.default_rng(1).permutation(len(x))
    a = x[morton_order(x, radius=r)]
    b = x[perm][morton_order(x[perm], radius=r[perm])]
    np.testing.assert_array_equal(a, b)


def test_a_span_of_more_than_two_million_cells_coarsens_the_grid():
    x = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 0.5, 0.5]])
    keys = morton_keys(x, 1e-9)                     # 1e9 cells along x: the grid doubles until 2^21 span it
    assert keys.dtype == np.uint64 and len(set(keys.tolist())) == 3
    assert np.array_equal(morton_order(x, 1e-9), [0, 2, 1])


@pytest.mark.parametrize("x, cell, message", [(np.zeros((3, 2)), 1.0, "must be (n, 3)"),
                                              (np.zeros((3, 3)), 0.0, "positive length"),
                                              (np.zeros((3, 3)), float("nan"), "positive length")])
def test_bad_input(x, cell, message):
    with pytest.raises(InputError, match=re.escape(message)):
        morton_keys(x, cell)
