"""The calibration acceptance test: calibrate on the quick specimen, then the uniaxial study with those
parameters must give E and nu within 3 % and f_t, f_c within 5 % of the targets (issue: DEM core)."""

import json

import meshio
import numpy as np
import pytest

from femdem.cli import main
from femdem.materials.builtin import SURFACE_PARAMS
from femdem.materials.params_file import read_params

TARGETS = {"young_modulus": 34e9, "poisson_ratio": 0.2, "tensile_strength": 3.2e6, "compressive_strength": 38e6}


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    d = tmp_path_factory.mktemp("calib")
    params = d / "params.toml"
    rc = main(["calibrate", "--young", "34e9", "--poisson", "0.2", "--tensile-strength", "3.2e6",
               "--compressive-strength", "38e6", "--quick", "--quiet", "--out", str(params)])
    assert rc == 0
    out = d / "study"
    rc = main(["study", "uniaxial", "--quick", "--quiet", "--params", str(params), "--out", str(out)])
    assert rc == 0
    return params, out, json.loads((out / "summary.json").read_text())


def test_calibrated_parameters_reproduce_the_targets(calibrated):
    _, _, summary = calibrated
    for key, tol in (("young_modulus", 0.03), ("poisson_ratio", 0.03), ("tensile_strength", 0.05),
                     ("compressive_strength", 0.05)):
        assert abs(summary[key] / TARGETS[key] - 1.0) <= tol, (key, summary[key])


def test_strain_rate_is_quasi_static(calibrated):
    _, _, summary = calibrated
    assert summary["rate_check_relative_change"] < 0.02


def test_params_file_round_trip(calibrated):
    params, _, summary = calibrated
    p, density = read_params(params)
    assert density == 2400.0
    assert p.rolling_stiffness == 0.2 and p.gamma == 1.5
    assert p.young_de == pytest.approx(summary["params"]["young_de"], rel=1e-15)


def test_study_outputs(calibrated):
    _, out, summary = calibrated
    for mode, sign in (("tension", 1.0), ("compression", -1.0)):
        curve = np.loadtxt(out / f"{mode}.csv", delimiter=",", skiprows=1)
        assert curve.shape[1] == 2 and len(curve) > 50
        assert np.max(sign * curve[:, 1]) == pytest.approx(summary["tensile_strength" if mode == "tension"
                                                                  else "compressive_strength"], rel=1e-12)
        pvd = (out / f"{mode}_particles.pvd").read_text()
        assert pvd.count("<DataSet") == 2
        peak = meshio.read(out / f"{mode}_particles_00000.vtu")
        after = meshio.read(out / f"{mode}_particles_00001.vtu")
        assert len(peak.points) == summary["n_particles"]
        # more links broken after failure than at the peak
        assert after.point_data["damage"].mean() > peak.point_data["damage"].mean()
        links = meshio.read(out / f"{mode}_links_00001.vtu")
        assert links.cells_dict["line"].shape == (summary["n_links"], 2)
        assert links.cell_data["damage"][0].max() == 1.0
    assert (out / "stress_strain.png").stat().st_size > 10_000
    p, _ = read_params(out / "case.toml")               # the resolved input reads back as parameters
    assert p.young_de == summary["params"]["young_de"]
    assert summary["strength_ratio"] == pytest.approx(summary["compressive_strength"] / summary["tensile_strength"])
    # and what it is: a concrete's f_c / f_t, 8-15 (fib MC2010 f_ctm = 0.3 f_ck^(2/3): f_ck / f_ctm 10.4 at 30 MPa)
    assert 8.0 < summary["strength_ratio"] < 15.0


@pytest.mark.parametrize("condition", ["auto", "flexural"])
def test_calibrate_with_the_surface_factor(tmp_path, capsys, condition):
    """`--surface-factor auto` (the modulus independent of the size) or `flexural` (the specimen bends at its axial
    modulus) finds c, calibrates with it and writes it and its condition: the targets are met as without it."""
    import tomllib

    params = tmp_path / "p.toml"
    rc = main(["calibrate", "--young", "34e9", "--poisson", "0.2", "--tensile-strength", "3.2e6",
               "--compressive-strength", "38e6", "--quick", "--surface-factor", condition, "--modulus", "gauge",
               "--out", str(params)])
    out = capsys.readouterr().out
    assert rc == 0
    p, _ = read_params(params)
    data = tomllib.loads(params.read_text())
    assert 1.5 < p.surface_factor < 5.0
    cal = data["calibration"]
    if condition == "auto":
        assert "the half-width prism's modulus is that of the specimen" in out
        assert abs(cal["surface_young_half"] / cal["surface_young_full"] - 1) < 2e-3
        assert cal["surface_condition"] == "size"
    else:
        assert "the specimen bends at its axial modulus (gauge)" in out
        assert cal["surface_condition"] == "flexural" and cal["surface_flexural_young"] > 0
        # bending asks less of the face layer than size independence (the shipped sets: 2.14 against 2.77)
        assert p.surface_factor < SURFACE_PARAMS.surface_factor
    for key, tol in (("young_modulus", 0.03), ("poisson_ratio", 0.03), ("tensile_strength", 0.05),
                     ("compressive_strength", 0.05)):
        assert abs(cal[f"achieved_{key}"] / TARGETS[key] - 1.0) <= tol, key


def test_calibrate_undamped(tmp_path):
    """`--damping 0` calibrates with undamped tests (the strengths an impact run has) and says so in the file;
    `--rate-dependence` is written for the runs, the calibration itself running the rate-independent law, and
    `--shear-softening` with it (here zeta_s = zeta: the law of the other tests)."""
    import tomllib

    params = tmp_path / "p.toml"
    rc = main(["calibrate", "--young", "34e9", "--poisson", "0.2", "--tensile-strength", "3.2e6",
               "--compressive-strength", "38e6", "--quick", "--quiet", "--damping", "0",
               "--rate-dependence", "mc2010-low", "--shear-softening", "5", "--out", str(params)])
    assert rc == 0
    written = read_params(params)[0]
    assert written.rate_dependence == "mc2010-low" and written.shear_softening == 5.0 == written.softening
    cal = tomllib.loads(params.read_text())["calibration"]
    assert cal["damping"] == 0.0 and cal["converged"]
    for key, tol in (("tensile_strength", 0.03), ("compressive_strength", 0.03)):
        assert abs(cal[f"achieved_{key}"] / TARGETS[key] - 1.0) <= tol, key
