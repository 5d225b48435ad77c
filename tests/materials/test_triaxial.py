"""Triaxial compression (femdem.materials.triaxial) and the multiaxial references (femdem.materials.criteria)."""

import math

import numpy as np
import pytest

from femdem.dem.model import build_model, de_density
from femdem.dem.simulation import DEMSolver
from femdem.errors import InputError
from femdem.materials.builtin import DEFAULT_DENSITY, DEFAULT_PARAMS
from femdem.materials.criteria import mc2010_parameters, ottosen_1977, richart_strength
from femdem.materials.specimen import default_specimen
from femdem.materials.triaxial import (
    Confinement,
    face_areas,
    hydrostatic_mode,
    lateral_faces,
    lateral_stress,
)
from femdem.materials.virtual_tests import make_specimen


def test_ottosen_parameters_reproduce_his_table():
    """Ottosen (1977), f_t / f_c = 0.1: alpha 1.2759, beta 3.1962, c1 11.7365, c2 0.9801, from his four points
    through the one linear solve."""
    p = ottosen_1977(1.0, 0.1)
    for got, ref in ((p.alpha, 1.2759), (p.beta, 3.1962), (p.c1, 11.7365), (p.c2, 0.9801)):
        assert got == pytest.approx(ref, rel=3e-4)


@pytest.mark.parametrize("fcm", [28e6, 38e6, 58e6])
def test_mc2010_surface_passes_through_its_points(fcm):
    fctm = 0.3 * (fcm / 1e6 - 8) ** (2 / 3) * 1e6
    p = mc2010_parameters(fcm, fctm)
    fc2c = (1.2 - fcm / 1e9) * fcm
    for point in ([0, 0, -fcm], [fctm, 0, 0], [0, -fc2c, -fc2c]):
        assert abs(p.value(point)) < 1e-9
    assert p.triaxial_strength(0.0) == pytest.approx(fcm, rel=1e-12)
    # the strength grows with the confinement and on the compressive meridian the point is on the surface
    s = p.triaxial_strength(0.2 * fcm)
    assert s > richart_strength(fcm, 0.2 * fcm) > fcm
    assert abs(p.value([-0.2 * fcm, -0.2 * fcm, -s])) < 1e-9


def test_mc2010_refuses_strengths_it_cannot_fit():
    with pytest.raises(InputError, match="lambda_c / lambda_t"):
        mc2010_parameters(95e6, 5e6)


@pytest.fixture(scope="module")
def specimen():
    x, r, lo, hi = default_specimen(True)
    model = build_model(x, r, DEFAULT_PARAMS, density=de_density(DEFAULT_DENSITY, r, float(np.prod(hi - lo))))
    spec = make_specimen(x, r, lo, hi)
    faces = lateral_faces(x, r, lo, hi)
    return model, spec, faces, hydrostatic_mode(model, spec, faces)


def test_static_hydrostatic_state(specimen):
    """Per unit pressure: sigma_xx = sigma_yy = -1 through the mid-planes (links' forces), the faces' forces p A
    with no net force or moment, the axial strain that of a compressed body."""
    model, spec, faces, mode = specimen
    assert np.allclose(mode.lateral_stress, -1.0, atol=1e-6)
    a, b = Confinement(spec, faces, mode, 1e6).pins     # two distinct spheres of the bottom platen, b along +y
    assert a != b and a in spec.bottom and b in spec.bottom
    assert model.particle_x0[b, 1] - model.particle_x0[a, 1] > 0.25 * faces.size[1]
    assert mode.axial_strain < 0
    load = np.zeros((model.n_particles, 3))
    from femdem.materials.triaxial import pressure_forces

    pressure_forces(spec, faces, 1.0, model.particle_x0, load)
    assert np.abs(load.sum(axis=0)).max() < 1e-9 * face_areas(spec, faces, model.particle_x0)[0]
    moment = np.cross(model.particle_x0 - faces.centre, load).sum(axis=0)
    assert np.abs(moment).max() < 1e-9 * face_areas(spec, faces, model.particle_x0)[0] * 0.03


