"""femdem study bending (quick): the DEM strip's flexural modulus in four-point bending against hex8 and the
closed form, with and without the free-surface correction, and the causes it reports."""

import csv
import json

import pytest

from femdem.cli import main


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("bending") / "b"
    rc = main(["study", "bending", "--quick", "--quiet", "--set", "across=5,8", "--set", "prism_across=5,8",
               "--out", str(out)])
    assert rc == 0
    return out, json.loads((out / "summary.json").read_text())


def test_design_keys_and_files(study):
    out, s = study
    assert s["spheres_across"] == [5, 8] and len(s["stiffness_ratio"]) == 2
    rows = list(csv.DictReader((out / "bending.csv").open()))
    assert {r["model"] for r in rows} == {"fe", "fe_incompatible", "dem", "dem_cut", "prism"}
    assert (out / "bending.png").stat().st_size > 10_000


def test_fe_meets_the_closed_form(study):
    """Pure bending between the loads: E_b = M / (kappa I) is E exactly for the continuum; hex8 with incompatible
    modes gives it at T/4 already, plain hex8 locks (too stiff) and converges to it."""
    _, s = study
    inc, plain = s["fe_incompatible_flexural_modulus"], s["fe_flexural_modulus"]
    for d in ("4", "8"):
        assert abs(inc[d] / 34e9 - 1) < 1e-5
    assert plain["4"] > plain["8"] > 34e9 and plain["8"] / 34e9 - 1 < 0.01


def test_dem_strips_and_the_causes(study):
    _, s = study
    builtin, surface, cut = s["stiffness_ratio"], s["surface_stiffness_ratio"], s["cut_stiffness_ratio"]
    # today's DEM is softer than the continuum, more so with fewer spheres across
    assert builtin[0] < builtin[1] < 1.0
    # the free-surface factor and sphere centres filling the strip both stiffen it, at every size
    for b, c, cp, k in zip(builtin, surface, s["surface_platens_stiffness_ratio"], cut):
        assert c > b and cp > b and k > b
    # the flexural condition's c (2.14, below the size-independence c 2.77) stiffens less than the latter: the
    # section's outer fibres, which bending weights, were what the larger c over-stiffened
    for b, c, f in zip(builtin, surface, s["surface_flexural_stiffness_ratio"]):
        assert b < f < c
    assert s["surface_flexural_factor"] < s["surface_factor"]
    # the prisms: the built-in modulus grows with the spheres across, the corrected one much less
    e_b, e_s = s["uniaxial_young_gauge"]["builtin"], s["uniaxial_young_gauge"]["surface"]
    assert e_b[1] / e_b[0] > 1.1 and abs(e_s[1] / e_s[0] - 1) < 0.5 * (e_b[1] / e_b[0] - 1)
    # the wall layer of the packing is looser than its middle
    prof = s["wall_profile"]
    assert prof["solid_fraction"][0] < 0.6 * prof["middle_solid_fraction"]
