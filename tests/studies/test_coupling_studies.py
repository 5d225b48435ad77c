"""Quick patch, rotation and reflection studies asserted to numbers; their bad inputs exit 2."""

import json

import numpy as np
import pytest

from femdem.cli import main


def _study(tmp_path, name, *sets):
    out = tmp_path / name
    argv = ["study", name, "--quick", "--quiet", "--out", str(out)]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 0
    return json.loads((out / "summary.json").read_text()), out


def test_patch_quick(tmp_path):
    s, out = _study(tmp_path, "patch")
    assert s["force_residual"] < 1e-10
    assert s["momentum_drift"] < 1e-10
    v = s["variants"]
    assert v["exact"]["energy_drift"] < 1e-5 and v["exact_translations"]["energy_drift"] < 1e-5
    assert v["exact"]["constraint_residual_m"] < 1e-15
    # the inexact variants dissipate: the more relaxed, the more (quick run: 400 steps)
    for name in ("diagonal", "relaxed", "relaxed_diagonal", "penalty", "penalty_min"):
        assert 1e-3 < v[name]["energy_drift"] < 0.5
        assert v[name]["energy_balance_error"] < 0.01        # the multiplier work accounts for the loss
    np.testing.assert_allclose(v["penalty"]["energy_drift"], v["relaxed_diagonal"]["energy_drift"], rtol=1e-6)
    assert (out / "history.csv").exists() and (out / "energy.png").exists()


def test_rotation_quick(tmp_path):
    s, out = _study(tmp_path, "rotation")
    # dynamic relaxation converged to the static solution
    assert s["dynamic_vs_static_max"] < 1e-3
    # the interior average rotates as 1/2 curl u (within 5 %)
    assert s["mean_rotation_relative_error"] < 0.05
    # per sphere: exact for a rigid rotation; the scatter grows linearly with the strain part
    sweep = s["static_mean_relative_error_vs_strain_ratio"]
    assert sweep["0"] < 1e-9
    assert sweep["0.5"] <= 0.05
    np.testing.assert_allclose(sweep["1"] / sweep["0.5"], 2.0, rtol=1e-6)
    # with |sym| = 1.5 |W| the per-sphere error is about 10 % (not <= 5 %: see docs/coupling.md)
    assert 0.05 < s["mean_relative_error"] < 0.15
    np.testing.assert_allclose(s["static_mean_relative_error"], s["mean_relative_error"], rtol=1e-2)
    # averaged over a ball of 2 diameters (~34 spheres) the rotation field is 1/2 curl u within 5 %
    assert s["spheres_per_neighbourhood"] > 20
    assert s["local_mean_relative_error"] < 0.05 < s["mean_relative_error"]
    # the moment transfer smooths the rotations: the error falls monotonically with beta_r
    rolling = s["static_mean_relative_error_vs_rolling_stiffness"]
    assert s["rolling_stiffness"] == 0.2 and rolling["0.2"] == s["static_mean_relative_error"]
    assert rolling["0"] > 2 * rolling["0.2"] > 4 * rolling["1"] > 8 * rolling["5"]
    # a regular lattice of equal spheres (the seed's setting) follows Omega per sphere much more closely
    assert s["lattice_mean_relative_error"] < 0.25 * s["mean_relative_error"]
    assert (out / "rotation.png").exists() and (out / "rotations.csv").exists()