def test_dynamic_hydrostatic_stage_holds_the_pressure(specimen):
    """The hydrostatic stage brings the specimen to p: inside it sigma_xx, sigma_yy within 1 % of -p, the axial
    stress within 1 %, the displacement within 2 % of the static state's."""
    model, spec, faces, mode = specimen
    p = 3.0e6
    conf = Confinement(spec, faces, mode, p)
    solver = DEMSolver(model, damping=0.4)
    conf.start(solver, 1.0)
    assert np.allclose(conf.hydrostatic_lateral_stress / p, -1.0, atol=0.01)
    assert np.allclose(lateral_stress(solver, spec, faces) / p, -1.0, atol=0.01)
    f = solver.force
    axial = 0.5 * (f[spec.bottom, 2].sum() - f[spec.top, 2].sum()) / spec.area
    assert axial / p == pytest.approx(-1.0, abs=0.01)
    du = solver.state.particle_x - model.particle_x0
    assert np.abs(du - p * mode.u[:, :3]).max() < 0.02 * np.abs(p * mode.u[:, :3]).max()


def test_bad_confinement(specimen):
    _, spec, faces, mode = specimen
    with pytest.raises(InputError, match="must be >= 0"):
        Confinement(spec, faces, mode, -1e6)
    with pytest.raises(InputError, match="must be >= 0"):
        Confinement(spec, faces, mode, math.nan)
    if math.isfinite(mode.capacity):
        with pytest.raises(InputError, match="hydrostatic capacity"):
            Confinement(spec, faces, mode, mode.capacity)


def test_capacity_of_the_full_specimen_admits_the_study():
    """On the full specimen the first inner link yields under a hydrostatic pressure far above the study's
    largest confinement (0.8 f_c ~ 30 MPa), and a pressure above it is refused."""
    x, r, lo, hi = default_specimen(False)
    model = build_model(x, r, DEFAULT_PARAMS, density=de_density(DEFAULT_DENSITY, r, float(np.prod(hi - lo))))
    spec = make_specimen(x, r, lo, hi)
    faces = lateral_faces(x, r, lo, hi)
    mode = hydrostatic_mode(model, spec, faces)
    assert 60e6 < mode.capacity < 1e9
    with pytest.raises(InputError, match="hydrostatic capacity"):
        Confinement(spec, faces, mode, 1.01 * mode.capacity)
    from femdem.materials.triaxial import triaxial_series

    with pytest.raises(InputError, match=r"\(10 f_c\) is at or above the specimen's hydrostatic capacity"):
        triaxial_series(model, spec, faces, mode, 38e6, [0.1, 10.0], strain_rate=1.0, unconfined_peak_strain=2e-3)


def test_equal_biaxial_compression_follows_the_axial_stress():
    """The x faces carry the axial stress as it is measured: inside the specimen sigma_xx is the axial stress and
    sigma_yy ~0 while it is elastic (stopped at 3e-4 strain, half its peak; at the peak the mid-plane measure is
    0.94, the damaged specimen out of static equilibrium); friction-free links (phi_i = 0) keep the test short."""
    import dataclasses

    from femdem.materials.triaxial import biaxial_test

    x, r, lo, hi = default_specimen(True)
    params = dataclasses.replace(DEFAULT_PARAMS, friction_angle=0.0)
    model = build_model(x, r, params, density=de_density(DEFAULT_DENSITY, r, float(np.prod(hi - lo))))
    spec = make_specimen(x, r, lo, hi)
    faces = lateral_faces(x, r, lo, hi)
    res = biaxial_test(model, spec, faces, strain_rate=1.0, stop_drop=0.8, max_strain=3e-4)
    sxx, syy = res.lateral_stress_peak
    assert res.strength > 5e6
    assert sxx / -res.strength == pytest.approx(1.0, abs=0.015)
    assert abs(syy) < 0.015 * res.strength
    with pytest.raises(InputError, match="must be in"):
        biaxial_test(model, spec, faces, strain_rate=1.0, ratio=0.0)


