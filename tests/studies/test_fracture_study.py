"""femdem study fracture (quick): the fracture energy of a notched beam against the fib MC2010 estimate."""

import json

import numpy as np
import pytest

from femdem.cli import main
from femdem.materials.criteria import mc2010_fracture_energy


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("fracture") / "f"
    assert main(["study", "fracture", "--quick", "--quiet", "--out", str(out)]) == 0
    return out, json.loads((out / "summary.json").read_text())


def test_design_keys(study):
    """The DESIGN.md keys: G_F of the first beam, the MC2010 target for the f_c the study measured, their error."""
    out, s = study
    assert s["target_fracture_energy"] == pytest.approx(mc2010_fracture_energy(s["compressive_strength"]))
    assert s["relative_error"] == pytest.approx(s["fracture_energy"] / s["target_fracture_energy"] - 1.0)
    assert s["fracture_energy"] == s["beams"][0]["fracture_energy"] > 0
    beam = s["beams"][0]
    assert beam["depth"] == 0.04 and beam["stopped_by"] == "load"
    assert beam["fracture_energy"] == pytest.approx((beam["work"] + beam["tail_work"]) / (0.016 * 0.02))
    assert s["characteristic_length"] == pytest.approx(s["young_modulus"] * s["fracture_energy"]
                                                       / s["tensile_strength"] ** 2)
    assert (out / "fracture.png").stat().st_size > 10_000


def test_curve_csv(study):
    """fracture.csv holds the curve whose area is the work of fracture."""
    out, s = study
    data = np.loadtxt(out / "fracture.csv", delimiter=",", skiprows=1)
    d, P = data[:, 1], data[:, 2]
    assert np.sum(P[1:] * np.diff(d)) == pytest.approx(s["beams"][0]["work"], rel=1e-9)
    assert P.max() == pytest.approx(s["beams"][0]["peak_load"])


@pytest.mark.parametrize("opt, msg", [("depths=0,0.1", "beam depths > 0"), ("width=-1", "width=-1.0: must be > 0"),
                                      ("stop_fraction=2", "must be in (0, 1)"), ("softening=-1", "must be > 0"),
                                      ("control=load", "--set control=load: must be auto, cmod")])
def test_bad_options(tmp_path, capsys, opt, msg):
    out = tmp_path / "bad"
    assert main(["study", "fracture", "--quick", "--quiet", "--set", opt, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert msg in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
