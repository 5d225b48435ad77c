"""The notched beam in three-point bending (`femdem.materials.fracture`) and the fracture-energy calibration."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from femdem.dem.model import build_model, de_density
from femdem.errors import InputError
from femdem.materials.builtin import DEFAULT_DENSITY, DEFAULT_PARAMS
from femdem.materials.criteria import mc2010_fracture_energy
from femdem.materials.fracture import (
    RECORDS_PER_PERIOD,
    _Bearings,
    beam_packing,
    bending_test,
    make_beam,
    notched_beam_test,
)

DEPTH, WIDTH, RADIUS = 0.04, 0.016, 2.0e-3


@pytest.fixture(scope="module")
def beam_model():
    x, r, lo, hi = beam_packing(DEPTH, WIDTH, RADIUS, 0.3, seed=1)
    beam = make_beam(x, r, lo, hi)
    model = build_model(x, r, DEFAULT_PARAMS, density=de_density(DEFAULT_DENSITY, r, float(np.prod(hi - lo))))
    return model, beam


def test_mc2010_fracture_energy():
    """73 f_cm^0.18 N/m with f_cm in MPa: 140.5 N/m at 38 MPa, 116.6 N/m at 13.9 MPa (1.2^... = 73 * 13.9^0.18)."""
    assert mc2010_fracture_energy(38e6) == pytest.approx(73.0 * 38.0 ** 0.18) == pytest.approx(140.5, abs=0.1)
    assert mc2010_fracture_energy(80e6) / mc2010_fracture_energy(20e6) == pytest.approx(4.0 ** 0.18)
    with pytest.raises(ValueError):
        mc2010_fracture_energy(0.0)


def test_notch_cuts_every_link(beam_model):
    """No link joins the two sides of the notch below its tip, and the ligament above it is linked across."""
    model, beam = beam_model
    x = model.particle_x0
    a, b = model.link_pairs[:, 0], model.link_pairs[:, 1]
    across = np.sign(x[a, 0]) != np.sign(x[b, 0])
    zmid = 0.5 * (x[a, 2] + x[b, 2])
    assert not np.any(across & (zmid < beam.notch_depth - 0.5 * beam.notch_width))
    assert np.count_nonzero(across & (zmid > beam.notch_depth + RADIUS)) > 10
    assert beam.span == pytest.approx(4 * DEPTH) and beam.ligament_area == pytest.approx(WIDTH * DEPTH / 2)


def test_bearings_are_a_free_body(beam_model):
    """The load on the plate and the supports' reactions have no resultant and no moment: nothing clamps the
    cracked halves and the beam does not drift."""
    model, beam = beam_model

    class Stub:
        external_force = np.zeros((model.n_particles, 3))

    bearings = _Bearings(model, beam)
    bearings.apply(Stub, 1000.0)
    f = Stub.external_force
    assert f[:, 2].sum() == pytest.approx(0.0, abs=1e-9)
    assert (f[:, 2] * model.particle_x0[:, 0]).sum() == pytest.approx(0.0, abs=1e-9)
    assert -f[beam.load, 2].sum() == pytest.approx(1000.0)


def test_too_shallow_beam_refused():
    x, r, lo, hi = beam_packing(0.02, 0.016, RADIUS, 0.3, seed=1)
    with pytest.raises(InputError, match="spheres across the ligament"):
        make_beam(x, r, lo, hi)
    with pytest.raises(InputError, match="must be > 0"):
        beam_packing(-0.04, 0.016, RADIUS, 0.3)


def test_beam_mode_is_a_free_body(beam_model):
    """The static mode under the bearings' forces: the supports react the load, the six pins next to nothing (the
    loads are balanced; what the pins do carry, < 2 % of P, is the links' rotation coupling: a rigid rotation of
    two spheres linked across a gap shears their link), and the mode is scaled to a unit deflection."""
    from femdem.materials.fracture import beam_mode
    from femdem.materials.virtual_tests import network_stiffness

    model, beam = beam_model
    u, k, ratio = beam_mode(model, beam)
    f = (network_stiffness(model) @ u.ravel()).reshape(-1, 6)
    bearings = _Bearings(model, beam)
    applied = np.zeros((model.n_particles, 3))
    bearings.forces(applied, k)
    reaction = f[:, :3] - applied
    assert f[beam.supports, 2].sum() == pytest.approx(k, rel=1e-5)
    assert np.abs(reaction[beam.supports]).max() < 0.02 * k
    interior = np.setdiff1d(np.arange(model.n_particles), beam.supports)
    assert np.abs(reaction[interior]).max() < 1e-6 * k
    assert bearings.deflection(u[:, 2]) == pytest.approx(1.0)
    assert 0.3 < ratio < 1.5 and 1e6 < k < 1e8


def test_bending_test_servo_and_work(beam_model):
    """The servo keeps the CMOD on its programme before the peak (to the spring's own lag P / K_s plus 10 %), the
    load falls to the stop fraction after it, and G_F is the work (with its tail) over the ligament."""
    model, beam = beam_model
    res = bending_test(model, beam, cmod_rate=0.016, max_cmod=2.4e-4)
    peak = int(np.argmax(res.load))
    every = res.steps / (len(res.cmod) - 1)
    t = np.arange(len(res.cmod)) * every * res.dt
    k_c = res.elastic_stiffness / res.cmod_ratio
    lag = res.cmod[1:peak] - (0.016 * t[1:peak] - res.load[1:peak] / (4.0 * k_c))
    assert np.abs(lag).max() < 0.1 * res.cmod[peak]
    assert res.stopped_by == "load" and res.load[-1] < 0.02 * res.peak_load
    assert res.fracture_energy == pytest.approx((res.work + res.tail_work) / res.ligament_area)
    absorbed = res.work + res.tail_work + res.initial_kinetic_energy - res.kinetic_energy - res.elastic_energy
    assert res.absorbed_energy == pytest.approx(absorbed / res.ligament_area)
    assert 0 < res.damping_work < res.work and 0 < res.absorbed_energy < res.fracture_energy
    assert res.work == pytest.approx(np.sum(res.load[1:] * np.diff(res.deflection)))   # P held over each record
    assert res.kinetic_energy < 0.01 * res.work
    with pytest.raises(InputError, match="cmod_rate"):
        bending_test(model, beam, cmod_rate=0.0, max_cmod=1e-4)


def test_fracture_energy_grows_with_softening():
    """A more ductile link law (zeta 12 against 3) gives a tougher beam: more work of fracture and a higher peak."""
    kw = dict(radius=RADIUS, spread=0.3, cmod_rate=0.016, max_cmod=4e-4)
    _, soft = notched_beam_test(DEPTH, WIDTH, replace(DEFAULT_PARAMS, softening=3.0), DEFAULT_DENSITY, **kw)
    _, tough = notched_beam_test(DEPTH, WIDTH, replace(DEFAULT_PARAMS, softening=12.0), DEFAULT_DENSITY, **kw)
    assert tough["fracture_energy"] > 1.5 * soft["fracture_energy"] > 0
    assert tough["peak_load"] > soft["peak_load"]


def test_fracture_calibration_search(monkeypatch):
    """calibrate_fracture's search on a stand-in for the simulated tests (G_F = 10 (1 + zeta)^1.8 N/m after each
    trial's calibration): it reaches the target to its tolerance in a few trials, returns the trial's parameters,
    and says when the target is beyond what the softening range reaches."""
    from femdem.materials import calibration as cal
    from femdem.materials import fracture as frac
    from femdem.materials.concrete import Concrete
    from femdem.materials.specimen import default_specimen
    from femdem.materials.virtual_tests import make_specimen

    class Result:
        def __init__(self, params):
            self.params = params
            self.converged = True

    calls = []
    monkeypatch.setattr(cal, "calibrate", lambda model, spec, targets, **kw: Result(model.params))

    def fake_beam(depth, width, params, density, **kw):
        calls.append(params.softening)
        return None, {"fracture_energy": 10.0 * (1.0 + params.softening) ** 1.8, "peak_load": 1.0, "steps": 1}

    monkeypatch.setattr(frac, "notched_beam_test", fake_beam)
    x, r, lo, hi = default_specimen(True)
    model = build_model(x, r, DEFAULT_PARAMS, density=1.0)
    spec = make_specimen(x, r, lo, hi)
    targets = Concrete(young=34e9, poisson=0.2, tensile_strength=3.2e6, compressive_strength=38e6)
    res, info = cal.calibrate_fracture(model, spec, targets, 140.0, radius=RADIUS, spread=0.3, log=lambda s: None)
    assert info["fracture_energy"] == pytest.approx(140.0, rel=0.05)
    assert res.params.softening == pytest.approx(info["softening"]) == pytest.approx(14.0 ** (1 / 1.8) - 1, rel=0.06)
    assert calls[0] == 5.0 and len(calls) <= 5
    # with the beam's scatter (+-5 %, not monotonic in zeta) the bracket keeps the search on the target
    noisy = {"f": lambda z: 10.0 * (1.0 + z) ** 1.8 * (1.0 + 0.05 * math.sin(7.0 * z))}

    def noisy_beam(depth, width, params, density, **kw):
        calls.append(params.softening)
        return None, {"fracture_energy": noisy["f"](params.softening), "peak_load": 1.0, "steps": 1}

    monkeypatch.setattr(frac, "notched_beam_test", noisy_beam)
    calls.clear()
    res, info = cal.calibrate_fracture(model, spec, targets, 140.0, radius=RADIUS, spread=0.3, log=lambda s: None)
    assert info["fracture_energy"] == pytest.approx(140.0, rel=0.08) and len(calls) <= 6
    monkeypatch.setattr(frac, "notched_beam_test", fake_beam)
    with pytest.raises(InputError, match="above what this law reaches"):
        cal.calibrate_fracture(model, spec, targets, 1e6, radius=RADIUS, spread=0.3, log=lambda s: None,
                               max_iter=12)
    with pytest.raises(InputError, match="must be > 0"):
        cal.calibrate_fracture(model, spec, targets, -1.0, radius=RADIUS, spread=0.3)
    assert math.isfinite(info["trials"][0][1])


def test_energy_books_close_in_the_elastic_range(beam_model):
    """Before any link softens the work of the load is the damping's work plus the kinetic and elastic energy: the
    damping's booked work closes the balance (the link law dissipates nothing there), to 2 % of the work."""
    model, beam = beam_model
    res = bending_test(model, beam, cmod_rate=0.016, max_cmod=5e-6)
    assert res.stopped_by == "cmod" and res.broken_links == 0
    dissipated = res.work + res.initial_kinetic_energy - res.damping_work - res.kinetic_energy - res.elastic_energy
    assert res.damping_work > 0.0
    assert abs(dissipated) < 0.02 * res.work


@pytest.fixture(scope="module")
def load_point_beams():
    """The quick beam under load-point control to a CMOD of 0.3 mm, with the moment transfer bounded and not."""
    x, r, lo, hi = beam_packing(DEPTH, WIDTH, RADIUS, 0.3, seed=1)
    beam = make_beam(x, r, lo, hi)
    out = {}
    for limit in (True, False):
        params = replace(DEFAULT_PARAMS, moment_limit=limit)
        model = build_model(x, r, params, density=de_density(DEFAULT_DENSITY, r, float(np.prod(hi - lo))))
        out[limit] = bending_test(model, beam, cmod_rate=0.016, max_cmod=3e-4, control="deflection")
    return out


def test_load_point_control_follows_the_elastic_beam(load_point_beams):
    """Under load-point control the load rises on the static elastic solve's stiffness (to 3 % up to half the peak),
    the crosshead's spring (P = K_s k_el (delta* - delta), each step) gives the work, and the energy books close."""
    res = load_point_beams[True]
    rise = (res.load > 0) & (res.load < 0.5 * res.peak_load) & (np.arange(len(res.load)) < np.argmax(res.load))
    slope = np.polyfit(res.deflection[rise], res.load[rise], 1)[0]
    assert slope == pytest.approx(res.elastic_stiffness, rel=0.03)
    assert res.fracture_energy == pytest.approx((res.work + res.tail_work) / res.ligament_area)
    assert 0 < res.damping_work < res.work
    assert res.kinetic_energy + res.elastic_energy < 0.1 * res.work


def test_a_bounded_moment_transfer_lets_the_cracked_beam_go(load_point_beams):
    """Through-cracked, a beam whose links carry an unbounded elastic moment still holds a load across the crack:
    the last links under the plate are compressed and never break, and their moment carries the halves (in the
    quick beam 30-50 N, a quarter of the peak or more, at a CMOD of 0.3 mm; docs/fracture.md). With the moment bounded by the
    bond section's strength the load falls to 2 % of the peak by a CMOD of 0.17 mm and G_F is 14 N/m (13 N/m at
    half the rate), below the CMOD-controlled test's 20 N/m for this concrete with unbounded moments."""
    bounded, free = load_point_beams[True], load_point_beams[False]
    end = slice(-RECORDS_PER_PERIOD, None)                   # the last flexural period
    assert np.mean(bounded.load[end]) < 0.1 * bounded.peak_load
    assert np.mean(free.load[end]) > 0.2 * free.peak_load
    assert bounded.fracture_energy < 0.6 * free.fracture_energy
    assert bounded.stopped_by == "load" and 10.0 < bounded.fracture_energy < 20.0


def test_unknown_control_refused(beam_model):
    model, beam = beam_model
    with pytest.raises(InputError, match="control = 'load': must be 'auto', 'cmod' or 'deflection'"):
        bending_test(model, beam, cmod_rate=0.01, max_cmod=1e-4, control="load")