def test_friction_calibration_search(monkeypatch):
    """calibrate_friction's search on a stand-in for the simulated tests (a convex ratio 1 + 0.5 (phi/30)^3 after
    each trial's calibration, so that the Illinois step is exercised): it brackets, converges to the tolerance,
    returns the trial nearest the target, and says when the target lies outside what the bracket reaches."""
    import dataclasses

    from femdem.materials import calibration as cal
    from femdem.materials.concrete import Concrete

    class Result:
        def __init__(self, params):
            self.params = params
            self.achieved = {"compressive_strength": 38e6}
            self.history = [{"f_c": 38e6}]
            self.converged = True

    calls = []
    monkeypatch.setattr(cal, "calibrate", lambda model, spec, targets, **kw: Result(model.params))

    def fake_biaxial(model, spec, faces, **kw):
        phi = math.degrees(model.params.friction_angle)
        calls.append(phi)
        return dataclasses.make_dataclass("R", ["strength"])(38e6 * (1.0 + 0.5 * (phi / 30.0) ** 3))

    import femdem.materials.triaxial as tri
    monkeypatch.setattr(tri, "biaxial_test", fake_biaxial)
    x, r, lo, hi = default_specimen(True)
    model = build_model(x, r, DEFAULT_PARAMS, density=1.0)
    spec = make_specimen(x, r, lo, hi)
    targets = Concrete(young=34e9, poisson=0.2, tensile_strength=3.2e6, compressive_strength=38e6)
    res, info = cal.calibrate_friction(model, spec, targets, 1.16 * 38e6, lo, hi, log=lambda s: None)
    assert info["biaxial_ratio"] == pytest.approx(1.16, rel=0.015)
    assert info["friction_angle_deg"] == pytest.approx(30.0 * 0.32 ** (1 / 3), abs=1.0)   # 20.5 deg
    assert math.degrees(res.params.friction_angle) == pytest.approx(info["friction_angle_deg"])
    assert calls[:2] == pytest.approx([0.0, 30.0]) and 4 <= len(calls) <= 10
    with pytest.raises(InputError, match="above what phi_i <= 30 deg gives"):
        cal.calibrate_friction(model, spec, targets, 1.8 * 38e6, lo, hi, log=lambda s: None)
    with pytest.raises(InputError, match="below what the law reaches on this packing .1.000 at phi_i = 0 deg"):
        cal.calibrate_friction(model, spec, targets, 0.99 * 38e6, lo, hi, log=lambda s: None)


def test_calibrate_report(tmp_path, capsys):
    """`calibrate --report` tests the calibrated concrete in triaxial (0.1, 0.4 f_c) and equal biaxial compression
    and writes the figures beside the calibration; the references are the criteria's own values."""
    import tomllib

    from femdem.cli import main

    out = tmp_path / "p.toml"
    rc = main(["calibrate", "--young", "34e9", "--poisson", "0.2", "--tensile-strength", "3.2e6",
               "--compressive-strength", "38e6", "--friction-angle", "0", "--quick", "--quiet", "--report",
               "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0 and "beyond uniaxial loading" in text and "equal biaxial" in text
    cal = tomllib.loads(out.read_text())["calibration"]
    assert cal["report_confinement_ratios"] == [0.1, 0.4]
    assert cal["report_richart_peak_ratio"] == pytest.approx([1.41, 2.64])
    peaks = cal["report_triaxial_peak_ratio"]
    assert 1.0 < peaks[0] < peaks[1]
    assert 0.9 < cal["report_biaxial_ratio"] < 2.0
    assert cal["report_mc2010_biaxial_ratio"] == pytest.approx(1.2 - cal["achieved_compressive_strength"] / 1e9,
                                                                rel=0.03)
    assert cal["report_rates"] == [10.0, 100.0] and "DIF, tension at 10 /s" in text
    assert 0.9 < cal["report_dif"][0] < 1.5 and cal["report_dif"][1] > 1.1     # inertia at 100 /s
    # the fracture energy of the notched quick beam, beside the fib MC2010 estimate for the f_c it reached
    assert cal["report_mc2010_fracture_energy"] == pytest.approx(73.0 * (cal["report_reference_compressive_strength"]
                                                                         / 1e6) ** 0.18)
    assert 5.0 < cal["report_fracture_energy"] < cal["report_mc2010_fracture_energy"]   # zeta = 5: brittle
    assert "fracture energy [N/m]" in text and "zeta = 5 (not identified" in text