def test_reflection_quick(tmp_path):
    s, out = _study(tmp_path, "reflection")
    att, refl = s["attenuation_percent"], s["reflected_fraction"]
    # one measuring time for every overlap width and variant; the main-pulse measure reads each overlap at its
    # own (earlier) time, the same as t_m for the widest
    times, early = s["protocol"]["high"]["measure_time"], s["protocol"]["high"]["early_time"]
    assert times["0"] == times["3"] == early["3"] > early["0"]
    assert s["early_attenuation_percent"]["relaxed_diagonal"]["3"] == att["relaxed_diagonal"]["3"]
    assert s["early_reflected_fraction"]["exact"]["0"] < refl["exact"]["0"]
    # n = 0 (spheres tied to the FE face): the four variants coincide to within 1 %
    for m in att:
        assert abs(att[m]["0"]) < 1.0
    # n = 3: the seed's ordering exact < diagonal < relaxed < relaxed_diagonal (quick: one packing)
    assert att["exact"]["3"] == 0.0
    assert 0.5 < att["diagonal"]["3"] < att["relaxed"]["3"] - 3.0 < att["relaxed_diagonal"]["3"] - 5.0
    # an overlap reflects less than a tied face
    assert refl["exact"]["3"] < 0.8 * refl["exact"]["0"]
    # the pulse has energy above the FE cut-off, the long pulse almost none; the packing scatters part of the
    # pulse into trailing waves
    assert 0.1 < s["protocol"]["pulse_energy_above_cutoff"] < 0.3
    assert s["protocol"]["low_pulse_energy_above_cutoff"] < 0.01
    assert 0.0 < s["protocol"]["low"]["trailing_energy_fraction"] < s["protocol"]["high"]["trailing_energy_fraction"] < 1
    # the default bar is an FCC lattice of equal spheres (one realisation): R is the interface's alone
    assert s["protocol"]["packing"] == "lattice" and s["protocol"]["packings"] == 1
    # long pulse: exact conserves the energy, diagonal loses < 0.1 %, the relaxed variants more (quick:
    # 0.23-0.25 %, the seed's < 0.1 % is not met by them here, see docs/coupling.md)
    low = {m: v["3"] for m, v in s["low_frequency_loss_percent"].items()}
    assert abs(low["exact"]) < 0.01
    assert 0.0 < low["diagonal"] < 0.1
    assert low["diagonal"] < min(low["relaxed"], low["relaxed_diagonal"]) < 0.5
    # beyond the seed: the same mean r, varying linearly across the overlap, absorbs more (quick, n = 3:
    # relaxed 23 -> 50 %, relaxed_diagonal 60 -> 84 %) for no more low-frequency loss (0.23 -> 0.13 %,
    # 0.252 -> 0.257 %); at n = 0 (r = 1) it is the uniform profile
    assert att["relaxed_linear"]["3"] > att["relaxed"]["3"] + 15.0
    assert att["relaxed_diagonal_linear"]["3"] > att["relaxed_diagonal"]["3"] + 15.0
    assert low["relaxed_linear"] < low["relaxed"] and low["relaxed_diagonal_linear"] < 1.1 * low["relaxed_diagonal"]
    assert refl["relaxed_diagonal_linear"]["0"] == refl["relaxed_diagonal"]["0"]
    # what R is made of: its parts add up to it; exact's spurious wave is a plane wave along the bar (quick, n = 3:
    # 93 % of the axial kinetic energy in the slice means, half of R kinetic, half link energy) whose power
    # lies mostly above the FE cut-off (85 %): what the mesh cannot carry
    split, spec = s["reflected_energy_split"], s["reflected_axial_spectrum"]
    for m in att:
        for n in ("0", "3"):
            assert min(split[m][n].values()) >= 0.0
            assert 0.0 <= spec[m][n]["above_cutoff"] <= 1.0 and 0.0 < spec[m][n]["coherent_fraction"] <= 1.0
    assert spec["exact"]["3"]["above_cutoff"] > 0.7 and spec["exact"]["3"]["coherent_fraction"] > 0.8
    assert 0.4 < split["exact"]["3"]["axial_kinetic"] / refl["exact"]["3"] < 0.6
    assert "what R is made of" in (out / "table.md").read_text()
    for f in ("table.md", "energy_histories.png", "attenuation.png", "history.csv"):
        assert (out / f).exists()


def test_energy_split_adds_up_to_the_spurious_energy():
    import scipy.sparse as sp

    from femdem.studies.reflection import _diff_energy, _energy_split

    rng = np.random.default_rng(5)
    n = 40
    A = sp.random(6 * n, 6 * n, density=0.05, random_state=7)
    Kp = (A @ A.T + sp.identity(6 * n)).tocsr()                     # symmetric positive definite
    mass, inertia = rng.random(n) + 0.5, rng.random(n) * 1e-3 + 1e-4
    mass6 = np.concatenate([np.repeat(mass[:, None], 3, axis=1), np.repeat(inertia[:, None], 3, axis=1)],
                           axis=1).reshape(-1)
    a = (rng.normal(size=(n, 6)), rng.normal(size=(n, 6)))
    b = (rng.normal(size=(n, 6)), rng.normal(size=(n, 6)))
    parts = _energy_split(mass, inertia, Kp, a, b)
    assert sum(parts.values()) == pytest.approx(_diff_energy(Kp, mass6, a, b), rel=1e-12)
    dv = a[1] - b[1]
    assert parts["lateral_kinetic"] == pytest.approx(0.5 * float(mass @ (dv[:, 1:3] ** 2).sum(axis=1)), rel=1e-12)


