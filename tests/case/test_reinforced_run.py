"""femdem run with `[reinforcement]`: a reinforced coupled slab and a reinforced DEM specimen -- outputs, bitwise
restart, bad input."""

import json

import meshio
import numpy as np
import pytest
from case_texts import COUPLED_CASE, DEM_CASE
from test_run import pvd_files

from femdem.cli import main
from femdem.io.checkpoint import read_checkpoint
from femdem.io.history import read_history

LAYER = """
[reinforcement]
[[reinforcement.layers]]
direction = "x"
normal = "z"
value = 0.005
spacing = 0.02
diameter = 0.004
cover = 0.002
"""
RC_CASE = COUPLED_CASE.replace("[output]", LAYER + "\n[output]")
DEM_RC_CASE = DEM_CASE.replace("[output]", """
[[reinforcement.bars]]
start = [0.006, 0.006, 0.001]
end = [0.006, 0.006, 0.023]
diameter = 0.003
name = "axis"

[output]""")


@pytest.fixture(scope="module")
def rc_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rc")
    case = folder / "case.toml"
    case.write_text(RC_CASE)
    out = folder / "out"
    assert main(["run", str(case), "--out", str(out), "--quiet"]) == 0
    return case, out


def test_reinforced_slab_outputs(rc_run):
    """Three bars along x, 2 mm cover: embedded in the FE slab and the overlap, bonded to the spheres of the core;
    their frames, history columns and summary."""
    _, out = rc_run
    s = json.loads((out / "summary.json").read_text())["coupled"]
    rb = s["reinforcement"]
    assert rb["bars"] == 3 and 0 < rb["embedded_nodes"] < rb["nodes"] and rb["bonds"] > 0
    assert rb["max_stress"] > 0.0
    assert abs(rb["steel_mass"] - 3 * 7850.0 * np.pi * 0.002**2 * 0.096) < 1e-9
    h = read_history(out / "history.csv")
    for col in ("rebar_elastic_energy", "rebar_kinetic_energy", "bond_elastic_energy", "rebar_plastic_work",
                "bond_slip_work", "rebar_max_stress", "rebar_broken_segments", "bond_broken"):
        assert col in h, col
    assert h["rebar_elastic_energy"].max() > 0.0
    frames = pvd_files(out / "rebar.pvd")
    assert len(frames) == len(pvd_files(out / "fe.pvd"))
    bars = meshio.read(out / frames[-1][1])
    assert bars.cells[0].type == "line" and len(bars.cells[0].data) == rb["segments"]
    assert {"stress", "axial_force", "plastic_strain", "broken"} <= set(bars.cell_data)
    assert {"displacement", "embedded"} <= set(bars.point_data)
    assert np.abs(bars.point_data["displacement"]).max() > 0.0
    assert "reinforcement: 3 bars" in (out / "run.log").read_text()


def test_reinforcement_removes_the_spheres_inside_the_bars(rc_run, tmp_path):
    _, out = rc_run
    plain = tmp_path / "plain"
    (tmp_path / "case.toml").write_text(COUPLED_CASE)
    assert main(["run", str(tmp_path / "case.toml"), "--out", str(plain), "--quiet",
                 "--set", "run.duration=1e-6"]) == 0
    n_rc = json.loads((out / "summary.json").read_text())["coupled"]["dem"]["n_particles"]
    n_plain = json.loads((plain / "summary.json").read_text())["coupled"]["dem"]["n_particles"]
    assert 0 < n_plain - n_rc < 0.1 * n_plain


def test_reinforced_restart_is_bitwise(rc_run, tmp_path):
    """N steps ≡ N/2 steps + --restart for N/2, the bars' state (positions, stresses, bond slips) included."""
    case, out = rc_run
    full = read_checkpoint(out / "checkpoint.npz")
    n, dt = int(full["step"]), float(full["dem/dt"])
    half = tmp_path / "half"
    assert main(["run", str(case), "--out", str(half), "--quiet", "--set", f"run.duration={(n // 2) * dt!r}",
                 "--set", f"output.interval={6e-5 / 3!r}"]) == 0
    rest = tmp_path / "rest"
    assert main(["run", str(case), "--out", str(rest), "--quiet", "--restart", str(half / "checkpoint.npz")]) == 0
    end = read_checkpoint(rest / "checkpoint.npz")
    assert set(end) == set(full) and any(k.startswith("rebar/") for k in full)
    for key in full:
        if key != "case":
            np.testing.assert_array_equal(end[key], full[key], err_msg=key)


