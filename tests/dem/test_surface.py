"""The free-surface layer of a packing and its links' correction (femdem.dem.surface), in the model, the case and
the calibration."""

from dataclasses import replace

import numpy as np
import pytest

from femdem.dem.model import build_model, with_params
from femdem.dem.packing import pack_region
from femdem.dem.regions import Box
from femdem.dem.surface import box_inside, free_surface_spheres, surface_link_factor
from femdem.errors import InputError
from femdem.materials.builtin import DEFAULT_PARAMS, SURFACE_PARAMS
from femdem.materials.calibration import (
    specimen_surface,
    surface_factor_for_flexure,
    surface_factor_for_size_independence,
)
from femdem.materials.params_file import read_params, write_params
from femdem.materials.virtual_tests import elastic_static, flexural_modulus, make_specimen

LO, HI = np.zeros(3), np.array([0.02, 0.02, 0.04])


@pytest.fixture(scope="module")
def prism():
    pk = pack_region(Box(LO, HI), 2e-3, 0.25, seed=3)
    return pk.particle_x, pk.particle_radius


def test_layer_is_the_spheres_at_the_faces(prism):
    x, r = prism
    surface = free_surface_spheres(x, r, box_inside(LO, HI))
    gap = np.min(np.concatenate([x - LO, HI - x], axis=1), axis=1) / r - 1.0
    # every sphere touching a face (the packing's first layer sits at gap 0) is in, none of the inner ones
    assert surface[gap < 0.05].all() and not surface[gap > 0.51].any()
    assert 0.2 < surface.mean() < 0.9
    lateral = specimen_surface(x, r, LO, HI)
    assert not lateral[(gap < 0.05) & np.all((x[:, :2] - LO[:2] > 1.6 * r[:, None]) &
                                             (HI[:2] - x[:, :2] > 1.6 * r[:, None]), axis=1)].any()


def test_link_sections_scaled_between_two_surface_spheres(prism):
    x, r = prism
    surface = free_surface_spheres(x, r, box_inside(LO, HI))
    p = replace(DEFAULT_PARAMS, surface_factor=2.5)
    plain = build_model(x, r, DEFAULT_PARAMS, density=2400.0)
    model = build_model(x, r, p, density=2400.0, surface=surface)
    both = surface[model.link_pairs[:, 0]] & surface[model.link_pairs[:, 1]]
    assert both.any() and (~both).any()
    for name in ("link_kn", "link_ks", "link_kr", "link_fn_max", "link_coh0"):
        ratio = getattr(model, name) / getattr(plain, name)
        np.testing.assert_allclose(ratio[both], 2.5, rtol=1e-12, err_msg=name)
        np.testing.assert_allclose(ratio[~both], 1.0, rtol=1e-12, err_msg=name)
    # with_params keeps the layer; factor 1 or no layer: today's model
    again = with_params(model, replace(p, young_de=2 * p.young_de))
    np.testing.assert_allclose(again.link_kn, 2 * model.link_kn, rtol=1e-12)
    assert surface_link_factor(model.link_pairs, surface, 1.0) is None
    np.testing.assert_array_equal(build_model(x, r, DEFAULT_PARAMS, density=2400.0, surface=surface).link_kn,
                                  plain.link_kn)


def test_factor_below_one_refused():
    with pytest.raises(InputError, match="surface_factor"):
        replace(DEFAULT_PARAMS, surface_factor=0.5)


def test_params_file_round_trip(tmp_path):
    path = tmp_path / "p.toml"
    write_params(path, SURFACE_PARAMS, 2400.0)
    params, _ = read_params(path)
    assert params == SURFACE_PARAMS
    old = tmp_path / "old.toml"         # a file from before the key: the correction off
    old.write_text("\n".join(line for line in path.read_text().splitlines() if "surface_factor" not in line))
    assert read_params(old)[0].surface_factor == 1.0


def test_size_independence_factor_flattens_the_modulus():
    """The c found on an 8-across prism and its 4-across twin makes a third size (12 across) as stiff: a check
    the condition did not see; without the correction the 12-across prism is more than 5 % stiffer."""
    lo, hi = np.zeros(3), np.array([0.024, 0.024, 0.03])
    pk = pack_region(Box(lo, hi), 1.5e-3, 0.25, seed=1)
    c, info = surface_factor_for_size_independence(DEFAULT_PARAMS, pk.particle_x, pk.particle_radius, lo, hi,
                                                   log=lambda s: None)
    assert 1.5 < c < 5.0
    assert abs(info["young_half"] / info["young_full"] - 1) < 2e-3
    big_hi = np.array([0.036, 0.036, 0.03])
    big = pack_region(Box(lo, big_hi), 1.5e-3, 0.25, seed=1)

    def young(x, r, h, params):
        m = build_model(x, r, params, density=2400.0, surface=specimen_surface(x, r, lo, h))
        return elastic_static(m, make_specimen(x, r, lo, h))[0]

    on = replace(DEFAULT_PARAMS, surface_factor=c)
    e_on = young(big.particle_x, big.particle_radius, big_hi, on)
    assert abs(e_on / info["young_full"] - 1) < 0.05
    e_off = [young(pk.particle_x, pk.particle_radius, hi, DEFAULT_PARAMS),
             young(big.particle_x, big.particle_radius, big_hi, DEFAULT_PARAMS)]
    assert e_off[1] / e_off[0] > 1.05