def test_pulse_energy_above_cutoff():
    from femdem.studies.reflection import above_cutoff_resolved_share, energy_above_cutoff

    # against the FFT of the sampled half-sine (T = 1, zero-padded): f_cut T = pulse / pi
    dt, T = 1e-3, 1.0
    t = np.arange(0.0, 200.0, dt)
    v = np.where(t < T, np.sin(np.pi * t / T), 0.0)
    f = np.fft.rfftfreq(len(t), dt)
    e = np.abs(np.fft.rfft(v)) ** 2
    for pulse in (1.0, 2.0, 4.0):
        assert energy_above_cutoff(pulse) == pytest.approx(e[f > pulse / np.pi].sum() / e.sum(), rel=1e-2)
        # the part of it below the mesh's Nyquist pi / h: frequencies up to pi c / h, f T < pulse / 2
        band = e[(f > pulse / np.pi) & (f < pulse / 2.0)].sum() / e[f > pulse / np.pi].sum()
        assert above_cutoff_resolved_share(pulse) == pytest.approx(band, rel=1e-2)
    assert energy_above_cutoff(12.0) < 1e-3
    assert above_cutoff_resolved_share(2.0) == pytest.approx(0.837, abs=1e-3)    # the study's pulse


def test_reflection_random_packing_quick(tmp_path):
    # the random polydisperse packing of the earlier protocol: the same outputs; the packing scatters part of
    # the pulse into trailing waves, and the reference's back-scatter from the part the FE replaces is in R
    s, _ = _study(tmp_path, "reflection", "packing=random")
    assert s["protocol"]["packing"] == "random"
    att = s["attenuation_percent"]
    assert att["exact"]["3"] == 0.0 and att["relaxed_diagonal"]["3"] > att["diagonal"]["3"] > 0.0
    assert s["protocol"]["high"]["trailing_energy_fraction"] > 0.05


def test_bar_lattice_geometry():
    from scipy.spatial import cKDTree

    from femdem.studies.reflection import bar_lattice

    R, L, b, interface = 1e-3, 0.2, 8e-3, 0.12
    x, r = bar_lattice(L, b, R, interface)
    assert np.all(r == R)
    # planes touch both lateral faces, and one lies half a plane spacing inside the interface
    for axis in (1, 2):
        assert x[:, axis].min() == pytest.approx(R) and x[:, axis].max() == pytest.approx(b - R)
    planes = np.unique(np.round(x[:, 0], 12))
    s_x = np.diff(planes)
    np.testing.assert_allclose(s_x, s_x[0], rtol=1e-6)
    assert abs(s_x[0] / (np.sqrt(2) * R) - 1.0) < 0.02                 # close-packed spacing, barely stretched
    inside = planes[planes < interface].max()
    assert interface - inside == pytest.approx(0.5 * s_x[0], rel=1e-6)
    assert planes.min() == pytest.approx(R) and L - R - s_x[0] < planes.max() <= L - R + 1e-12
    # FCC: no overlap, and 12 nearest neighbours about 2 R away for every site away from the faces
    d, _ = cKDTree(x).query(x, k=13)
    assert d[:, 1].min() > 1.99 * R
    deep = np.all((x[:, 1:] > 3 * R) & (x[:, 1:] < b - 3 * R), axis=1) & (x[:, 0] > 3 * R) & (x[:, 0] < L - 3 * R)
    assert deep.any() and np.all(d[deep, 12] < 2.2 * R)


@pytest.mark.parametrize("name, setting, message", [
    ("patch", "variants=exact,lagrange", "coupling.multiplier = 'lagrange'"),
    ("patch", "steps=0", "steps=0: must be > 0"),
    ("reflection", "layers=-1", "layers=-1: must be integers >= 0"),
    ("reflection", "de_length=3", "de_length=3: must exceed"),
    ("reflection", "packing=hex", "packing=hex: must be lattice or random"),
    ("reflection", "relaxation_factor=0", "relaxation_factor=0.0: must be > 0"),
    ("rotation", "size=0.005", "size=0.005: must be >= 10 radius"),
])
def test_bad_study_options_exit_2(tmp_path, capsys, name, setting, message):
    out = tmp_path / "o"
    rc = main(["study", name, "--quick", "--quiet", "--out", str(out), "--set", setting])
    err = capsys.readouterr().err
    assert rc == 2
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