def test_reinforced_dem_run_and_restart(tmp_path):
    """A bar along a DEM specimen under compression: bonded, loaded, bitwise on restart."""
    case = tmp_path / "case.toml"
    case.write_text(DEM_RC_CASE)
    out = tmp_path / "out"
    assert main(["run", str(case), "--out", str(out), "--quiet"]) == 0
    rb = json.loads((out / "summary.json").read_text())["dem"]["reinforcement"]
    assert rb["embedded_nodes"] == 0 and rb["bonds"] > 0 and rb["max_stress"] > 0
    full = read_checkpoint(out / "checkpoint.npz")
    half = read_checkpoint(next(out.glob("checkpoint*.npz")))
    n, dt = int(full["step"]), float(full["dem/dt"])
    mid = tmp_path / "mid"
    assert main(["run", str(case), "--out", str(mid), "--quiet", "--set", f"run.duration={(n // 2) * dt!r}",
                 "--set", "output.interval=3e-5"]) == 0
    rest = tmp_path / "rest"
    assert main(["run", str(case), "--out", str(rest), "--quiet", "--restart", str(mid / "checkpoint.npz")]) == 0
    end = read_checkpoint(rest / "checkpoint.npz")
    for key in full:
        if key != "case":
            np.testing.assert_array_equal(end[key], full[key], err_msg=key)
    assert half is not None


def _bad(tmp_path, capsys, text):
    case = tmp_path / "case.toml"
    case.write_text(text)
    out = tmp_path / "out"
    rc = main(["run", str(case), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()
    return err


@pytest.mark.parametrize("old, new, message", [
    ("value = 0.005", "value = 0.05", "reinforcement.layers.0: value = 0.05 m lies outside the body"),
    ("cover = 0.002", "cover = 0.05", "reinforcement.layers.0: cover = 0.05 m leaves no room"),
    ('normal = "z"', 'normal = "x"', "reinforcement.layers.0: direction and normal are both x"),
    ("diameter = 0.004", "diameter = -0.004", "reinforcement.layers.0.diameter = -0.004: must be > 0"),
    ("[reinforcement]\n", '[reinforcement]\nsteel = { rupture_strain = 0.001 }\n',
     "reinforcement.steel.rupture_strain = 0.001: must exceed the yield strain"),
    ("[reinforcement]\n", '[reinforcement]\nbond = { slips = 1e-3 }\n', "reinforcement.bond.slips"),
    ("[[reinforcement.layers]]\ndirection", "[[reinforcement.bars]]\nstart = [0.05, 0.03, 0.005]\n"
     "end = [0.3, 0.03, 0.005]\ndiameter = 0.004\n[[reinforcement.layers]]\ndirection",
     "reinforcement.bars.0 leaves the body near"),
])
def test_bad_reinforcement(tmp_path, capsys, old, new, message):
    assert old in RC_CASE
    err = _bad(tmp_path, capsys, RC_CASE.replace(old, new, 1))
    assert message in err, err


def test_reinforcement_without_bars(tmp_path, capsys):
    err = _bad(tmp_path, capsys, COUPLED_CASE.replace("[output]", "[reinforcement]\nsegment = 0.01\n[output]"))
    assert "reinforcement.bars: is missing" in err, err


def test_reinforced_coupled_model_conserves_momentum(tmp_path):
    """No impactor, no supports, the spheres set moving and the mesh at rest: the multipliers, the embedded and
    the bonded bars exchange momentum, and the total (spheres, FE nodes, free bar nodes) stays what it was."""
    text = RC_CASE
    start, stop = text.index("[impactor]"), text.index("[[output.monitors]]")
    text = text[:start] + text[stop:]
    text = text.replace("[dem]\n", "[dem]\ninitial_velocity = [0.5, -0.2, 0.3]\n", 1)
    case = tmp_path / "case.toml"
    case.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(case), "--out", str(out), "--quiet", "--set", "run.duration=2e-5"]) == 0
    h = read_history(out / "history.csv")
    p = np.column_stack([h["momentum_x"], h["momentum_y"], h["momentum_z"]])
    s = json.loads((out / "summary.json").read_text())["coupled"]
    assert s["reinforcement"]["bonds"] > 0 and h["rebar_elastic_energy"].max() > 0
    assert h["rebar_kinetic_energy"][-1] < 0.5 * h["rebar_kinetic_energy"][0]      # the bars gave momentum away
    np.testing.assert_allclose(p, np.broadcast_to(p[0], p.shape), atol=1e-12 * np.abs(p[0]).max())