def test_shipped_surface_params_keep_the_modulus_on_a_smaller_specimen():
    """SURFACE_PARAMS were calibrated on the full specimen (12 across, E on a gauge); on the quick one (7.5 across,
    not seen by the calibration) the gauge E stays within 3 % of 34 GPa, where the built-in calibration (E between
    the platens) loses 10 % of its platen E."""
    from femdem.materials.builtin import TARGET_YOUNG
    from femdem.materials.specimen import default_specimen

    x, r, lo, hi = default_specimen(True)
    surface = specimen_surface(x, r, lo, hi)
    spec = make_specimen(x, r, lo, hi)
    e_surface = elastic_static(build_model(x, r, SURFACE_PARAMS, density=2400.0, surface=surface), spec, "gauge")[0]
    e_builtin = elastic_static(build_model(x, r, DEFAULT_PARAMS, density=2400.0), spec)[0]
    assert abs(e_surface / TARGET_YOUNG - 1) < 0.03
    assert e_builtin / TARGET_YOUNG < 0.93


@pytest.mark.parametrize("modulus", ["platens", "gauge"])
def test_flexural_modulus_of_a_fibre_lattice(modulus):
    """A cubic lattice of n x n fibres along z, linked only along the axes with no shear or moment stiffness:
    every fibre stretches on its own, so E = k / a and, over the nominal section n a wide,
    E_f = E (1 - 1/n^2) exactly (the fibres' sum of x^2 against the section's integral)."""
    n, m, a = 6, 10, 2e-3
    ijk = np.stack(np.meshgrid(np.arange(n), np.arange(n), np.arange(m), indexing="ij"), axis=-1).reshape(-1, 3)
    x = (ijk + 0.5) * a
    r = np.full(len(x), 0.5 * a)
    lo, hi = np.zeros(3), np.array([n * a, n * a, m * a])
    p = replace(DEFAULT_PARAMS, stiffness_ratio=0.0, rolling_stiffness=0.0, gamma=1.2)
    model = build_model(x, r, p, density=2400.0)
    assert model.n_links == 3 * n * n * m - 2 * n * m - n * n        # axis neighbours only
    spec = make_specimen(x, r, lo, hi)
    young = elastic_static(model, spec, modulus)[0]
    k = float(model.link_kn[0])
    if modulus == "gauge":
        assert young == pytest.approx(k / a, rel=1e-8)
    assert flexural_modulus(model, spec, lo, hi, modulus) / young == pytest.approx(1 - 1 / n**2, rel=1e-8)


def test_flexural_factor_is_the_root_of_its_condition():
    """`surface_factor_for_flexure` returns the c at which the specimen's flexural and axial moduli cross (solves
    either side of it, apart from the search's), between no correction, where the specimen bends softer than it
    stretches (the missing band is at the outer fibres), and the size-independence c, where it bends stiffer."""
    from femdem.materials.specimen import default_specimen

    x, r, lo, hi = default_specimen(True)
    c, info = surface_factor_for_flexure(SURFACE_PARAMS, x, r, lo, hi, log=lambda s: None)
    spec = make_specimen(x, r, lo, hi)
    base = build_model(x, r, SURFACE_PARAMS, density=2400.0, surface=specimen_surface(x, r, lo, hi))

    def ratio(factor):
        m = with_params(base, replace(SURFACE_PARAMS, surface_factor=factor))
        return flexural_modulus(m, spec, lo, hi, "gauge") / elastic_static(m, spec, "gauge")[0]

    assert ratio(c - 0.1) < 1.0 < ratio(c + 0.1)
    assert info["flexural_young"] / info["young"] == pytest.approx(ratio(c), rel=1e-9)   # the pair at c, reported
    assert ratio(1.0) < 0.95 and ratio(SURFACE_PARAMS.surface_factor) > 1.01
    assert 1.0 < c < SURFACE_PARAMS.surface_factor


def test_shipped_flexural_params_bend_an_unseen_beam_at_its_modulus():
    """SURFACE_FLEXURAL_PARAMS (c from the full specimen, 12 across) on a member the condition did not see: a
    0.4 m strip with 8 spheres across in four-point bending (femdem study bending's protocol) bends within 5 % of
    its own axial modulus (the issue's goal for a slab), where the size-independence set bends 10 % stiffer and
    the uncorrected layer 10 % softer."""
    from femdem.materials.builtin import SURFACE_FLEXURAL_PARAMS
    from femdem.studies import bending

    opts = bending.parse_options({"length": 0.4, "width": 0.04, "thickness": 0.04}, True)
    xs, rs = bending.strip_packing(opts, 8)
    strip = bending.strip_model(opts, xs, rs)

    def ratio(params):
        model = with_params(strip, params)
        return bending.dem_flexural_modulus(opts, model) / bending.dem_axial_modulus(opts, model)

    assert abs(ratio(SURFACE_FLEXURAL_PARAMS) - 1) < 0.05
    assert ratio(SURFACE_PARAMS) > 1.08 and ratio(replace(SURFACE_PARAMS, surface_factor=1.0)) < 0.92
